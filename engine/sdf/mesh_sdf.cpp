// Mesh to dense SDF via OpenVDB (see mesh_sdf.h). The OpenVDB transform puts index (i, j, k)
// exactly at the dense voxel centre (i, j, k), so sampling is a plain read per voxel with no
// interpolation; a half-voxel mistake here would shift the whole surface.
#include "sdf/mesh_sdf.h"

#include "core/error.h"
#include "sdf/winding_sign.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <cmath>
#include <string>

namespace meldrt {
namespace {

std::atomic<uint64_t> gBuildCount{0};

[[noreturn]] void fail(const std::string& message) { throw Error("mesh SDF: " + message); }

bool insideModelCube(const glm::vec3& p) {
    // Written so that NaN fails every comparison and is rejected too.
    return p.x >= -0.5f && p.x <= 0.5f && p.y >= -0.5f && p.y <= 0.5f && p.z >= -0.5f && p.z <= 0.5f;
}

// Index space -> object space: voxel size 1/n and index 0 at the first voxel centre
// -0.5 + 0.5/n (not at the cube's corner -0.5).
openvdb::math::Transform::Ptr gridTransform(uint32_t n) {
    const double h = 1.0 / double(n);
    openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(h);
    xform->postTranslate(openvdb::Vec3d(-0.5 + 0.5 * h));
    return xform;
}

openvdb::FloatGrid::Ptr meshToVdb(const Mesh& mesh, uint32_t n, float band) {
    std::vector<openvdb::Vec3s> points;
    points.reserve(mesh.positions.size());
    for (const glm::vec3& p : mesh.positions) points.emplace_back(p.x, p.y, p.z);
    std::vector<openvdb::Vec3I> triangles;
    triangles.reserve(mesh.triangles.size());
    for (const glm::uvec3& t : mesh.triangles) triangles.emplace_back(t.x, t.y, t.z);
    const std::vector<openvdb::Vec4I> noQuads;
    const float bandVoxels = band * float(n);
    openvdb::FloatGrid::Ptr grid = openvdb::tools::meshToSignedDistanceField<openvdb::FloatGrid>(
        *gridTransform(n), points, triangles, noQuads, bandVoxels, bandVoxels);
    // meshToVolume already flood-fills signs before it widens and trims the band; repeating it
    // on the final tree makes sure every inactive tile and voxel has the sign of its region
    // (inside -band, outside +band) whatever the pruning did.
    openvdb::tools::signedFloodFill(grid->tree());
    return grid;
}

// Reads every voxel centre, z slices in parallel (accessors cache tree paths, so one each).
// Values are clamped to the band: OpenVDB may leave active voxels slightly past it, and the
// contract is |value| <= band everywhere.
DenseGrid sampleDense(const openvdb::FloatGrid& vdb, uint32_t n, float band) {
    DenseGrid grid;
    grid.resolution = n;
    grid.values.resize(size_t(n) * n * n);
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, n), [&](const tbb::blocked_range<uint32_t>& zs) {
        openvdb::FloatGrid::ConstAccessor acc = vdb.getConstAccessor();
        for (uint32_t z = zs.begin(); z != zs.end(); ++z)
            for (uint32_t y = 0; y < n; ++y)
                for (uint32_t x = 0; x < n; ++x) {
                    const float v = acc.getValue(openvdb::Coord(int(x), int(y), int(z)));
                    grid.at(x, y, z) = std::clamp(v, -band, band);
                }
    });
    return grid;
}

// Keeps OpenVDB's magnitudes and flips only the voxels whose sign the winding number disputes,
// so a grid whose flood fill was right is returned unchanged (zeros keep their sign bit too).
void applyWindingSign(const Mesh& mesh, DenseGrid& grid, float band) {
    const std::vector<uint8_t> inside = windingInside(mesh, grid, band);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, grid.values.size(), 1 << 16), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const float v = grid.values[i];
            if (v != 0.0f && (v < 0.0f) != (inside[i] != 0)) grid.values[i] = -v;
        }
    });
}

void requireFinite(const DenseGrid& grid) {
    for (float v : grid.values)
        if (!std::isfinite(v)) fail("OpenVDB produced a non-finite distance");
}

} // namespace

void validateMeshSdfInputs(const Mesh& mesh, uint32_t resolution, float bandObject) {
    if (resolution < kMinSdfResolution || resolution > kMaxSdfResolution)
        fail("resolution " + std::to_string(resolution) + " is outside [" + std::to_string(kMinSdfResolution) +
             ", " + std::to_string(kMaxSdfResolution) + "]");
    if (!(bandObject > 0.0f) || !(bandObject <= kMaxSdfBandObject))
        fail("band width " + std::to_string(bandObject) + " is not in (0, " + std::to_string(kMaxSdfBandObject) + "]");
    if (mesh.triangles.empty() || mesh.positions.empty()) fail("the mesh has no triangles");
    for (const glm::vec3& p : mesh.positions)
        if (!insideModelCube(p)) fail("a vertex is non-finite or outside the model cube [-0.5, 0.5]^3");
    const size_t count = mesh.positions.size();
    for (const glm::uvec3& t : mesh.triangles)
        if (t.x >= count || t.y >= count || t.z >= count) fail("a triangle index is out of range");
}

float effectiveSdfBand(uint32_t resolution, float bandObject) {
    return std::max(bandObject, kMinSdfBandVoxels / float(resolution));
}

const char* toString(SdfSign sign) { return sign == SdfSign::Flood ? "flood" : "winding"; }

DenseGrid buildMeshSdf(const Mesh& mesh, uint32_t resolution, float bandObject, SdfSign sign) {
    validateMeshSdfInputs(mesh, resolution, bandObject);
    openvdb::initialize(); // thread safe, returns at once after the first call
    const float band = effectiveSdfBand(resolution, bandObject);
    openvdb::FloatGrid::Ptr vdb;
    try {
        vdb = meshToVdb(mesh, resolution, band);
    } catch (const openvdb::Exception& e) {
        fail(std::string("OpenVDB: ") + e.what());
    }
    DenseGrid grid = sampleDense(*vdb, resolution, band);
    vdb.reset(); // the sparse grid is no longer needed; do not hold it through the sign pass
    requireFinite(grid);
    if (sign == SdfSign::Winding) applyWindingSign(mesh, grid, band);
    gBuildCount.fetch_add(1, std::memory_order_relaxed);
    return grid;
}

uint64_t meshSdfBuildCount() { return gBuildCount.load(std::memory_order_relaxed); }

} // namespace meldrt
