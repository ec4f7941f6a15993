// Dense signed distance grids of triangle meshes, computed with OpenVDB's mesh-to-volume
// conversion and sampled at the DenseGrid voxel centres (see dense_grid.h for the layout).
//
// Only a narrow band of width `band` around the surface holds true distances; every voxel
// farther away holds +band outside and -band inside (OpenVDB's background). That
// under-estimates the distance, which keeps it a safe sphere-tracing step.
//
// The sign comes from one of two methods (SdfSign). OpenVDB's own (flood fill from the
// intersected voxels) is right only for closed meshes: through a hole the outside floods in,
// and whole parts of an open model (Suzanne's eyes, a teapot with an open lid) come out
// inside-out or missing. The default takes OpenVDB's distances as unsigned and the sign from
// the generalized winding number (winding_sign.h), which holes do not break. On a closed mesh
// both agree, so its grid keeps OpenVDB's values bit for bit.
#pragma once

#include "scene/mesh.h"
#include "sdf/dense_grid.h"
#include "sdf/sdf_sign.h"

#include <cstdint>

namespace meldrt {

inline constexpr uint32_t kMinSdfResolution = 8;
inline constexpr uint32_t kMaxSdfResolution = 512;
// OpenVDB needs a few voxels of band on each side to classify inside and outside reliably.
inline constexpr float kMinSdfBandVoxels = 3.0f;
// Distances beyond half the model cube never help a sphere tracer inside it, while the band's
// voxel count (OpenVDB's memory and time) grows with its cube.
inline constexpr float kMaxSdfBandObject = 0.5f;

// Throws Error unless: resolution in [kMinSdfResolution, kMaxSdfResolution]; bandObject finite,
// > 0 and <= kMaxSdfBandObject; the mesh has triangles, every index is in range and every
// position is finite and inside the model cube [-0.5, 0.5]^3 (the grid covers only that cube).
void validateMeshSdfInputs(const Mesh& mesh, uint32_t resolution, float bandObject);

// The band actually used, in object units: bandObject, raised to kMinSdfBandVoxels voxels.
// Every grid value lies in [-effectiveSdfBand, effectiveSdfBand].
float effectiveSdfBand(uint32_t resolution, float bandObject);

// Signed distance (object units, negative inside) of a mesh at every voxel centre of a
// resolution^3 grid over the model cube, band limited and signed as described above. Inputs as
// validateMeshSdfInputs.
DenseGrid buildMeshSdf(const Mesh& mesh, uint32_t resolution, float bandObject, SdfSign sign = SdfSign::Winding);

// Number of buildMeshSdf calls that completed in this process (lets tests see cache hits).
uint64_t meshSdfBuildCount();

} // namespace meldrt
