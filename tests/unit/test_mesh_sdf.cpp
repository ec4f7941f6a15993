// Mesh SDF grids: dense layout and trilinear sampling, accuracy against analytic box and sphere
// SDFs (including the voxel-centre alignment a half-voxel offset would break), Suzanne's sign
// against independent ray parity, band values, input validation and the on-disk cache.
#include "core/error.h"
#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"
#include "sdf/dense_grid.h"
#include "../common/mesh_test_util.h"
#include "sdf/mesh_distance.h"
#include "sdf/mesh_sdf.h"
#include "sdf/sdf_cache.h"

#include <catch2/catch_test_macros.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <tuple>
#include <vector>

using namespace meldrt;
namespace fs = std::filesystem;

namespace {

const fs::path kSuzanne = fs::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb";

using Sdf = std::function<double(const glm::dvec3&)>;

// Exact SDF of an axis-aligned box with half extents h centred at c.
double boxSdf(const glm::dvec3& p, const glm::dvec3& h, const glm::dvec3& c = glm::dvec3(0.0)) {
    const glm::dvec3 q = glm::abs(p - c) - h;
    return glm::length(glm::max(q, 0.0)) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}

double sphereSdf(const glm::dvec3& p, double r) { return glm::length(p) - r; }

struct ErrorStats {
    double maxAbs = 0.0, meanAbs = 0.0; // in voxels
    double maxOver = 0.0;               // largest grid - exact: over-estimates are unsafe steps
    size_t count = 0;
};

// |grid - sdf(centre + shift)| over the voxels whose analytic distance lies inside the band by at
// least one voxel (beyond that the grid holds the clamped background, by design).
ErrorStats compare(const DenseGrid& grid, const Sdf& sdf, float band, const glm::dvec3& shift = glm::dvec3(0.0)) {
    const double h = grid.voxelSize();
    ErrorStats s;
    double sum = 0.0;
    const uint32_t n = grid.resolution;
    for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
            for (uint32_t x = 0; x < n; ++x) {
                const double a = sdf(glm::dvec3(grid.centre(x, y, z)) + shift);
                if (std::abs(a) > band - h) continue;
                const double signedError = (grid.at(x, y, z) - a) / h;
                const double e = std::abs(signedError);
                // Over-estimating |distance| (in either sign's direction) is what could make a
                // sphere tracer step past the surface.
                s.maxOver = std::max(s.maxOver, a >= 0.0 ? signedError : -signedError);
                s.maxAbs = std::max(s.maxAbs, e);
                sum += e;
                ++s.count;
            }
    s.meanAbs = s.count ? sum / double(s.count) : 0.0;
    return s;
}

void print(const char* what, const ErrorStats& s) {
    std::printf("[sdf-grid] %s: %zu voxels in band, max error %.4f voxel (largest over-estimate %.4f), "
                "mean %.4f voxel\n",
                what, s.count, s.maxAbs, s.maxOver, s.meanAbs);
}

Mesh translatedScaledBox(const glm::vec3& halfExtents, const glm::vec3& centre) {
    Mesh m = makeBoxMesh(1.0f);
    for (glm::vec3& p : m.positions) p = centre + p * halfExtents;
    return m;
}

Mesh loadSuzanne() {
    Mesh m = loadGltfMesh(kSuzanne);
    normaliseToModelCube(m, kSuzanne.string());
    return m;
}

// ---- brute-force geometry for the independent inside/outside decision ----


double unsignedDistance(const Mesh& m, const glm::dvec3& p) {
    double best = std::numeric_limits<double>::infinity();
    for (const glm::uvec3& t : m.triangles) {
        const glm::dvec3 q = closestPointOnTriangle(p, m.positions[t.x], m.positions[t.y], m.positions[t.z]);
        best = std::min(best, glm::length(p - q));
    }
    return best;
}

// Möller-Trumbore: does the ray o + t d, t > 0, cross triangle abc?
bool rayCrosses(const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& a, const glm::dvec3& b,
                const glm::dvec3& c) {
    const glm::dvec3 e1 = b - a, e2 = c - a, pv = glm::cross(d, e2);
    const double det = glm::dot(e1, pv);
    if (std::abs(det) < 1e-18) return false;
    const double inv = 1.0 / det;
    const glm::dvec3 tv = o - a;
    const double u = glm::dot(tv, pv) * inv;
    if (u < 0.0 || u > 1.0) return false;
    const glm::dvec3 qv = glm::cross(tv, e1);
    const double v = glm::dot(d, qv) * inv;
    if (v < 0.0 || u + v > 1.0) return false;
    return glm::dot(e2, qv) * inv > 0.0;
}

// Inside by ray parity, majority vote over several random directions (a ray grazing an edge or
// vertex may miscount; it is unlikely to do so for most of them).
bool insideByParity(const Mesh& m, const glm::dvec3& p, const std::vector<glm::dvec3>& dirs) {
    int insideVotes = 0;
    for (const glm::dvec3& d : dirs) {
        int crossings = 0;
        for (const glm::uvec3& t : m.triangles)
            crossings += rayCrosses(p, d, m.positions[t.x], m.positions[t.y], m.positions[t.z]) ? 1 : 0;
        insideVotes += crossings % 2;
    }
    return 2 * insideVotes > int(dirs.size());
}

std::vector<glm::dvec3> randomDirections(std::mt19937& rng, int count) {
    std::normal_distribution<double> g;
    std::vector<glm::dvec3> dirs;
    while (int(dirs.size()) < count) {
        const glm::dvec3 d(g(rng), g(rng), g(rng));
        if (glm::length(d) > 1e-3) dirs.push_back(glm::normalize(d));
    }
    return dirs;
}


// ---- cache helpers ----

fs::path freshCacheDir(const std::string& name) {
    const fs::path dir = fs::path(MELDRT_TEST_TMP) / "sdf-cache" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

void overwriteBytes(const fs::path& file, uintmax_t offset, const std::string& bytes) {
    std::fstream f(file, std::ios::binary | std::ios::in | std::ios::out);
    REQUIRE(f);
    f.seekp(std::streamoff(offset));
    f.write(bytes.data(), std::streamsize(bytes.size()));
    REQUIRE(f);
}

// Sets or unsets an environment variable for the scope, restoring the old value afterwards.
class ScopedEnv {
public:
    ScopedEnv(const char* name, const char* value) : name_(name) {
        if (const char* old = std::getenv(name)) old_ = old;
        if (value) setenv(name, value, 1);
        else unsetenv(name);
    }
    ~ScopedEnv() {
        if (old_) setenv(name_.c_str(), old_->c_str(), 1);
        else unsetenv(name_.c_str());
    }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

private:
    std::string name_;
    std::optional<std::string> old_;
};

} // namespace

TEST_CASE("dense grid layout, centres and trilinear sampling", "[sdf-grid]") {
    DenseGrid g;
    g.resolution = 8;
    g.values.resize(512);
    REQUIRE(g.valid());
    CHECK(g.voxelSize() == 0.125f);
    CHECK(g.centre(0, 0, 0) == glm::vec3(-0.5f + 0.0625f));
    CHECK(g.centre(7, 7, 7) == glm::vec3(0.5f - 0.0625f));
    CHECK(g.centre(1, 2, 3) == glm::vec3(-0.3125f, -0.1875f, -0.0625f));
    CHECK(g.index(1, 2, 3) == size_t((3 * 8 + 2) * 8 + 1));

    // Trilinear interpolation reproduces a linear function exactly between the centres and
    // clamps to the outermost centres outside them.
    auto f = [](const glm::vec3& p) { return 2.0f * p.x - 3.0f * p.y + 0.5f * p.z + 0.25f; };
    for (uint32_t z = 0; z < 8; ++z)
        for (uint32_t y = 0; y < 8; ++y)
            for (uint32_t x = 0; x < 8; ++x) g.at(x, y, z) = f(g.centre(x, y, z));
    CHECK(g.values[g.index(1, 2, 3)] == f(g.centre(1, 2, 3)));
    for (const glm::vec3 p : {glm::vec3(0.1f, -0.2f, 0.3f), glm::vec3(-0.43f, 0.4f, 0.0f), glm::vec3(0.4375f)})
        CHECK(std::abs(g.sample(p) - f(p)) < 1e-5f);
    CHECK(std::abs(g.sample(glm::vec3(0.9f, 0.0f, -2.0f)) - f(glm::vec3(0.4375f, 0.0f, -0.4375f))) < 1e-5f);
    CHECK(std::abs(g.sample(glm::vec3(std::nanf(""), 0.0f, 0.0f)) - f(glm::vec3(-0.4375f, 0.0f, 0.0f))) < 1e-5f);

    DenseGrid empty;
    CHECK_FALSE(empty.valid());
    CHECK_THROWS_AS(empty.sample(glm::vec3(0.0f)), Error);
}

TEST_CASE("mesh SDF input validation", "[sdf-grid]") {
    const Mesh box = makeBoxMesh(0.4f);
    CHECK_THROWS_AS(buildMeshSdf(box, 7, 0.1f), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 513, 0.1f), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 0, 0.1f), Error);
    CHECK_THROWS_AS(buildMeshSdf(Mesh{}, 16, 0.1f), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 16, 0.0f), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 16, -0.1f), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 16, std::nanf("")), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 16, INFINITY), Error);
    CHECK_THROWS_AS(buildMeshSdf(box, 16, kMaxSdfBandObject * 1.01f), Error);

    Mesh badIndex = box;
    badIndex.triangles[3].y = uint32_t(box.positions.size());
    CHECK_THROWS_AS(buildMeshSdf(badIndex, 16, 0.1f), Error);
    Mesh outside = box;
    outside.positions[0].x = 0.51f;
    CHECK_THROWS_AS(buildMeshSdf(outside, 16, 0.1f), Error);
    Mesh nan = box;
    nan.positions[5].z = std::nanf("");
    CHECK_THROWS_AS(buildMeshSdf(nan, 16, 0.1f), Error);
    Mesh noTriangles = box;
    noTriangles.triangles.clear();
    CHECK_THROWS_AS(buildMeshSdf(noTriangles, 16, 0.1f), Error);

    // The smallest resolution builds.
    const DenseGrid g = buildMeshSdf(box, kMinSdfResolution, 0.1f);
    CHECK(g.valid());
    CHECK(g.resolution == kMinSdfResolution);
}

TEST_CASE("box SDF matches the analytic box within a voxel", "[sdf-grid]") {
    const float band = 0.1f;
    const DenseGrid grid = buildMeshSdf(makeBoxMesh(0.4f), 64, band);
    REQUIRE(grid.valid());
    const Sdf exact = [](const glm::dvec3& p) { return boxSdf(p, glm::dvec3(0.4)); };
    const ErrorStats s = compare(grid, exact, band);
    print("box 0.4, n=64", s);
    CHECK(s.count > 50000);
    CHECK(s.maxAbs <= 1.0);
    CHECK(s.meanAbs < 0.1);

    // An off-centre box with three different extents: catches swapped axes in the layout.
    const glm::dvec3 half(0.3, 0.2, 0.1), centre(0.05, -0.1, 0.15);
    const DenseGrid skew = buildMeshSdf(translatedScaledBox(half, centre), 48, band);
    const ErrorStats t = compare(skew, [&](const glm::dvec3& p) { return boxSdf(p, half, centre); }, band);
    print("box (0.3,0.2,0.1) at (0.05,-0.1,0.15), n=48", t);
    CHECK(t.maxAbs <= 1.0);
    CHECK(t.meanAbs < 0.1);
}

TEST_CASE("the grid's voxel centres are not off by half a voxel", "[sdf-grid]") {
    const float band = 0.1f;
    const DenseGrid grid = buildMeshSdf(makeBoxMesh(0.4f), 64, band);
    const Sdf exact = [](const glm::dvec3& p) { return boxSdf(p, glm::dvec3(0.4)); };
    const double h = grid.voxelSize();
    const ErrorStats aligned = compare(grid, exact, band);
    // Against the analytic field at centres moved by half a voxel along each axis, either way,
    // the grid must fit much worse than at the true centres.
    for (int axis = 0; axis < 3; ++axis)
        for (double sign : {-1.0, 1.0}) {
            glm::dvec3 shift(0.0);
            shift[axis] = sign * 0.5 * h;
            const ErrorStats shifted = compare(grid, exact, band, shift);
            INFO("axis " << axis << " sign " << sign << ": shifted mean " << shifted.meanAbs << ", aligned "
                         << aligned.meanAbs);
            std::printf("[sdf-grid] box vs analytic shifted by %+.1f voxel along axis %d: mean %.4f voxel "
                        "(aligned %.4f)\n", sign * 0.5, axis, shifted.meanAbs, aligned.meanAbs);
            CHECK(aligned.meanAbs < 0.25 * shifted.meanAbs);
        }

    // Directly: trilinear samples on each face of the box read zero (a half-voxel shift of the
    // grid reads +-0.5 voxel there).
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> onFace(-0.3f, 0.3f);
    double worst = 0.0;
    for (int i = 0; i < 600; ++i) {
        const int axis = i % 3;
        glm::vec3 p(onFace(rng), onFace(rng), onFace(rng));
        p[axis] = (i / 3) % 2 ? 0.4f : -0.4f;
        worst = std::max(worst, std::abs(double(grid.sample(p))) / h);
    }
    std::printf("[sdf-grid] box faces: worst |sample| %.4f voxel\n", worst);
    CHECK(worst < 0.1);
}

TEST_CASE("sphere SDF matches the analytic sphere within a voxel", "[sdf-grid]") {
    const float band = 0.1f;
    const DenseGrid grid = buildMeshSdf(makeSphereMesh(0.4f), 64, band);
    const ErrorStats s = compare(grid, [](const glm::dvec3& p) { return sphereSdf(p, 0.4); }, band);
    print("sphere 0.4, n=64", s);
    CHECK(s.count > 50000);
    CHECK(s.maxAbs <= 1.0);
    CHECK(s.meanAbs < 0.1);
}

TEST_CASE("band: far voxels hold the background with the right sign", "[sdf-grid]") {
    // A narrow band (raised to the 3-voxel minimum) has far voxels on both sides of the big box;
    // a wide one (past OpenVDB's trimming threshold of 4 voxels) only inside it, and outside a
    // small box.
    struct Case {
        float halfExtent, requestedBand;
        bool expectFarOutside, expectFarInside;
    };
    const Case cases[] = {{0.4f, 0.02f, true, true}, {0.4f, 0.2f, false, true}, {0.15f, 0.2f, true, false}};
    for (const Case& c : cases) {
        const uint32_t n = 32;
        const float band = effectiveSdfBand(n, c.requestedBand);
        CHECK(band == std::max(c.requestedBand, 3.0f / float(n)));
        const DenseGrid grid = buildMeshSdf(makeBoxMesh(c.halfExtent), n, c.requestedBand);
        const double h = grid.voxelSize();
        size_t farOutside = 0, farInside = 0, bad = 0;
        for (uint32_t z = 0; z < n; ++z)
            for (uint32_t y = 0; y < n; ++y)
                for (uint32_t x = 0; x < n; ++x) {
                    const double a = boxSdf(glm::dvec3(grid.centre(x, y, z)), glm::dvec3(c.halfExtent));
                    const float v = grid.at(x, y, z);
                    bad += std::abs(v) <= band ? 0 : 1;
                    if (a > band + h) {
                        ++farOutside;
                        bad += v > 0.0f && v <= band + h ? 0 : 1;
                    } else if (a < -(band + h)) {
                        ++farInside;
                        bad += v < 0.0f && v >= -(band + h) ? 0 : 1;
                    }
                }
        INFO("half extent " << c.halfExtent << ", requested band " << c.requestedBand << ", effective " << band);
        CHECK(bad == 0);
        CHECK((farOutside > 0) == c.expectFarOutside);
        CHECK((farInside > 0) == c.expectFarInside);
        // The cube's corners are outside; the centre is inside (deep inside for the big box).
        CHECK(grid.at(0, 0, 0) > 0.0f);
        CHECK(grid.at(n - 1, 0, n - 1) > 0.0f);
        CHECK(grid.at(n / 2, n / 2, n / 2) < 0.0f);
        if (c.expectFarOutside) CHECK(grid.at(0, n - 1, 0) == band);
        if (c.expectFarInside) CHECK(grid.at(n / 2, n / 2, n / 2) == -band);
    }
}

TEST_CASE("Suzanne's SDF sign agrees with ray parity", "[sdf-grid]") {
    const Mesh suzanne = loadSuzanne();
    const size_t open = test::openEdgeCount(suzanne);
    const float band = 0.1f;
    const DenseGrid grid = buildMeshSdf(suzanne, 64, band);
    const double h = grid.voxelSize();

    std::mt19937 rng(12345);
    const std::vector<glm::dvec3> dirs = randomDirections(rng, 5);
    // Points in the mesh's bounds plus a margin (the rest of the cube is trivially outside).
    const Aabb bounds = suzanne.bounds();
    const glm::dvec3 lo = glm::max(glm::dvec3(bounds.lo) - 0.05, -0.5);
    const glm::dvec3 hi = glm::min(glm::dvec3(bounds.hi) + 0.05, 0.5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    size_t tested = 0, inside = 0, mismatches = 0;
    for (int i = 0; i < 3000; ++i) {
        const glm::dvec3 p = lo + (hi - lo) * glm::dvec3(u(rng), u(rng), u(rng));
        if (unsignedDistance(suzanne, p) < 2.0 * h) continue;
        const bool parityInside = insideByParity(suzanne, p, dirs);
        const bool gridInside = grid.sample(glm::vec3(p)) < 0.0f;
        ++tested;
        inside += parityInside ? 1 : 0;
        mismatches += parityInside != gridInside ? 1 : 0;
        if (parityInside != gridInside)
            std::printf("[sdf-grid] suzanne sign mismatch at (%.4f, %.4f, %.4f): parity %s, grid %.4f voxel\n",
                        p.x, p.y, p.z, parityInside ? "inside" : "outside", grid.sample(glm::vec3(p)) / h);
    }
    std::printf("[sdf-grid] suzanne n=64: %zu triangles, %zu open edges, %zu points >= 2 voxels from the surface "
                "(%zu inside), %zu sign mismatches\n",
                suzanne.triangles.size(), open, tested, inside, mismatches);
    CHECK(tested > 2000);
    CHECK(inside > 100);
    // Ray parity decides inside/outside exactly only for a closed mesh. Suzanne is not one: 84
    // boundary edges, 16 on each eye (open shells set into the head) and 52 on the head. A ray
    // through an open eye shell flips the parity, so a tiny fraction may differ; the few such
    // points seen are inside the head, where the grid (OpenVDB's flood fill) is right.
    if (open == 0) CHECK(mismatches == 0);
    else CHECK(double(mismatches) <= 0.005 * double(tested));
}

TEST_CASE("Suzanne at resolution 256 builds", "[sdf-grid]") {
    const Mesh suzanne = loadSuzanne();
    const float band = 0.05f;
    const auto t0 = std::chrono::steady_clock::now();
    const DenseGrid fine = buildMeshSdf(suzanne, 256, band);
    const auto t1 = std::chrono::steady_clock::now();
    const DenseGrid coarse = buildMeshSdf(suzanne, 64, band);
    const auto t2 = std::chrono::steady_clock::now();
    const auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
    std::printf("[sdf-grid] suzanne build: n=256 %.0f ms, n=64 %.0f ms\n", ms(t1 - t0), ms(t2 - t1));
    REQUIRE(fine.valid());
    REQUIRE(fine.resolution == 256);

    // The fine grid tells the same inside/outside story as the coarse one away from the surface.
    std::mt19937 rng(99);
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    const float hc = coarse.voxelSize();
    size_t compared = 0, disagree = 0;
    for (int i = 0; i < 5000; ++i) {
        const glm::vec3 p(u(rng), u(rng), u(rng));
        const float c = coarse.sample(p);
        if (std::abs(c) < 2.0f * hc) continue;
        ++compared;
        disagree += (c < 0.0f) != (fine.sample(p) < 0.0f) ? 1 : 0;
    }
    CHECK(compared > 2000);
    CHECK(disagree == 0);
}

TEST_CASE("SDF cache: second load is a hit with identical values", "[sdf-grid]") {
    const fs::path dir = freshCacheDir("hit");
    const Mesh sphere = makeSphereMesh(0.4f);
    SdfCacheReport first, second;
    const uint64_t builds0 = meshSdfBuildCount();
    const DenseGrid a = loadOrBuildMeshSdf(sphere, 24, 0.1f, dir, &first);
    CHECK(first.outcome == SdfCacheOutcome::Built);
    CHECK(first.reason.empty());
    CHECK(fs::is_regular_file(first.file));
    CHECK(first.file.parent_path() == dir);
    CHECK(meshSdfBuildCount() == builds0 + 1);

    const DenseGrid b = loadOrBuildMeshSdf(sphere, 24, 0.1f, dir, &second);
    CHECK(second.outcome == SdfCacheOutcome::Hit);
    CHECK(second.file == first.file);
    CHECK(meshSdfBuildCount() == builds0 + 1); // nothing rebuilt
    CHECK(b.resolution == a.resolution);
    CHECK(b.values == a.values);
    CHECK(a.values == buildMeshSdf(sphere, 24, 0.1f).values);
    // Only the cache file is left in the directory (no temporaries).
    CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);
}

TEST_CASE("SDF cache: damaged or mismatching files are rebuilt", "[sdf-grid]") {
    const fs::path dir = freshCacheDir("damaged");
    const Mesh sphere = makeSphereMesh(0.4f);
    SdfCacheReport r;
    const DenseGrid good = loadOrBuildMeshSdf(sphere, 16, 0.1f, dir, &r);
    const fs::path file = r.file;
    const uintmax_t size = fs::file_size(file);
    REQUIRE(size == 40 + 16 * 16 * 16 * sizeof(float));

    // Each damage is rebuilt (with the right values, and the file repaired: the next load hits).
    auto expectRebuilt = [&](const std::string& what, const std::function<void()>& damage) {
        INFO(what);
        damage();
        const uint64_t builds = meshSdfBuildCount();
        SdfCacheReport rebuilt, again;
        CHECK(loadOrBuildMeshSdf(sphere, 16, 0.1f, dir, &rebuilt).values == good.values);
        CHECK(rebuilt.outcome == SdfCacheOutcome::Built);
        CHECK_FALSE(rebuilt.reason.empty());
        CHECK(meshSdfBuildCount() == builds + 1);
        CHECK(loadOrBuildMeshSdf(sphere, 16, 0.1f, dir, &again).values == good.values);
        CHECK(again.outcome == SdfCacheOutcome::Hit);
    };
    expectRebuilt("flipped value byte", [&] { overwriteBytes(file, size / 2, "\x7f\x7f\x7f\x7f"); });
    expectRebuilt("truncated", [&] { fs::resize_file(file, size / 2); });
    expectRebuilt("empty", [&] { fs::resize_file(file, 0); });
    expectRebuilt("one byte longer", [&] { fs::resize_file(file, size + 1); });
    expectRebuilt("bad magic", [&] { overwriteBytes(file, 0, "XXXX"); });
    expectRebuilt("future version", [&] { overwriteBytes(file, 8, std::string("\x63\0\0\0", 4)); });
    expectRebuilt("bad checksum", [&] { overwriteBytes(file, 32, "\x01"); });
    expectRebuilt("NaN value with a matching checksum", [&] {
        // A self-consistent file whose values are not a distance field is not trusted either.
        std::ifstream in(file, std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        in.close();
        const float nan = std::nanf("");
        std::memcpy(bytes.data() + 40 + 100 * sizeof(float), &nan, sizeof(nan));
        uint64_t h = 0xcbf29ce484222325ull; // FNV-1a 64 of the value bytes, as the format says
        for (size_t i = 40; i < bytes.size(); ++i) h = (h ^ uint8_t(bytes[i])) * 0x100000001b3ull;
        std::memcpy(bytes.data() + 32, &h, sizeof(h));
        std::ofstream(file, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
    });
    expectRebuilt("another key's file", [&] {
        // Same resolution and size, other band: a valid file, but not for this request.
        SdfCacheReport other;
        loadOrBuildMeshSdf(sphere, 16, 0.15f, dir, &other);
        REQUIRE(other.file != file);
        fs::copy_file(other.file, file, fs::copy_options::overwrite_existing);
    });

    // A non-empty directory where the file should be cannot be replaced: still the right grid.
    fs::remove(file);
    fs::create_directories(file / "sub");
    SdfCacheReport blocked;
    CHECK(loadOrBuildMeshSdf(sphere, 16, 0.1f, dir, &blocked).values == good.values);
    CHECK(blocked.outcome == SdfCacheOutcome::BuiltUncached);
    CHECK_FALSE(blocked.reason.empty());
}

TEST_CASE("SDF cache: keys follow resolution, band and geometry", "[sdf-grid]") {
    const Mesh box = makeBoxMesh(0.4f);
    const uint64_t key = meshSdfCacheKey(box, 32, 0.1f);
    CHECK(meshSdfCacheKey(box, 32, 0.1f) == key);
    CHECK(meshSdfCacheKey(box, 33, 0.1f) != key);
    CHECK(meshSdfCacheKey(box, 32, 0.11f) != key);
    Mesh moved = box;
    moved.positions[3].y += 1e-6f;
    CHECK(meshSdfCacheKey(moved, 32, 0.1f) != key);
    Mesh rewound = box;
    std::swap(rewound.triangles[0].y, rewound.triangles[0].z);
    CHECK(meshSdfCacheKey(rewound, 32, 0.1f) != key);
    Mesh renormalled = box;
    for (glm::vec3& n : renormalled.normals) n = -n;
    CHECK(meshSdfCacheKey(renormalled, 32, 0.1f) == key); // normals do not shape the field

    const fs::path dir = freshCacheDir("keys");
    SdfCacheReport a, b;
    loadOrBuildMeshSdf(box, 16, 0.1f, dir, &a);
    const DenseGrid g = loadOrBuildMeshSdf(box, 20, 0.1f, dir, &b);
    CHECK(a.file != b.file);
    CHECK(b.outcome == SdfCacheOutcome::Built);
    CHECK(g.resolution == 20);
    CHECK(meshSdfCacheFile(dir, key).filename().string().size() == std::string("mesh-sdf-0123456789abcdef.bin").size());
}

TEST_CASE("SDF cache: an unusable cache directory still gives a correct grid", "[sdf-grid]") {
    const fs::path dir = freshCacheDir("unwritable");
    const fs::path blocker = dir / "a-file";
    std::ofstream(blocker) << "not a directory";
    const Mesh sphere = makeSphereMesh(0.4f);
    const DenseGrid expected = buildMeshSdf(sphere, 16, 0.1f);

    // A path below a regular file can never be created (root included), and a regular file
    // cannot hold cache files.
    for (const fs::path& cacheDir : {blocker / "cache", blocker}) {
        INFO(cacheDir.string());
        SdfCacheReport r;
        const DenseGrid g = loadOrBuildMeshSdf(sphere, 16, 0.1f, cacheDir, &r);
        CHECK(r.outcome == SdfCacheOutcome::BuiltUncached);
        CHECK_FALSE(r.reason.empty());
        CHECK(g.values == expected.values);
    }
    SdfCacheReport off;
    CHECK(loadOrBuildMeshSdf(sphere, 16, 0.1f, fs::path(), &off).values == expected.values);
    CHECK(off.outcome == SdfCacheOutcome::BuiltUncached);
    CHECK(off.file.empty());

    // Invalid input is still an error, cache or not.
    CHECK_THROWS_AS(loadOrBuildMeshSdf(sphere, 4, 0.1f, dir), Error);
    CHECK_THROWS_AS(loadOrBuildMeshSdf(Mesh{}, 16, 0.1f, dir), Error);
}

TEST_CASE("default SDF cache directory follows the environment", "[sdf-grid]") {
    ScopedEnv home("HOME", "/home/someone");
    {
        ScopedEnv cache("MELDRT_CACHE_DIR", "/var/cache/meldrt-test");
        ScopedEnv xdg("XDG_CACHE_HOME", "/xdg");
        CHECK(defaultSdfCacheDir() == fs::path("/var/cache/meldrt-test"));
    }
    ScopedEnv cache("MELDRT_CACHE_DIR", nullptr);
    {
        ScopedEnv xdg("XDG_CACHE_HOME", "/xdg");
        CHECK(defaultSdfCacheDir() == fs::path("/xdg/meldrt"));
    }
    {
        ScopedEnv xdg("XDG_CACHE_HOME", "relative/ignored");
        CHECK(defaultSdfCacheDir() == fs::path("/home/someone/.cache/meldrt"));
    }
    ScopedEnv xdg("XDG_CACHE_HOME", nullptr);
    CHECK(defaultSdfCacheDir() == fs::path("/home/someone/.cache/meldrt"));
    ScopedEnv noHome("HOME", nullptr);
    CHECK(defaultSdfCacheDir().filename() == "meldrt-cache");
    CHECK(defaultSdfCacheDir().is_absolute());
}
