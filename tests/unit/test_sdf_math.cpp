// The shared SDF math on the CPU: primitive distances against brute force over their generated
// meshes, exact normals against finite differences, both blend operators (exactness, order
// (in)dependence, weights, stability), the distance-bound property of blended fields, and
// dense-grid sampling (linear exactness, the lower bound outside the voxel-centre span).
#include "accel/cpu_scene_bvh.h"
#include "scene/builtin_meshes.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/sdf_blend.h"
#include "shared/sdf_field.h"
#include "shared/sdf_primitives.h"

#include <catch2/catch_test_macros.hpp>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numeric>
#include <random>
#include <vector>

#include "../common/sdf_test_objects.h"
#include "../common/test_random.h"

using namespace meldrt;

namespace {

using namespace meldrt::test;

glm::mat4 randomTransform(Rng& rng, float spread, float minScale, float maxScale) {
    glm::mat4 m = glm::translate(glm::mat4(1.0f), randomVec(rng, -spread, spread));
    m = glm::rotate(m, uniform(rng, 0.0f, 6.2831853f), randomUnit(rng));
    return glm::scale(m, glm::vec3(uniform(rng, minScale, maxScale)));
}

const uint32_t kPrimitiveKinds[] = {gpu::SDF_KIND_SPHERE, gpu::SDF_KIND_BOX, gpu::SDF_KIND_CAPSULE, gpu::SDF_KIND_TORUS};

// ---------------------------------------------------------------- brute-force mesh distance

using DVec = glm::dvec3;

// Closest point on triangle abc to p (Voronoi regions of vertices, edges, face).
DVec closestOnTriangle(const DVec& p, const DVec& a, const DVec& b, const DVec& c) {
    DVec ab = b - a, ac = c - a, ap = p - a;
    double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    DVec bp = p - b;
    double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    DVec cp = p - c;
    double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    double denom = 1.0 / (va + vb + vc);
    return a + ab * (vb * denom) + ac * (vc * denom);
}

double meshDistance(const Mesh& mesh, const DVec& p) {
    double best = 1e300;
    for (const glm::uvec3& t : mesh.triangles) {
        DVec q = closestOnTriangle(p, DVec(mesh.positions[t.x]), DVec(mesh.positions[t.y]), DVec(mesh.positions[t.z]));
        best = std::min(best, glm::length(p - q));
    }
    return best;
}

// Generalised winding number (solid angles, Van Oosterom and Strackee): +-1 inside, 0 outside.
double windingNumber(const Mesh& mesh, const DVec& p) {
    double sum = 0;
    for (const glm::uvec3& t : mesh.triangles) {
        DVec a = DVec(mesh.positions[t.x]) - p, b = DVec(mesh.positions[t.y]) - p, c = DVec(mesh.positions[t.z]) - p;
        double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
        double det = glm::dot(a, glm::cross(b, c));
        double den = la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la;
        sum += 2.0 * std::atan2(det, den);
    }
    return sum / (4.0 * 3.14159265358979323846);
}

Mesh primitiveMesh(uint32_t kind) {
    if (kind == gpu::SDF_KIND_SPHERE) return makeSphereMesh();
    if (kind == gpu::SDF_KIND_BOX) return makeBoxMesh();
    if (kind == gpu::SDF_KIND_CAPSULE) return makeCapsuleMesh();
    return makeTorusMesh();
}

// A point near the surface: on a random triangle, pushed along its normal.
glm::vec3 nearSurfacePoint(Rng& rng, const Mesh& mesh, float spread) {
    const glm::uvec3& t = mesh.triangles[below(rng, uint32_t(mesh.triangles.size()))];
    float u = uniform(rng, 0.0f, 1.0f), v = uniform(rng, 0.0f, 1.0f);
    if (u + v > 1.0f) { u = 1.0f - u; v = 1.0f - v; }
    glm::vec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
    glm::vec3 n = glm::normalize(glm::cross(b - a, c - a));
    return a + u * (b - a) + v * (c - a) + n * uniform(rng, -spread, spread);
}

// ---------------------------------------------------------------- scenes of primitives

gpu::GpuInstance primitiveInstance(const glm::mat4& world, uint32_t kind, const glm::vec3& color = glm::vec3(0.5f)) {
    return makeGpuInstance(world, 0, gpu::MASK_HYBRID_PROCEDURAL, color, kind);
}

CpuSdfScene sceneOf(const std::vector<gpu::GpuInstance>& instances, float pad,
                    std::vector<gpu::GpuSdfObject> objects = kindObjects(), std::vector<float> grid = {}) {
    std::vector<Aabb> boxes;
    for (const gpu::GpuInstance& inst : instances) boxes.push_back(paddedFieldBounds(inst.worldFromObject, pad));
    return CpuSdfScene({makeBoxMesh()}, instances, boxes, std::move(objects), std::move(grid));
}

gpu::ContributorList listOf(uint32_t n) {
    gpu::ContributorList list{};
    for (uint32_t k = 0; k < n; ++k) list.ids[k] = k;
    list.count = n;
    return list;
}

glm::vec3 centralGradient(const std::function<float(glm::vec3)>& f, const glm::vec3& p, float h) {
    glm::vec3 g;
    for (int a = 0; a < 3; ++a) {
        glm::vec3 e(0.0f);
        e[a] = h;
        g[a] = (f(p + e) - f(p - e)) / (2.0f * h);
    }
    return g;
}

// Where a primitive's distance is C1 but its curvature jumps (the box's face/edge/corner regions
// outside, the capsule's cylinder/cap seams), central differences straddling the seam err by
// ~h / distance: such points are excluded from the exact-normal comparison.
bool nearCurvatureJump(uint32_t kind, const glm::vec3& p, float margin) {
    if (kind == gpu::SDF_KIND_BOX) {
        glm::vec3 q = glm::abs(p) - 0.4f;
        return std::min({std::fabs(q.x), std::fabs(q.y), std::fabs(q.z)}) < margin;
    }
    if (kind == gpu::SDF_KIND_CAPSULE) return std::fabs(std::fabs(p.y) - 0.2f) < margin;
    return false;
}

// The thesis's Listing 3, for contrast: not a distance bound.
float thesisSmoothMin(float a, float b, float r) {
    float h = std::max(r - std::fabs(a - b), 0.0f);
    return std::min(a, b) - h * h / r;
}

struct Contribution {
    float d;
    glm::vec3 n, c;
};

gpu::FieldSample blendAll(const std::vector<Contribution>& cs, uint32_t op, float radius) {
    gpu::BlendAccumulator acc = gpu::blendInit();
    for (const Contribution& c : cs) gpu::blendAdd(acc, c.d, c.n, c.c, op, radius);
    return gpu::blendFinish(acc, op, radius);
}

float maxAbsDiff(const glm::vec3& a, const glm::vec3& b) {
    glm::vec3 d = glm::abs(a - b);
    return std::max(d.x, std::max(d.y, d.z));
}

} // namespace

// ================================================================ primitives

TEST_CASE("primitive distances match brute-force distances to their generated meshes", "[sdf-math]") {
    // Tolerance = the meshes' Hausdorff distance to the true surface (chord sag of 64 segments x
    // 32 rings for sphere and capsule, 96 x 48 for the torus); the box mesh is exact.
    struct Case { uint32_t kind; float tol; };
    const Case cases[] = {{gpu::SDF_KIND_SPHERE, 1.5e-3f}, {gpu::SDF_KIND_BOX, 1e-5f},
                          {gpu::SDF_KIND_CAPSULE, 1.0e-3f}, {gpu::SDF_KIND_TORUS, 1.0e-3f}};
    Rng rng(101);
    for (const Case& c : cases) {
        Mesh mesh = primitiveMesh(c.kind);
        double worst = 0.0;
        for (int i = 0; i < 300; ++i) {
            glm::vec3 p = i % 2 ? randomVec(rng, -0.7f, 0.7f) : nearSurfacePoint(rng, mesh, 0.05f);
            float d = gpu::sdfPrimitive(c.kind, p);
            double md = meshDistance(mesh, DVec(p));
            worst = std::max(worst, std::fabs(std::fabs(double(d)) - md));
            INFO("kind " << c.kind << " p " << p.x << " " << p.y << " " << p.z << " sdf " << d << " mesh " << md);
            CHECK(std::fabs(std::fabs(double(d)) - md) <= c.tol);
            if (std::fabs(d) > 2.0f * c.tol) CHECK((d < 0.0f) == (std::fabs(windingNumber(mesh, DVec(p))) > 0.5));
        }
        INFO("kind " << c.kind << " worst |sdf - mesh distance| " << worst);
        CHECK(worst <= c.tol);
    }
}

TEST_CASE("primitive normals are the exact gradient and never NaN", "[sdf-math]") {
    // Central differences with h = 1e-3: truncation ~ h^2 |f'''| / 6 < 2e-5 even on the torus
    // tube, rounding ~ 1e-7 / h. Points within a few h of a crease (box medial planes, centres)
    // fail the |gradient| = 1 filter and are skipped; at least 95% remain.
    Rng rng(202);
    const float h = 1e-3f;
    for (uint32_t kind : kPrimitiveKinds) {
        int compared = 0;
        const int total = 3000;
        for (int i = 0; i < total; ++i) {
            glm::vec3 p = randomVec(rng, -0.8f, 0.8f);
            if (nearCurvatureJump(kind, p, 3.0f * h)) continue;
            glm::vec3 fd = centralGradient([&](glm::vec3 x) { return gpu::sdfPrimitive(kind, x); }, p, h);
            float norm = glm::length(fd);
            if (std::fabs(norm - 1.0f) > 1e-3f) continue;
            ++compared;
            glm::vec3 n = gpu::sdfPrimitiveNormal(kind, p);
            INFO("kind " << kind << " p " << p.x << " " << p.y << " " << p.z);
            CHECK(std::fabs(glm::length(n) - 1.0f) < 1e-5f);
            CHECK(glm::length(n - fd / norm) < 1e-3f);
        }
        INFO("kind " << kind);
        CHECK(compared >= total * 95 / 100);
    }
    // Singular points: centre, the capsule's segment, the torus's core circle and axis, the box's
    // medial planes and the surfaces themselves.
    const glm::vec3 singular[] = {{0, 0, 0}, {0, 0.1f, 0}, {0, -0.2f, 0}, {0.28f, 0, 0}, {0, 0, -0.28f},
                                  {0.1f, 0.1f, 0}, {0.1f, 0.1f, 0.1f}, {0.4f, 0.4f, 0.4f}, {0, 0.4f, 0},
                                  {1e-30f, 0, 0}, {0, 1e-20f, 1e-20f}, {0.28f, 1e-25f, 0}};
    for (uint32_t kind : kPrimitiveKinds)
        for (const glm::vec3& p : singular) {
            glm::vec3 n = gpu::sdfPrimitiveNormal(kind, p);
            INFO("kind " << kind << " p " << p.x << " " << p.y << " " << p.z);
            CHECK((std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z)));
            CHECK(std::fabs(glm::length(n) - 1.0f) < 1e-5f);
            CHECK(std::isfinite(gpu::sdfPrimitive(kind, p)));
        }
}

// ================================================================ blend operators

TEST_CASE("quadratic smooth minimum: 1-Lipschitz form whose weight is its partial derivative", "[sdf-math]") {
    Rng rng(303);
    for (int i = 0; i < 2000; ++i) {
        float k = uniform(rng, 0.01f, 0.5f);
        float a = uniform(rng, -1.0f, 1.0f), b = a + uniform(rng, -2.0f * k, 2.0f * k);
        float d = gpu::smoothMinQuadratic(a, b, k);
        float w = gpu::smoothMinQuadraticWeight(a, b, k);
        CHECK(d == gpu::smoothMinQuadratic(b, a, k));
        CHECK(std::fabs(w + gpu::smoothMinQuadraticWeight(b, a, k) - 1.0f) < 1e-6f);
        CHECK(d <= std::min(a, b));
        CHECK(d >= std::min(a, b) - 0.25f * k - 1e-6f);
        if (std::fabs(a - b) >= k) CHECK(d == std::min(a, b));
        // dd/da = w, dd/db = 1 - w (double-precision differences of the float function would
        // only add rounding; h = 1e-3 k keeps truncation below 1e-3 of the slope's range).
        float eps = 1e-3f * k;
        if (std::fabs(std::fabs(a - b) - k) > 2.0f * eps) {
            float da = (gpu::smoothMinQuadratic(a + eps, b, k) - gpu::smoothMinQuadratic(a - eps, b, k)) / (2.0f * eps);
            float db = (gpu::smoothMinQuadratic(a, b + eps, k) - gpu::smoothMinQuadratic(a, b - eps, k)) / (2.0f * eps);
            CHECK(std::fabs(da - w) < 2e-2f);
            CHECK(std::fabs(db - (1.0f - w)) < 2e-2f);
        }
    }
    CHECK(gpu::smoothMinQuadratic(0.3f, 0.3f, 0.2f) == 0.3f - 0.05f);
    // Listing 3's slope with respect to b just above a = b is 2, just below it -1: a crease and
    // no distance bound.
    float e = 1e-3f;
    CHECK((thesisSmoothMin(0.3f, 0.3f + 2 * e, 0.2f) - thesisSmoothMin(0.3f, 0.3f + e, 0.2f)) / e > 1.9f);
    CHECK((thesisSmoothMin(0.3f, 0.3f - e, 0.2f) - thesisSmoothMin(0.3f, 0.3f - 2 * e, 0.2f)) / e < -0.9f);
}

TEST_CASE("a single contributor blends to itself exactly, with either operator", "[sdf-math]") {
    Rng rng(404);
    for (int i = 0; i < 1000; ++i) {
        Contribution c{uniform(rng, -5.0f, 5.0f), randomUnit(rng), randomVec(rng, 0.0f, 1.0f)};
        for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE}) {
            gpu::FieldSample s = blendAll({c}, op, uniform(rng, 0.001f, 1.0f));
            CHECK(s.distance == c.d);
            CHECK(s.color == c.c);
            CHECK(maxAbsDiff(s.normal, c.n) < 1e-6f);
        }
    }
    gpu::FieldSample none = gpu::blendFinish(gpu::blendInit(), gpu::BLEND_LSE, 0.1f);
    CHECK(none.distance == gpu::SDF_FAR_DISTANCE);
}

TEST_CASE("LSE is order independent; pairwise quadratic blending is not", "[sdf-math]") {
    Rng rng(505);
    for (int set = 0; set < 1000; ++set) {
        uint32_t n = 2 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS - 1);
        float radius = uniform(rng, 0.02f, 0.5f);
        std::vector<Contribution> cs;
        for (uint32_t k = 0; k < n; ++k) cs.push_back({uniform(rng, -0.3f, 0.5f), randomUnit(rng), randomVec(rng, 0, 1)});
        gpu::FieldSample ref = blendAll(cs, gpu::BLEND_LSE, radius);
        for (int perm = 0; perm < 20; ++perm) {
            std::shuffle(cs.begin(), cs.end(), rng);
            gpu::FieldSample s = blendAll(cs, gpu::BLEND_LSE, radius);
            CHECK(std::fabs(s.distance - ref.distance) <= 1e-5f);
            CHECK(maxAbsDiff(s.normal, ref.normal) <= 1e-5f);
            CHECK(maxAbsDiff(s.color, ref.color) <= 1e-5f);
        }
    }
    // Three contributors, quadratic: ((a, b), c) and ((c, b), a) differ by 5.5e-3 here.
    const float k = 0.2f;
    std::vector<Contribution> abc = {{0.0f, {1, 0, 0}, {1, 0, 0}}, {0.06f, {0, 1, 0}, {0, 1, 0}}, {0.12f, {0, 0, 1}, {0, 0, 1}}};
    std::vector<Contribution> cba(abc.rbegin(), abc.rend());
    float d1 = blendAll(abc, gpu::BLEND_QUADRATIC, k).distance;
    float d2 = blendAll(cba, gpu::BLEND_QUADRATIC, k).distance;
    INFO("quadratic abc " << d1 << " cba " << d2);
    CHECK(std::fabs(d1 - d2) > 5e-3f);
    CHECK(std::fabs(d1 - gpu::smoothMinQuadratic(gpu::smoothMinQuadratic(0.0f, 0.06f, k), 0.12f, k)) < 1e-7f);
    float l1 = blendAll(abc, gpu::BLEND_LSE, k).distance, l2 = blendAll(cba, gpu::BLEND_LSE, k).distance;
    CHECK(std::fabs(l1 - l2) <= 1e-6f);
}

TEST_CASE("LSE: sharpness 4 ln 2 / radius, faded softmax weights, stable for any magnitude", "[sdf-math]") {
    Rng rng(606);
    // Two equal distances dip by radius / 4 (like the quadratic form); n equal ones by
    // (radius / 4) log2 n.
    for (float radius : {0.01f, 0.1f, 0.37f})
        for (uint32_t n = 1; n <= gpu::MAX_BLEND_CONTRIBUTORS; ++n) {
            std::vector<Contribution> cs(n, Contribution{0.25f, {0, 1, 0}, {1, 1, 1}});
            float d = blendAll(cs, gpu::BLEND_LSE, radius).distance;
            CHECK(std::fabs(d - (0.25f - 0.25f * radius * std::log2(float(n)))) < 1e-6f);
        }
    // Weights against double-precision softmax times the fade (sdf_blend.h), read back through
    // one-hot colours.
    auto fade = [](double u, double radius) {
        double t = u / (double(gpu::LSE_REACH_RADII) * radius);
        if (t >= 1.0) return 0.0;
        double x = std::clamp((t - gpu::LSE_FADE_START) / (1.0 - gpu::LSE_FADE_START), 0.0, 1.0);
        return 1.0 - x * x * (3.0 - 2.0 * x);
    };
    for (int i = 0; i < 1000; ++i) {
        float radius = uniform(rng, 0.01f, 0.5f);
        std::vector<Contribution> cs;
        for (int k = 0; k < 3; ++k) {
            glm::vec3 onehot(0.0f);
            onehot[k] = 1.0f;
            cs.push_back({uniform(rng, -0.2f, 0.4f), randomUnit(rng), onehot});
        }
        double s = 4.0 * std::log(2.0) / radius, m = std::min({cs[0].d, cs[1].d, cs[2].d}), sum = 0;
        double w[3];
        for (int k = 0; k < 3; ++k)
            sum += (w[k] = std::exp(-s * (double(cs[k].d) - m)) * fade(double(cs[k].d) - m, radius));
        gpu::FieldSample b = blendAll(cs, gpu::BLEND_LSE, radius);
        for (int k = 0; k < 3; ++k) CHECK(std::fabs(b.color[k] - w[k] / sum) < 1e-5);
        CHECK(std::fabs(b.distance - (m - std::log(sum) / s)) < 1e-5);
        // Normals: the gradient, sum_k (w_k + h_k) n_k - (sum_k h_k) n_min with the fade's slope
        // term h (sdf_blend.h; 0 outside the fade band and for the minimum).
        auto slope = [&](double u) {
            double reach = double(gpu::LSE_REACH_RADII) * radius, t = u / reach;
            if (t >= 1.0 || t <= gpu::LSE_FADE_START) return 0.0;
            double x = (t - gpu::LSE_FADE_START) / (1.0 - gpu::LSE_FADE_START);
            return std::exp(-s * u) * 6.0 * x * (1.0 - x) / (1.0 - gpu::LSE_FADE_START) / (s * reach);
        };
        int kmin = int(std::min_element(cs.begin(), cs.end(), [](auto& a, auto& b) { return a.d < b.d; }) - cs.begin());
        glm::dvec3 nsum(0.0);
        for (int k = 0; k < 3; ++k) {
            double h = slope(double(cs[k].d) - m);
            nsum += (w[k] + h) * glm::dvec3(cs[k].n) - h * glm::dvec3(cs[kmin].n);
        }
        if (glm::length(nsum) > 1e-3 * sum) CHECK(maxAbsDiff(b.normal, glm::vec3(glm::normalize(nsum))) < 1e-4f);
    }
    // Magnitudes where exp(-s d) alone would underflow (s d ~ 1e7) or overflow (s d ~ -1e7).
    for (float base : {1e4f, -1e4f}) {
        std::vector<Contribution> cs = {{base, {1, 0, 0}, {1, 0, 0}}, {base + 1e-3f, {0, 1, 0}, {0, 1, 0}}};
        gpu::FieldSample b = blendAll(cs, gpu::BLEND_LSE, 1e-3f);
        double s = 4.0 * std::log(2.0) / 1e-3;
        double u = double(cs[1].d) - double(cs[0].d); // 1e-3 up to float spacing: in the fade
        double expect = double(base) - std::log(1.0 + std::exp(-s * u) * fade(u, 1e-3)) / s;
        CHECK(std::isfinite(b.distance));
        CHECK(std::fabs(b.distance - expect) < 2e-3); // float spacing at 1e4 is 1e-3
    }
}

TEST_CASE("blended primitive fields are distance bounds: |grad| <= 1 + 1e-2", "[sdf-math]") {
    // Central differences with h = 1e-3 world units of evalBlendedDistance; float rounding adds
    // ~1e-4 to each component. Listing 3's operator on the same contributors exceeds the bound,
    // which shows the check can fail.
    Rng rng(707);
    const float h = 1e-3f;
    float worst[2] = {0, 0}, worstThesis = 0, worstNormal = 0;
    int normalChecked = 0, normalClose = 0;
    for (int scene = 0; scene < 120; ++scene) {
        uint32_t n = 2 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS - 1);
        std::vector<gpu::GpuInstance> instances;
        for (uint32_t k = 0; k < n; ++k)
            instances.push_back(primitiveInstance(randomTransform(rng, 0.35f, 0.4f, 1.5f), kPrimitiveKinds[below(rng, 4)],
                                                  randomVec(rng, 0, 1)));
        float radius = uniform(rng, 0.05f, 0.4f);
        CpuSdfScene sdfScene = sceneOf(instances, radius);
        CpuSdfScene::Bind bind(sdfScene);
        gpu::ContributorList list = listOf(n);
        for (int i = 0; i < 150; ++i) {
            glm::vec3 p = randomVec(rng, -0.9f, 0.9f);
            for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE}) {
                auto f = [&](glm::vec3 x) { return gpu::evalBlendedDistance(x, list, op, radius, false); };
                glm::vec3 g = centralGradient(f, p, h);
                float norm = glm::length(g);
                worst[op] = std::max(worst[op], norm);
                INFO("scene " << scene << " op " << op << " p " << p.x << " " << p.y << " " << p.z);
                CHECK(norm <= 1.0f + 1e-2f);
                gpu::FieldSample s = gpu::evalBlendedField(p, list, op, radius, false);
                CHECK(s.distance == f(p));
                CHECK(std::fabs(glm::length(s.normal) - 1.0f) < 1e-5f);
                // The blended normal is the normalised exact gradient (weights = partial
                // derivatives); away from creases it matches the finite differences.
                if (norm > 0.2f) {
                    ++normalChecked;
                    float err = glm::length(s.normal - g / norm);
                    worstNormal = std::max(worstNormal, err);
                    if (err < 1e-2f) ++normalClose;
                }
            }
            auto thesis = [&](glm::vec3 x) {
                float d = 0;
                for (uint32_t k = 0; k < n; ++k) {
                    const gpu::GpuInstance& inst = instances[k];
                    glm::vec3 q = gpu::instanceObjectPoint(inst, x);
                    float dk = gpu::sdfPrimitive(inst.objectIndex, q) * inst.scale;
                    d = k == 0 ? dk : thesisSmoothMin(d, dk, radius);
                }
                return d;
            };
            worstThesis = std::max(worstThesis, glm::length(centralGradient(thesis, p, h)));
        }
    }
    INFO("max |grad|: quadratic " << worst[0] << ", LSE " << worst[1] << ", Listing 3 " << worstThesis);
    CHECK(worstThesis > 1.5f);
    INFO("normals within 1e-2 of the finite-difference direction: " << normalClose << " of " << normalChecked);
    CHECK(normalClose >= normalChecked * 98 / 100);
}

// ================================================================ grids and fields

namespace {

// A grid of resolution n filled with f at the voxel centres, after `offset` filler values.
std::vector<float> gridOf(uint32_t n, uint32_t offset, const std::function<float(glm::vec3)>& f) {
    std::vector<float> values(offset, 123.0f);
    for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
            for (uint32_t x = 0; x < n; ++x) {
                glm::vec3 c = -0.5f + (glm::vec3(float(x), float(y), float(z)) + 0.5f) / float(n);
                values.push_back(f(c));
            }
    return values;
}

float sphereField(glm::vec3 p) { return glm::length(p) - 0.4f; }

} // namespace

TEST_CASE("trilinear grid sampling reproduces linear fields exactly", "[sdf-math]") {
    Rng rng(808);
    for (int i = 0; i < 300; ++i) {
        uint32_t n = 2 + below(rng, 40), offset = below(rng, 50);
        glm::vec3 a = randomVec(rng, -2.0f, 2.0f);
        float b = uniform(rng, -1.0f, 1.0f);
        auto linear = [&](glm::vec3 p) { return glm::dot(a, p) + b; };
        CpuSdfData data;
        data.gridValues = gridOf(n, offset, linear);
        CpuSdfData::Bind bind(data);
        float hi = 0.5f - 0.5f / float(n);
        for (int j = 0; j < 100; ++j) {
            glm::vec3 p = randomVec(rng, -hi, hi);
            if (j == 0) p = glm::vec3(hi, -hi, hi); // a corner of the span: the last cell's far end
            INFO("n " << n << " p " << p.x << " " << p.y << " " << p.z);
            CHECK(std::fabs(gpu::sampleGrid(offset, n, p) - linear(p)) < 2e-5f);
        }
    }
    CpuSdfData single;
    single.gridValues = {0.7f};
    CpuSdfData::Bind bind(single);
    CHECK(gpu::sampleGrid(0, 1, glm::vec3(0.0f)) == 0.7f);
    CHECK(gpu::sampleGrid(0, 0, glm::vec3(0.0f)) == gpu::SDF_FAR_DISTANCE);
}

TEST_CASE("outside the voxel-centre span grids give a continuous lower bound", "[sdf-math]") {
    // For a grid of true distances: value <= true distance + the interpolation error at the span
    // boundary (< 1e-3 for n >= 16 on these fields), value >= distance to the cube [-0.4, 0.4]^3,
    // and no jump across the span boundary.
    Rng rng(909);
    auto boxField = [](glm::vec3 p) { return gpu::sdfBoxDistance(p, glm::vec3(0.3f, 0.2f, 0.4f)); };
    std::function<float(glm::vec3)> fields[] = {sphereField, boxField};
    for (uint32_t n : {16u, 33u})
        for (const auto& field : fields) {
            CpuSdfData data;
            data.gridValues = gridOf(n, 0, field);
            CpuSdfData::Bind bind(data);
            float hi = 0.5f - 0.5f / float(n);
            for (int i = 0; i < 2000; ++i) {
                glm::vec3 p = randomVec(rng, -3.0f, 3.0f);
                if (std::max({std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)}) <= hi) continue;
                float v = gpu::sampleGrid(0, n, p);
                INFO("n " << n << " p " << p.x << " " << p.y << " " << p.z << " value " << v << " true " << field(p));
                CHECK(v <= field(p) + 1e-3f);
                CHECK(v >= gpu::sdfBoxDistance(p, glm::vec3(0.4f)));
            }
            for (int i = 0; i < 500; ++i) { // across a face of the span
                int axis = int(below(rng, 3));
                glm::vec3 q = randomVec(rng, -hi, hi);
                q[axis] = below(rng, 2) ? hi : -hi;
                glm::vec3 out(0.0f);
                out[axis] = q[axis] > 0 ? 1e-3f : -1e-3f;
                float jump = std::fabs(gpu::sampleGrid(0, n, q + out) - gpu::sampleGrid(0, n, q - out));
                CHECK(jump <= 2e-3f * 1.01f + 1e-6f);
            }
        }
}

TEST_CASE("grid objects: fine or coarse grid, central-difference normals, zero-gradient fallback", "[sdf-math]") {
    const uint32_t coarse = 12, fine = 40;
    std::vector<float> values = gridOf(coarse, 0, sphereField);
    uint32_t fineOffset = uint32_t(values.size());
    std::vector<float> fineValues = gridOf(fine, 0, sphereField);
    values.insert(values.end(), fineValues.begin(), fineValues.end());
    uint32_t flatOffset = uint32_t(values.size());
    values.insert(values.end(), 8 * 8 * 8, 0.25f);
    std::vector<gpu::GpuSdfObject> objects(2);
    objects[0] = {gpu::SDF_KIND_GRID, 0, coarse, fineOffset, fine, 0, 0, 0};
    objects[1] = {gpu::SDF_KIND_GRID, flatOffset, 8, 0, 0, 0, 0, 0}; // no fine grid: coarse used
    CpuSdfData data;
    data.gridValues = values;
    data.objects = objects;
    CpuSdfData::Bind bind(data);
    Rng rng(1010);
    double errCoarse = 0, errFine = 0;
    for (int i = 0; i < 1000; ++i) {
        glm::vec3 p = randomUnit(rng) * uniform(rng, 0.25f, 0.45f);
        errCoarse += std::fabs(gpu::objectDistance(0, p, false) - sphereField(p));
        errFine += std::fabs(gpu::objectDistance(0, p, true) - sphereField(p));
        CHECK(glm::length(gpu::objectNormal(0, p, true) - glm::normalize(p)) < 1e-2f);
        // The coarse stencil (h = 1/12) must stay inside the voxel-centre span, where the field is
        // the interpolated sphere rather than the outside bound.
        if (glm::length(p) < 0.35f) CHECK(glm::length(gpu::objectNormal(0, p, false) - glm::normalize(p)) < 5e-2f);
        glm::vec3 inside = randomUnit(rng) * uniform(rng, 0.01f, 0.3f); // stencil within the flat span
        CHECK(gpu::objectDistance(1, inside, true) == 0.25f);
        CHECK(glm::length(gpu::objectNormal(1, inside, true) - glm::normalize(inside)) < 1e-6f);
    }
    INFO("mean error coarse " << errCoarse / 1000 << " fine " << errFine / 1000);
    CHECK(errFine < 0.5 * errCoarse);
}

TEST_CASE("evalBlendedField brings contributors to world space and skips objects without a field", "[sdf-math]") {
    Rng rng(1111);
    for (int i = 0; i < 200; ++i) {
        glm::vec3 c = randomVec(rng, -2.0f, 2.0f);
        float scale = uniform(rng, 0.2f, 3.0f);
        glm::mat4 world = glm::scale(glm::rotate(glm::translate(glm::mat4(1.0f), c), uniform(rng, 0.0f, 6.0f),
                                                 randomUnit(rng)), glm::vec3(scale));
        glm::vec3 color = randomVec(rng, 0, 1);
        std::vector<gpu::GpuInstance> instances = {primitiveInstance(world, gpu::SDF_KIND_SPHERE, color),
                                                   primitiveInstance(world, gpu::SDF_KIND_NONE)};
        CpuSdfScene sdfScene = sceneOf(instances, 0.1f);
        CpuSdfScene::Bind bind(sdfScene);
        glm::vec3 p = c + randomUnit(rng) * uniform(rng, 0.05f, 3.0f);
        for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE}) {
            gpu::FieldSample s = gpu::evalBlendedField(p, listOf(2), op, 0.2f, false);
            float expect = glm::length(p - c) - 0.4f * scale;
            CHECK(std::fabs(s.distance - expect) < 1e-5f * std::max(1.0f, std::fabs(expect)) + 2e-6f * scale);
            CHECK(glm::length(s.normal - glm::normalize(p - c)) < 1e-4f);
            CHECK(s.color == color);
        }
    }
    std::vector<gpu::GpuInstance> none = {primitiveInstance(glm::mat4(1.0f), gpu::SDF_KIND_NONE)};
    CpuSdfScene sdfScene = sceneOf(none, 0.1f);
    CpuSdfScene::Bind bind(sdfScene);
    CHECK(gpu::evalBlendedDistance(glm::vec3(0.0f), listOf(1), gpu::BLEND_LSE, 0.1f, false) == gpu::SDF_FAR_DISTANCE);
}
