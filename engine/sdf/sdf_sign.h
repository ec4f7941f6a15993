// How a mesh SDF grid decides inside from outside (see mesh_sdf.h); a scene option per object
// (objects.*.sdf.sign) and part of the grid's cache key.
#pragma once

#include <cstdint>

namespace meldrt {

enum class SdfSign : uint32_t {
    Winding = 0, // inside where the generalized winding number exceeds 0.5 (the default)
    Flood = 1,   // OpenVDB's flood-filled sign, as before the winding number
};

const char* toString(SdfSign sign); // "winding" or "flood", as in scene files

} // namespace meldrt
