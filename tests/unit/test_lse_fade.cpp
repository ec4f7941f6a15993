// The compactly supported LSE of shaders_glsl/shared/sdf_blend.h: each weight fades to exactly 0
// at the reach R = LSE_REACH_RADII radius, continuously; the blended distance stays
// 1-Lipschitz (partials >= 0 summing to 1) for up to MAX_BLEND_CONTRIBUTORS inputs; the
// evaluators share one arithmetic; the quadratic form is unchanged bit for bit; the proximity
// padding puts every contributor a list leaves out past the reach.
#include "scene/builtin_meshes.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/blend_regions.h"
#include "shared/sdf_blend.h"
#include "shared/sdf_field.h"

#include <catch2/catch_test_macros.hpp>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "../common/sdf_test_objects.h"
#include "../common/test_random.h"

using namespace meldrt;
using namespace meldrt::test;

namespace {

struct Term {
    float d;
    glm::vec3 n, c;
};

gpu::FieldSample blendAll(const std::vector<Term>& ts, uint32_t op, float radius) {
    gpu::BlendAccumulator acc = gpu::blendInit();
    for (const Term& t : ts) gpu::blendAdd(acc, t.d, t.n, t.c, op, radius);
    return gpu::blendFinish(acc, op, radius);
}

float blendDistance(const std::vector<float>& ds, uint32_t op, float radius) {
    gpu::DistanceBlend acc = gpu::distanceBlendInit();
    for (float d : ds) gpu::distanceBlendAdd(acc, d, op, radius);
    return gpu::distanceBlendFinish(acc, op, radius);
}

float maxAbsDiff(const glm::vec3& a, const glm::vec3& b) {
    glm::vec3 d = glm::abs(a - b);
    return std::max(d.x, std::max(d.y, d.z));
}

// The fade and weight in double, written from the formulas of sdf_blend.h.
double phi(double t) {
    if (t >= 1.0) return 0.0;
    double x = std::clamp((t - gpu::LSE_FADE_START) / (1.0 - gpu::LSE_FADE_START), 0.0, 1.0);
    return 1.0 - x * x * (3.0 - 2.0 * x);
}

double dphi(double t) { // d phi / d t
    if (t >= 1.0 || t <= gpu::LSE_FADE_START) return 0.0;
    double w = 1.0 - gpu::LSE_FADE_START;
    double x = (t - gpu::LSE_FADE_START) / w;
    return -6.0 * x * (1.0 - x) / w;
}

double sharpness(double radius) { return 4.0 * std::log(2.0) / radius; }

// Analytic partials dd/dd_j of the compactly supported LSE (sdf_blend.h's derivation).
std::vector<double> analyticPartials(const std::vector<double>& d, double radius) {
    double s = sharpness(radius), reach = gpu::LSE_REACH_RADII * radius;
    size_t k = size_t(std::min_element(d.begin(), d.end()) - d.begin());
    double m = d[k], sum = 0.0;
    std::vector<double> p(d.size(), 0.0);
    for (double x : d) sum += std::exp(-s * (x - m)) * phi((x - m) / reach);
    double rest = 0.0;
    for (size_t j = 0; j < d.size(); ++j) {
        if (j == k) continue;
        double u = d[j] - m;
        p[j] = std::exp(-s * u) * (phi(u / reach) - dphi(u / reach) / (s * reach)) / sum;
        rest += p[j];
    }
    p[k] = 1.0 - rest;
    return p;
}

} // namespace

TEST_CASE("LSE weights fade continuously to exactly 0 at the reach", "[sdf-math][lse]") {
    for (float radius : {0.01f, 0.1f, 0.25f, 3.0f}) {
        float reach = gpu::lseReach(radius);
        CHECK(reach == gpu::LSE_REACH_RADII * radius);
        CHECK(gpu::lseWeight(0.0f, radius) == 1.0f);
        CHECK(gpu::lseWeight(reach, radius) == 0.0f);
        CHECK(gpu::lseWeight(std::nextafter(reach, 1e30f), radius) == 0.0f);
        CHECK(gpu::lseWeight(2.0f * reach, radius) == 0.0f);
        CHECK(gpu::lseWeight(std::numeric_limits<float>::infinity(), radius) == 0.0f);
        CHECK(gpu::lseWeight(std::numeric_limits<float>::quiet_NaN(), radius) == 0.0f);
        CHECK(gpu::lseWeight(0.999f * reach, radius) > 0.0f);
        CHECK(gpu::lseWeight(0.999f * reach, radius) < 1e-5f);
        // Close range: plain LSE (phi = 1) up to the fade start.
        float u0 = gpu::LSE_FADE_START * reach;
        CHECK(std::fabs(gpu::lseWeight(u0, radius) - std::exp(-gpu::lseSharpness(radius) * u0)) < 1e-6f);
        // Decreasing, and each step of the sweep changes the weight by O(step) (the slope is at
        // most s + max|phi'| / R, about 5.2 / radius).
        const int steps = 20000;
        float du = 1.5f * reach / float(steps), prev = gpu::lseWeight(0.0f, radius), worst = 0.0f;
        for (int i = 1; i <= steps; ++i) {
            float w = gpu::lseWeight(float(i) * du, radius);
            CHECK(w <= prev);
            worst = std::max(worst, (prev - w) / du);
            prev = w;
        }
        INFO("radius " << radius << ": steepest weight slope " << worst * radius << " / radius");
        CHECK(worst * radius <= 5.3f);
    }
}

TEST_CASE("the LSE blend is continuous when one contributor crosses the reach; the old cut-off jumped",
          "[sdf-math][lse]") {
    // Three fixed contributors and a fourth swept from just above the minimum to past the reach
    // in steps of 1e-5 radius: distance, normal and colour move by O(step) per step.
    const float radius = 0.2f;
    const float reach = gpu::lseReach(radius);
    std::vector<Term> fixed = {{0.05f, glm::normalize(glm::vec3(1, 0.2f, 0)), {1, 0, 0}},
                               {0.09f, glm::normalize(glm::vec3(0, 1, 0.3f)), {0, 1, 0}},
                               {0.30f, glm::normalize(glm::vec3(0.2f, 0, 1)), {0, 0, 1}}};
    const glm::vec3 sweptN = glm::normalize(glm::vec3(-1, -0.5f, 0.2f)), sweptC(1, 1, 0);
    const float m = 0.05f;
    const int steps = 200000;
    const float from = m + 0.3f * reach, to = m + 1.3f * reach, step = (to - from) / float(steps);
    gpu::FieldSample prev{};
    float jumpD = 0.0f, jumpN = 0.0f, jumpC = 0.0f;
    for (int i = 0; i <= steps; ++i) {
        std::vector<Term> ts = fixed;
        ts.insert(ts.begin() + 1, Term{from + float(i) * step, sweptN, sweptC});
        gpu::FieldSample s = blendAll(ts, gpu::BLEND_LSE, radius);
        REQUIRE(std::isfinite(s.distance));
        if (i > 0) {
            jumpD = std::max(jumpD, std::fabs(s.distance - prev.distance));
            jumpN = std::max(jumpN, maxAbsDiff(s.normal, prev.normal));
            jumpC = std::max(jumpC, maxAbsDiff(s.color, prev.color));
        }
        prev = s;
    }
    INFO("largest change per step (" << step << "): distance " << jumpD << ", normal " << jumpN << ", colour " << jumpC);
    CHECK(jumpD <= 1.01f * step + 1e-7f); // 1-Lipschitz (plus rounding)
    CHECK(jumpN <= 30.0f * step / radius);
    CHECK(jumpC <= 30.0f * step / radius);
    // Past the reach the swept contributor changes nothing at all.
    std::vector<Term> without = fixed;
    std::vector<Term> with = fixed;
    with.insert(with.begin() + 1, Term{m + reach, sweptN, sweptC});
    gpu::FieldSample a = blendAll(with, gpu::BLEND_LSE, radius), b = blendAll(without, gpu::BLEND_LSE, radius);
    CHECK(a.distance == b.distance);
    CHECK(a.normal == b.normal);
    CHECK(a.color == b.color);

    // The old operator (plain LSE over the proximity list) cut a contributor off where its
    // padded box stopped overlapping (its distance about 2 radius above the surface) while its
    // weight there was still 16^-2 of the minimum's: one step of the sweep across that cut
    // moved the colour by ~3e-3, hundreds of steps' worth of the new operator's change.
    auto oldBlendColor = [&](float dSwept, bool listed) {
        double s = sharpness(radius), sum = 0.0;
        glm::dvec3 c(0.0);
        std::vector<Term> ts = fixed;
        if (listed) ts.push_back(Term{dSwept, sweptN, sweptC});
        for (const Term& t : ts) {
            double w = std::exp(-s * (double(t.d) - m));
            sum += w;
            c += w * glm::dvec3(t.c);
        }
        return glm::vec3(c / sum);
    };
    float cut = m + 2.0f * radius;
    float oldJump = maxAbsDiff(oldBlendColor(cut - 0.5f * step, true), oldBlendColor(cut + 0.5f * step, false));
    INFO("old cut-off colour jump " << oldJump);
    CHECK(oldJump > 100.0f * jumpC);
}

TEST_CASE("LSE partial derivatives are >= 0 and sum to 1 for 2..8 contributors", "[sdf-math][lse]") {
    Rng rng(2024);
    float worstMin = 1.0f, worstSum = 0.0f;
    for (int set = 0; set < 2000; ++set) {
        uint32_t n = 2 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS - 1);
        float radius = uniform(rng, 0.3f, 2.0f);
        float reach = gpu::lseReach(radius);
        std::vector<float> d(n);
        float m = uniform(rng, -0.5f, 0.5f);
        for (uint32_t j = 0; j < n; ++j) d[j] = m + uniform(rng, 0.0f, 1.2f * reach);
        // Some sets put every other contributor where the fade is steepest for the weights.
        if (set % 4 == 0)
            for (uint32_t j = 1; j < n; ++j) d[j] = d[0] + uniform(rng, 0.6f, 0.7f) * reach;
        const float h = 2e-4f * radius;
        float sum = 0.0f;
        std::vector<double> dd(d.begin(), d.end());
        std::vector<double> exact = analyticPartials(dd, radius);
        // Where two distances tie for the minimum while another term is in the fade band, the
        // partials jump (m = min switches; both sides are >= 0 and sum to 1): a central
        // difference there averages the sides, so only away from ties is it compared to them.
        std::vector<float> sorted = d;
        std::sort(sorted.begin(), sorted.end());
        bool tie = sorted[1] - sorted[0] < 4.0f * h;
        for (uint32_t j = 0; j < n; ++j) {
            std::vector<float> up = d, down = d;
            up[j] += h;
            down[j] -= h;
            float partial = (blendDistance(up, gpu::BLEND_LSE, radius) - blendDistance(down, gpu::BLEND_LSE, radius)) /
                            (up[j] - down[j]);
            INFO("set " << set << " n " << n << " j " << j << " partial " << partial << " analytic " << exact[j]);
            CHECK(partial >= -2e-3f);
            if (!tie) CHECK(std::fabs(partial - float(exact[j])) < 5e-3f);
            CHECK(exact[j] >= 0.0);
            worstMin = std::min(worstMin, partial);
            sum += partial;
        }
        INFO("set " << set << " sum of partials " << sum);
        CHECK(std::fabs(sum - 1.0f) < 5e-3f);
        worstSum = std::max(worstSum, std::fabs(sum - 1.0f));
    }
    INFO("smallest partial " << worstMin << ", largest |sum - 1| " << worstSum);
    CHECK(worstMin >= -2e-3f);
}

TEST_CASE("the worst case for the nearest contributor's partial keeps it >= 0 (8 contributors)", "[sdf-math][lse]") {
    // Seven others all at the u where exp(-s u) |phi'(u / R)| / (s R) peaks: the nearest one's
    // partial is smallest there: (1 - 7 h) / S with S = 1 + 7 g (sdf_blend.h), about 0.30.
    const double radius = 1.0, s = sharpness(radius), reach = gpu::LSE_REACH_RADII * radius;
    double worstT = 0.0, worstH = 0.0;
    for (int i = 0; i <= 100000; ++i) {
        double t = double(i) / 100000.0;
        double h = std::exp(-s * reach * t) * std::fabs(dphi(t)) / (s * reach);
        if (h > worstH) worstH = h, worstT = t;
    }
    INFO("max h " << worstH << " at t " << worstT);
    CHECK(worstH < 0.077);
    CHECK(7.0 * worstH < 0.54);
    std::vector<double> d(gpu::MAX_BLEND_CONTRIBUTORS, worstT * reach);
    d[0] = 0.0;
    std::vector<double> p = analyticPartials(d, radius);
    double g = std::exp(-s * worstT * reach) * phi(worstT);
    CHECK(std::fabs(p[0] - (1.0 - 7.0 * worstH) / (1.0 + 7.0 * g)) < 1e-9);
    CHECK(p[0] > 0.29);
    std::vector<float> df(d.begin(), d.end());
    float h = 1e-3f;
    std::vector<float> up = df, down = df;
    up[0] += h;
    down[0] -= h;
    float fd = (blendDistance(up, gpu::BLEND_LSE, float(radius)) - blendDistance(down, gpu::BLEND_LSE, float(radius))) / (2 * h);
    INFO("finite difference " << fd << " analytic " << p[0]);
    CHECK(std::fabs(fd - float(p[0])) < 2e-3f);
}

TEST_CASE("LSE: the close range is plain LSE, order does not matter, magnitudes stay finite", "[sdf-math][lse]") {
    Rng rng(77);
    // Equal distances dip by radius/4 log2 n as before.
    for (uint32_t n = 1; n <= gpu::MAX_BLEND_CONTRIBUTORS; ++n) {
        std::vector<float> ds(n, 0.25f);
        CHECK(std::fabs(blendDistance(ds, gpu::BLEND_LSE, 0.1f) - (0.25f - 0.025f * std::log2(float(n)))) < 1e-6f);
    }
    // Order independence with terms inside the fade band.
    for (int set = 0; set < 500; ++set) {
        uint32_t n = 2 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS - 1);
        float radius = uniform(rng, 0.05f, 0.5f), reach = gpu::lseReach(radius);
        std::vector<Term> ts;
        for (uint32_t k = 0; k < n; ++k)
            ts.push_back({uniform(rng, 0.0f, 1.1f * reach), randomUnit(rng), randomVec(rng, 0.0f, 1.0f)});
        gpu::FieldSample ref = blendAll(ts, gpu::BLEND_LSE, radius);
        for (int perm = 0; perm < 10; ++perm) {
            std::shuffle(ts.begin(), ts.end(), rng);
            gpu::FieldSample s = blendAll(ts, gpu::BLEND_LSE, radius);
            CHECK(std::fabs(s.distance - ref.distance) <= 1e-6f);
            CHECK(maxAbsDiff(s.normal, ref.normal) <= 1e-5f);
            CHECK(maxAbsDiff(s.color, ref.color) <= 1e-5f);
        }
    }
    // Any magnitude: finite, between the minimum minus the dip and the minimum.
    const float big = 3e38f;
    std::vector<std::vector<float>> sets = {{big, -big},       {1e30f, 1e30f, -1e30f}, {1e-30f, 2e-30f, 0.0f},
                                            {-big, -big, -big}, {gpu::SDF_FAR_DISTANCE, 0.1f},
                                            {gpu::SDF_FAR_DISTANCE, gpu::SDF_FAR_DISTANCE}};
    for (float radius : {1e-30f, 1e-6f, 0.1f, 1e6f, 1e30f})
        for (const std::vector<float>& ds : sets) {
            float m = *std::min_element(ds.begin(), ds.end());
            std::vector<Term> ts;
            for (float d : ds) ts.push_back({d, glm::vec3(0, 1, 0), glm::vec3(0.5f)});
            gpu::FieldSample s = blendAll(ts, gpu::BLEND_LSE, radius);
            INFO("radius " << radius << " first " << ds[0] << " -> " << s.distance);
            CHECK(std::isfinite(s.distance));
            CHECK(s.distance <= m);
            CHECK(s.distance >= m - std::log(float(ds.size())) / gpu::lseSharpness(radius) * 1.0001f - std::fabs(m) * 1e-6f);
            CHECK(std::isfinite(s.color.x));
            CHECK(s.distance == blendDistance(ds, gpu::BLEND_LSE, radius));
        }
    // radius <= 0: the hard minimum, the first of equal inputs wins.
    for (float radius : {0.0f, -1.0f}) {
        gpu::FieldSample s = blendAll({{0.3f, {1, 0, 0}, {1, 0, 0}}, {0.1f, {0, 1, 0}, {0, 1, 0}}, {0.1f, {0, 0, 1}, {0, 0, 1}}},
                                      gpu::BLEND_LSE, radius);
        CHECK(s.distance == 0.1f);
        CHECK(s.normal == glm::vec3(0, 1, 0));
        CHECK(s.color == glm::vec3(0, 1, 0));
    }
}

TEST_CASE("distance-only and full LSE blends agree bit for bit; skips are exact", "[sdf-math][lse]") {
    Rng rng(99);
    for (int set = 0; set < 2000; ++set) {
        uint32_t n = 1 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS);
        float radius = uniform(rng, 0.02f, 0.5f), reach = gpu::lseReach(radius);
        std::vector<Term> ts;
        std::vector<float> ds;
        for (uint32_t k = 0; k < n; ++k) {
            ts.push_back({uniform(rng, -0.2f, 0.2f + 1.5f * reach), randomUnit(rng), randomVec(rng, 0, 1)});
            ds.push_back(ts.back().d);
        }
        gpu::FieldSample full = blendAll(ts, gpu::BLEND_LSE, radius);
        CHECK(full.distance == blendDistance(ds, gpu::BLEND_LSE, radius));
        // Terms the reach or more above the minimum leave every output bit unchanged.
        float m = *std::min_element(ds.begin(), ds.end());
        std::vector<Term> kept;
        for (const Term& t : ts)
            if (t.d - m < reach) kept.push_back(t);
        gpu::FieldSample k = blendAll(kept, gpu::BLEND_LSE, radius);
        CHECK(k.distance == full.distance);
        CHECK(k.normal == full.normal);
        CHECK(k.color == full.color);
        // blendSkips skips exactly from the reach above the running minimum.
        CHECK(gpu::blendSkips(reach, 0.0f, 0.0f, 1u, gpu::BLEND_LSE, radius));
        CHECK_FALSE(gpu::blendSkips(std::nextafter(reach, 0.0f), 0.0f, 0.0f, 1u, gpu::BLEND_LSE, radius));
    }
    CHECK(gpu::blendReachGap(gpu::BLEND_LSE, 0.2f, 5) == gpu::lseReach(0.2f));
    CHECK(gpu::blendMaxDip(gpu::BLEND_LSE, 0.2f, 8) == std::log(8.0f) / gpu::lseSharpness(0.2f));
}

TEST_CASE("the quadratic blend is the pairwise fold of before, bit for bit", "[sdf-math][lse]") {
    Rng rng(5);
    for (int set = 0; set < 2000; ++set) {
        uint32_t n = 1 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS);
        float radius = uniform(rng, 0.0f, 0.5f);
        std::vector<Term> ts;
        for (uint32_t k = 0; k < n; ++k) ts.push_back({uniform(rng, -0.3f, 0.6f), randomUnit(rng), randomVec(rng, 0, 1)});
        // The fold as it was written before the LSE change.
        float dist = ts[0].d, wsum = 1.0f, nearest = ts[0].d;
        glm::vec3 nn = ts[0].n, nsum = ts[0].n, csum = ts[0].c;
        for (uint32_t k = 1; k < n; ++k) {
            const Term& t = ts[k];
            if (t.d < nearest) nearest = t.d, nn = t.n;
            float wa = gpu::smoothMinQuadraticWeight(dist, t.d, radius);
            dist = gpu::smoothMinQuadratic(dist, t.d, radius);
            wsum = wsum * wa + (1.0f - wa);
            nsum = nsum * wa + t.n * (1.0f - wa);
            csum = csum * wa + t.c * (1.0f - wa);
        }
        gpu::FieldSample s = blendAll(ts, gpu::BLEND_QUADRATIC, radius);
        CHECK(s.distance == dist);
        CHECK(s.normal == gpu::sdfSafeNormalize(nsum, nn));
        CHECK(s.color == csum / wsum);
    }
}

TEST_CASE("blend padding: quadratic the radius, LSE past the reach wherever the surface can be", "[sdf-math][lse]") {
    for (float radius : {0.01f, 0.1f, 0.25f, 2.0f}) {
        CHECK(gpu::blendPadding(gpu::BLEND_QUADRATIC, radius) == radius);
        float pad = gpu::blendPadding(gpu::BLEND_LSE, radius);
        CHECK(std::fabs(pad - 2.125f * radius) <= 1e-6f * radius);
        // A contributor left out of a list is more than pad from the point; near the blended
        // surface (|d| <= band) the minimum is at most band + ln(8) / s: the left-out one is at
        // least the reach above it.
        float band = gpu::LSE_PADDING_BAND_RADII * radius;
        float mMax = band + std::log(float(gpu::MAX_BLEND_CONTRIBUTORS)) / gpu::lseSharpness(radius);
        CHECK(pad - mMax >= gpu::lseReach(radius) * (1.0f - 1e-6f));
        CHECK(gpu::lseWeight((pad - mMax) * (1.0f + 1e-6f), radius) == 0.0f);
    }
    CHECK(gpu::blendPadding(gpu::BLEND_LSE, 0.0f) == 0.0f);
    CHECK(gpu::blendPadding(gpu::BLEND_QUADRATIC, -1.0f) == 0.0f);
}

namespace {

// The operator before the fade, plain LSE (double): m - ln(sum exp(-s (d_j - m))) / s over `list`.
double plainLse(const glm::vec3& p, const gpu::ContributorList& list, float radius) {
    std::vector<double> d;
    for (uint32_t k = 0; k < list.count; ++k) {
        gpu::GpuInstance inst = gpu::fetchInstance(list.ids[k]);
        gpu::GpuSdfObject obj = gpu::fetchSdfObject(inst.objectIndex);
        d.push_back(gpu::contributorDistance(inst, obj, gpu::instanceObjectPoint(inst, p), false));
    }
    double m = *std::min_element(d.begin(), d.end()), s = sharpness(radius), sum = 0.0;
    for (double x : d) sum += std::exp(-s * (x - m));
    return m - std::log(sum) / s;
}

// Where entries meet: the largest difference, over points on the blended surface, between the
// field an entry evaluates over its proximity list (gatherContributors) and the field over
// every instance, for random clusters of primitives whose proximity boxes are padded by
// padRadii radius (0: blendPadding), with the faded operator (plain = false) or the plain LSE
// of before. Returns {max distance difference / radius, points checked}.
std::pair<float, int> entrySeams(uint32_t seed, float padRadii, bool plain) {
    Rng rng(seed);
    float worst = 0.0f;
    int points = 0;
    for (int scene = 0; scene < 40; ++scene) {
        uint32_t n = 3 + below(rng, 6); // <= MAX_BLEND_CONTRIBUTORS: the full list is the truth
        float radius = uniform(rng, 0.05f, 0.2f);
        float pad = padRadii > 0.0f ? padRadii * radius : gpu::blendPadding(gpu::BLEND_LSE, radius);
        std::vector<gpu::GpuInstance> instances;
        std::vector<Aabb> boxes;
        glm::vec3 at(0.0f);
        for (uint32_t i = 0; i < n; ++i) {
            // A chain of instances whose surfaces are about 0..3 radii apart.
            float scale = uniform(rng, 0.4f, 1.0f);
            at += randomUnit(rng) * (0.8f * scale + uniform(rng, 0.0f, 3.0f) * radius);
            glm::mat4 m = glm::translate(glm::mat4(1.0f), at);
            m = glm::scale(glm::rotate(m, uniform(rng, 0.0f, 6.2831853f), randomUnit(rng)), glm::vec3(scale));
            uint32_t kind = gpu::SDF_KIND_SPHERE + below(rng, 4);
            instances.push_back(makeGpuInstance(m, 0, gpu::MASK_HYBRID_PROCEDURAL, randomVec(rng, 0, 1), kind));
            boxes.push_back(paddedFieldBounds(m, pad));
        }
        CpuSdfScene cpu({makeBoxMesh()}, instances, boxes, kindObjects());
        CpuSdfScene::Bind bind(cpu);
        gpu::ContributorList all{};
        for (uint32_t i = 0; i < n; ++i) all.ids[i] = i;
        all.count = n;
        for (int sample = 0; sample < 300; ++sample) {
            // A point on the blended surface near a random instance: projected along the field.
            uint32_t k = below(rng, n);
            glm::vec3 p = glm::vec3(instances[k].worldFromObject[3]) + randomUnit(rng) * 0.5f * instances[k].scale;
            for (int it = 0; it < 12; ++it) {
                gpu::FieldSample f = gpu::evalBlendedField(p, all, gpu::BLEND_LSE, radius, false);
                p -= f.distance * f.normal;
            }
            float surface = gpu::evalBlendedDistance(p, all, gpu::BLEND_LSE, radius, false);
            if (!(std::fabs(surface) <= 1e-3f * radius)) continue;
            double truth = plain ? plainLse(p, all, radius) : double(surface);
            ++points;
            for (uint32_t e = 0; e < n; ++e) {
                // The entry's traced volume: its model cube padded by the radius (sdf_trace.h).
                glm::vec3 q = gpu::instanceObjectPoint(instances[e], p);
                float h = gpu::MODEL_HALF_EXTENT + radius / instances[e].scale;
                if (std::fabs(q.x) > h || std::fabs(q.y) > h || std::fabs(q.z) > h) continue;
                gpu::ContributorList list = gpu::gatherContributors(e);
                double field = plain ? plainLse(p, list, radius)
                                     : double(gpu::evalBlendedDistance(p, list, gpu::BLEND_LSE, radius, false));
                worst = std::max(worst, float(std::fabs(field - truth) / radius));
            }
        }
    }
    return {worst, points};
}

} // namespace

TEST_CASE("with the LSE padding every entry sees the same field on the blended surface; radius padding did not",
          "[sdf-math][lse]") {
    auto [now, points] = entrySeams(31, 0.0f, false);
    auto [nowRadiusPad, points2] = entrySeams(31, 1.0f, false);
    auto [before, points3] = entrySeams(31, 1.0f, true); // before: plain LSE, padded by the radius
    INFO(points << " surface points: largest entry-vs-all difference / radius " << now << " (faded, blendPadding), "
                << nowRadiusPad << " (faded, radius padding), " << before << " (plain LSE, radius padding)");
    CHECK(points > 2000);
    CHECK(now <= 1e-5f); // rounding only (list order changes the summation order)
    CHECK(before > 1e-4f); // the old field had a step where an entry's box ends
}
