// C++ reference renderer: runs the shared shader code (shaders_glsl/shared) on the CPU over the
// same buffers the GPU backends upload. GPU tests hold both backends to it.
#pragma once

#include "frame/frame_setup.h"
#include "io/aov_image.h"

namespace meldrt {

AovImage renderReference(const Scene& scene, const FrameDesc& desc);

} // namespace meldrt
