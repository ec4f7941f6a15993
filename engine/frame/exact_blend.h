// Reference image of the blended field from exact distances, on the CPU: every hybrid mesh
// instance's distance is a closest-point query on its triangle BVH signed by the winding number
// (sdf/mesh_distance.h), primitives use their closed forms, and the contributors blend with
// the shared operators (shared/sdf_blend.h), so the only approximation left is the sphere
// tracer's tolerance. No grid, hence no voxel facets and no band: what SDF-only 256^3 and the
// hybrids' 64^3 grids approximate. Shading is the renderers' (Lambert + ambient, shadow rays
// against the same exact field and the triangle objects); triangle objects are shaded with
// their face normals, which is exact for the bench's flat floor.
//
// Microseconds per distance query, so meant for masks of a few thousand pixels (the bench's
// blend regions), not whole frames.
#pragma once

#include "frame/frame_setup.h"
#include "io/aov_image.h"

#include <cstdint>
#include <vector>

namespace meldrt {

struct ExactBlendStats {
    uint64_t pixels = 0;       // pixels traced (the mask's)
    uint64_t unconverged = 0;  // primary rays that ran out of steps near a surface (reported as misses)
};

// The frame desc's camera, size and time; the pipeline field is ignored. Pixels outside the
// mask (one byte per pixel, row-major, non-zero = trace; empty = every pixel) are misses.
AovImage renderExactBlend(const Scene& scene, const FrameDesc& desc, const std::vector<uint8_t>& mask,
                          ExactBlendStats* stats = nullptr);

} // namespace meldrt
