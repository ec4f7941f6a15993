// Built-in and primitive meshes: closed, outward-facing, consistent normals, analytic volume and
// bounds. Closedness is checked on positions (the box duplicates corners for flat normals).
#include "scene/builtin_meshes.h"

#include <catch2/catch_test_macros.hpp>

#include <glm/gtc/constants.hpp>

#include <cmath>
#include <map>
#include <string>
#include <utility>

using namespace meldrt;

namespace {

double signedVolume(const Mesh& m) {
    double v = 0.0;
    for (const glm::uvec3& t : m.triangles)
        v += glm::dot(glm::dvec3(m.positions[t.x]), glm::cross(glm::dvec3(m.positions[t.y]), glm::dvec3(m.positions[t.z])));
    return v / 6.0;
}

glm::dvec3 faceCross(const Mesh& m, const glm::uvec3& t) {
    const glm::dvec3 a(m.positions[t.x]), b(m.positions[t.y]), c(m.positions[t.z]);
    return glm::cross(b - a, c - a);
}

// Empty when well formed: indices in range, one unit normal per vertex, no degenerate
// triangles, vertex normals on the same side as every adjacent face.
std::string structureProblem(const Mesh& m) {
    if (m.positions.size() != m.normals.size()) return "normal count differs from vertex count";
    for (const glm::vec3& n : m.normals)
        if (std::abs(glm::length(n) - 1.0f) > 1e-5f) return "normal is not unit length";
    for (const glm::uvec3& t : m.triangles) {
        if (t.x >= m.positions.size() || t.y >= m.positions.size() || t.z >= m.positions.size()) return "index out of range";
        const glm::dvec3 f = faceCross(m, t);
        if (!(glm::length(f) > 1e-10)) return "degenerate triangle";
        for (int k = 0; k < 3; ++k)
            if (glm::dot(glm::dvec3(m.normals[t[k]]), f) <= 0.0) return "vertex normal disagrees with face normal";
    }
    return "";
}

// Empty when every edge (vertices welded by exact position) is used once in each direction,
// i.e. by exactly two consistently oriented triangles.
std::string closedProblem(const Mesh& m, bool byIndex) {
    std::map<std::tuple<float, float, float>, uint32_t> weld;
    std::vector<uint32_t> id(m.positions.size());
    for (size_t i = 0; i < m.positions.size(); ++i) {
        const glm::vec3& p = m.positions[i];
        id[i] = byIndex ? uint32_t(i) : weld.emplace(std::make_tuple(p.x, p.y, p.z), uint32_t(weld.size())).first->second;
    }
    std::map<std::pair<uint32_t, uint32_t>, int> directed;
    for (const glm::uvec3& t : m.triangles)
        for (int k = 0; k < 3; ++k) ++directed[{id[t[k]], id[t[(k + 1) % 3]]}];
    for (const auto& [edge, count] : directed) {
        if (count != 1) return "directed edge used " + std::to_string(count) + " times";
        auto back = directed.find({edge.second, edge.first});
        if (back == directed.end()) return "boundary edge";
    }
    return "";
}

void requireBounds(const Mesh& m, glm::vec3 lo, glm::vec3 hi, float tolerance) {
    const Aabb b = m.bounds();
    for (int a = 0; a < 3; ++a) {
        CHECK(std::abs(b.lo[a] - lo[a]) <= tolerance);
        CHECK(std::abs(b.hi[a] - hi[a]) <= tolerance);
    }
}

void requireClosedSolid(const Mesh& m, double volume, double relTolerance, bool watertightByIndex) {
    REQUIRE(structureProblem(m) == "");
    REQUIRE(closedProblem(m, false) == "");
    if (watertightByIndex) REQUIRE(closedProblem(m, true) == "");
    const double v = signedVolume(m);
    CHECK(v > 0.0);
    CHECK(std::abs(v - volume) <= relTolerance * volume);
}

constexpr double kPi = glm::pi<double>();

} // namespace

TEST_CASE("plane mesh is the unit square facing +Y", "[meshes]") {
    const Mesh m = makePlaneMesh();
    REQUIRE(m.triangles.size() == 2);
    REQUIRE(structureProblem(m) == "");
    for (const glm::uvec3& t : m.triangles) {
        const glm::dvec3 f = glm::normalize(faceCross(m, t));
        CHECK(f.y > 0.999999);
    }
    for (const glm::vec3& n : m.normals) CHECK(n == glm::vec3(0.0f, 1.0f, 0.0f));
    requireBounds(m, {-0.5f, 0.0f, -0.5f}, {0.5f, 0.0f, 0.5f}, 0.0f);
    CHECK(closedProblem(m, false) != ""); // open by design
}

TEST_CASE("sphere mesh is a closed UV sphere", "[meshes]") {
    for (float r : {0.4f, 1.0f, 0.05f}) {
        const Mesh m = makeSphereMesh(r);
        CHECK(m.triangles.size() >= 64 * 32);
        requireClosedSolid(m, 4.0 / 3.0 * kPi * r * r * r, 0.01, true);
        requireBounds(m, glm::vec3(-r), glm::vec3(r), 1e-6f * 4.0f * r);
        for (size_t i = 0; i < m.positions.size(); ++i) {
            CHECK(std::abs(glm::length(m.positions[i]) - r) <= 1e-5f * r);
            CHECK(glm::dot(m.normals[i], m.positions[i] / r) > 0.9999f); // smooth: radial normals
        }
    }
}

TEST_CASE("box mesh has flat faces and exact volume", "[meshes]") {
    for (float h : {0.4f, 1.0f, 0.25f}) {
        const Mesh m = makeBoxMesh(h);
        REQUIRE(m.positions.size() == 24);
        REQUIRE(m.triangles.size() == 12);
        requireClosedSolid(m, std::pow(2.0 * h, 3.0), 1e-6, false);
        requireBounds(m, glm::vec3(-h), glm::vec3(h), 0.0f);
        for (const glm::uvec3& t : m.triangles) {
            const glm::vec3 f(glm::normalize(faceCross(m, t)));
            for (int k = 0; k < 3; ++k) CHECK(glm::dot(m.normals[t[k]], f) > 0.999999f);
        }
    }
}

TEST_CASE("capsule mesh is closed around its Y segment", "[meshes]") {
    for (auto [r, hl] : {std::pair{0.2f, 0.2f}, std::pair{0.1f, 0.5f}, std::pair{0.3f, 0.0f}}) {
        const Mesh m = makeCapsuleMesh(r, hl);
        const double volume = kPi * r * r * 2.0 * hl + 4.0 / 3.0 * kPi * r * r * r;
        requireClosedSolid(m, volume, 0.01, true);
        requireBounds(m, {-r, -(hl + r), -r}, {r, hl + r, r}, 1e-5f);
        for (size_t i = 0; i < m.positions.size(); ++i) {
            // Distance to the inner segment is the radius everywhere.
            const glm::vec3 p = m.positions[i];
            const glm::vec3 closest(0.0f, glm::clamp(p.y, -hl, hl), 0.0f);
            CHECK(std::abs(glm::length(p - closest) - r) <= 1e-5f);
        }
    }
}

TEST_CASE("torus mesh is a closed ring in the XZ plane", "[meshes]") {
    for (auto [major, minor] : {std::pair{0.28f, 0.12f}, std::pair{1.0f, 0.25f}}) {
        const Mesh m = makeTorusMesh(major, minor);
        requireClosedSolid(m, 2.0 * kPi * kPi * major * minor * minor, 0.01, true);
        const float outer = major + minor;
        requireBounds(m, {-outer, -minor, -outer}, {outer, minor, outer}, 1e-3f * outer);
        for (const glm::vec3& p : m.positions) {
            const glm::vec2 xz(p.x, p.z);
            CHECK(std::abs(glm::length(glm::vec2(glm::length(xz) - major, p.y)) - minor) <= 1e-5f);
        }
    }
}
