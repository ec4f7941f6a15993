// Inside/outside of every voxel centre of a dense grid by the generalized winding number
// (inside where w > 0.5), for signing mesh SDFs robustly to holes (see mesh_sdf.h).
//
// Evaluating w at all n^3 voxel centres would cost seconds per million voxels, so the grid is
// classified adaptively: cubes of 16^3 voxels, halved until a cube is "resolved", i.e. the
// surface cannot enter it (every corner's unsigned distance exceeds half the cube's diagonal,
// so every point of the cube is off the surface) and w at all 8 corners is on the same side of
// 0.5 by at least kWindingSignMargin. A resolved cube takes its corners' side; cubes still
// unresolved at 2 voxels have every voxel evaluated. Only a thin shell around the surface and
// the regions where w is close to 0.5 (near holes) get per-voxel evaluations. w is harmonic
// off the surface, and no surface crosses a resolved cube, so a sign change inside one would
// need w to swing by 2 * margin between its corners without the corners showing it; the tests
// check the result against the exact winding number.
#pragma once

#include "scene/mesh.h"
#include "sdf/dense_grid.h"

#include <cstdint>
#include <vector>

namespace meldrt {

inline constexpr double kWindingSignMargin = 0.1;

struct WindingSignStats {
    uint64_t evaluations = 0; // winding number evaluations
};

// unsignedDistance: |distance| to the surface at every voxel centre, valid where below band
// (values at or above band only say "at least band"). Returns one byte per voxel in DenseGrid
// order: 1 inside, 0 outside.
std::vector<uint8_t> windingInside(const Mesh& mesh, const DenseGrid& unsignedDistance, float band,
                                   WindingSignStats* stats = nullptr);

} // namespace meldrt
