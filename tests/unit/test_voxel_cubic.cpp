// The per-voxel ray / trilinear-SDF cubic of Hybrid-B (shared/voxel_cubic.h) on the CPU: the cubic's
// coefficients against direct trilinear interpolation, the first-root solver against dense brute
// force over many seeded random voxels and rays, targeted hard cases (double and triple roots,
// tangent and grazing rays, roots at the segment ends, constant-sign, all-zero and linear voxels,
// rays along edges and through corners), the gradient, and that the header compiles as GLSL.
#include "shared/voxel_cubic.h"

#include "../common/test_random.h"

#include <catch2/catch_test_macros.hpp>

#include "../common/glsl_check.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>

using namespace meldrt;
using test::Rng;
using test::uniform;

namespace {

// Sanitizer / unoptimised builds run a tenth of the random cases (the brute force dominates).
#if defined(__SANITIZE_ADDRESS__) || !defined(__OPTIMIZE__)
constexpr int kRandomCases = 10000;
#else
constexpr int kRandomCases = 100000;
#endif
constexpr int kBruteSamples = 4096;

struct Voxel {
    glm::vec4 lo; // s000, s100, s010, s110
    glm::vec4 hi; // s001, s101, s011, s111
};

struct Segment {
    glm::vec3 o;
    glm::vec3 d;
    float t0;
    float t1;
};

// Corner s_xyz of the voxel (x is the first digit), as the header documents.
double corner(const Voxel& v, int x, int y, int z) {
    const glm::vec4& face = z ? v.hi : v.lo;
    return double(face[x + 2 * y]);
}

// Trilinear interpolation in double, straight from the textbook form.
double trilinearD(const Voxel& v, double x, double y, double z) {
    double r = 0.0;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i)
                r += corner(v, i, j, k) * (i ? x : 1.0 - x) * (j ? y : 1.0 - y) * (k ? z : 1.0 - z);
    return r;
}

double cubicD(const glm::vec4& c, double t) { return ((double(c.w) * t + c.z) * t + c.y) * t + c.x; }
double cubicSlopeD(const glm::vec4& c, double t) { return (3.0 * c.w * t + 2.0 * c.z) * t + c.y; }

// Bound on the float Horner error of the cubic at t (a few units of roundoff of sum |c_k t^k|).
double evalError(const glm::vec4& c, double t) {
    double a = std::abs(t);
    double s = std::abs(c.x) + std::abs(c.y) * a + std::abs(c.z) * a * a + std::abs(c.w) * a * a * a;
    return 8.0 * 0x1p-24 * s;
}

// The bisection tolerance the header states, plus float rounding of t itself.
double tTolerance(float t0, float t1) {
    double scale = std::max(std::abs(double(t0)), std::abs(double(t1)));
    return double(gpu::VOXEL_CUBIC_REL_TOL) * (double(t1) - double(t0)) + 4.0 * 0x1p-24 * scale;
}

// t is a zero of the float cubic in the header's sense: within eps, or within the bisection
// tolerance of a point where the float evaluation cannot tell the sign.
bool isZeroOf(const glm::vec4& c, double t, float t0, float t1) {
    double slack = std::abs(cubicSlopeD(c, t)) * tTolerance(t0, t1);
    return std::abs(cubicD(c, t)) <= double(gpu::VOXEL_CUBIC_ZERO_EPS) + evalError(c, t) + slack;
}

struct Brute {
    bool found = false;
    double t = 0.0;
    int signChanges = 0; // sample pairs that change sign (counted only with countAll)
    double minAbs = std::numeric_limits<double>::infinity();
};

// Dense sampling of the cubic (double evaluation of the float coefficients) over [t0, t1], then
// bisection on the first sample pair that changes sign (or the first exact zero sample).
Brute bruteForce(const glm::vec4& c, float t0, float t1, bool countAll = false) {
    Brute b;
    double a = t0, len = double(t1) - double(t0);
    double prevT = a, prevF = cubicD(c, a);
    b.minAbs = std::abs(prevF);
    if (prevF == 0.0) {
        b.found = true;
        b.t = a;
        return b;
    }
    for (int i = 1; i <= kBruteSamples; ++i) {
        double t = (i == kBruteSamples) ? double(t1) : a + len * double(i) / kBruteSamples;
        double f = cubicD(c, t);
        b.minAbs = std::min(b.minAbs, std::abs(f));
        if (f == 0.0 && !b.found) {
            b.found = true;
            b.t = t;
            if (!countAll) return b;
        }
        if ((f < 0.0) != (prevF < 0.0)) {
            ++b.signChanges;
            if (b.found) {
                prevT = t;
                prevF = f;
                continue;
            }
            double lo = prevT, hi = t;
            bool loNeg = prevF < 0.0;
            for (int k = 0; k < 80; ++k) {
                double m = 0.5 * (lo + hi);
                double fm = cubicD(c, m);
                if (fm == 0.0) {
                    lo = hi = m;
                    break;
                }
                if ((fm < 0.0) == loNeg) lo = m;
                else hi = m;
            }
            b.found = true;
            b.t = 0.5 * (lo + hi);
            if (!countAll) return b;
        }
        prevT = t;
        prevF = f;
    }
    return b;
}

// Clips o + t d to the unit cube (double slabs); false when it misses or only grazes a point.
bool clipToVoxel(glm::vec3 o, glm::vec3 d, float& t0, float& t1) {
    double lo = -1e30, hi = 1e30;
    for (int k = 0; k < 3; ++k) {
        if (std::abs(d[k]) < 1e-12f) {
            if (o[k] < 0.0f || o[k] > 1.0f) return false;
            continue;
        }
        double a = (0.0 - o[k]) / d[k], b = (1.0 - o[k]) / d[k];
        lo = std::max(lo, std::min(a, b));
        hi = std::min(hi, std::max(a, b));
    }
    if (!(hi > lo)) return false;
    t0 = float(lo);
    t1 = float(hi);
    return t1 > t0;
}

Voxel randomVoxel(Rng& rng) {
    Voxel v;
    for (int k = 0; k < 4; ++k) {
        v.lo[k] = uniform(rng, -1.0f, 1.0f);
        v.hi[k] = uniform(rng, -1.0f, 1.0f);
    }
    uint32_t kind = test::below(rng, 3);
    // A third alternate in sign like a checkerboard, so the cubic has up to 3 roots in the voxel
    // (the derivative split matters); a third get a common offset, so constant-sign voxels and near
    // misses are common too.
    if (kind == 1) {
        for (int k = 0; k < 4; ++k) {
            int x = k & 1, y = k >> 1;
            float sign = ((x + y) & 1) ? -1.0f : 1.0f;
            v.lo[k] = sign * uniform(rng, 0.3f, 1.0f) + uniform(rng, -0.3f, 0.3f);
            v.hi[k] = -sign * uniform(rng, 0.3f, 1.0f) + uniform(rng, -0.3f, 0.3f);
        }
    } else if (kind == 2) {
        float offset = uniform(rng, -1.2f, 1.2f);
        v.lo += glm::vec4(offset);
        v.hi += glm::vec4(offset);
    }
    return v;
}

// A random ray through the voxel: origin inside or outside, direction of random length; half the
// time the origin is moved to the entry point so that t0 = 0 as in the renderer.
Segment randomSegment(Rng& rng) {
    for (;;) {
        Segment s;
        s.o = test::randomVec(rng, -0.5f, 1.5f);
        s.d = test::randomUnit(rng) * uniform(rng, 0.25f, 4.0f);
        if (!clipToVoxel(s.o, s.d, s.t0, s.t1)) continue;
        if (test::below(rng, 2) == 0) {
            s.o = s.o + s.t0 * s.d;
            s.o = glm::clamp(s.o, glm::vec3(0.0f), glm::vec3(1.0f));
            s.t1 = s.t1 - s.t0;
            s.t0 = 0.0f;
            if (!(s.t1 > 0.0f)) continue;
        }
        return s;
    }
}

// Corners whose cubic along the main diagonal o = 0, d = (1,1,1), t in [0,1] is
// k0 + k1 t + k2 t^2 + k3 t^3: on the diagonal the trilinear form is the cubic Bernstein
// polynomial with coefficients s000, (s100+s010+s001)/3, (s110+s101+s011)/3, s111.
Voxel diagonalVoxel(double k0, double k1, double k2, double k3) {
    float b0 = float(k0);
    float b1 = float(k0 + k1 / 3.0);
    float b2 = float(k0 + 2.0 * k1 / 3.0 + k2 / 3.0);
    float b3 = float(k0 + k1 + k2 + k3);
    return Voxel{glm::vec4(b0, b1, b1, b2), glm::vec4(b1, b2, b2, b3)};
}

// Coefficients of s * (t - a)^2 (t - b) + e.
Voxel doubleRootVoxel(double s, double a, double b, double e) {
    return diagonalVoxel(s * (-a * a * b) + e, s * (a * a + 2.0 * a * b), s * (-2.0 * a - b), s);
}

// Linear field n . p + e sampled at the corners.
Voxel linearVoxel(glm::vec3 n, float e) {
    auto f = [&](float x, float y, float z) { return n.x * x + n.y * y + n.z * z + e; };
    return Voxel{glm::vec4(f(0, 0, 0), f(1, 0, 0), f(0, 1, 0), f(1, 1, 0)),
                 glm::vec4(f(0, 0, 1), f(1, 0, 1), f(0, 1, 1), f(1, 1, 1))};
}

struct Hit {
    bool hit;
    float t;
};

Hit solve(const Voxel& v, glm::vec3 o, glm::vec3 d, float t0, float t1) {
    glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, o, d);
    float t = -12345.0f;
    bool hit = gpu::voxelFirstRoot(c, t0, t1, t);
    return Hit{hit, t};
}

} // namespace

TEST_CASE("voxel cubic: coefficients equal trilinear interpolation along the ray", "[voxel-cubic]") {
    Rng rng(20260101u);
    double worst = 0.0, worstFloat = 0.0;
    for (int i = 0; i < 20000; ++i) {
        Voxel v = randomVoxel(rng);
        Segment s = randomSegment(rng);
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, s.o, s.d);
        for (int k = 0; k <= 16; ++k) {
            double t = double(s.t0) + (double(s.t1) - double(s.t0)) * k / 16.0;
            double x = double(s.o.x) + t * s.d.x, y = double(s.o.y) + t * s.d.y, z = double(s.o.z) + t * s.d.z;
            double exact = trilinearD(v, x, y, z);
            worst = std::max(worst, std::abs(cubicD(c, t) - exact));
            float tf = float(t);
            float viaFloat = gpu::voxelCubicEval(c, tf);
            float direct = gpu::voxelTrilinear(v.lo, v.hi, s.o + tf * s.d);
            worstFloat = std::max(worstFloat, double(std::abs(viaFloat - direct)));
        }
    }
    INFO("worst |cubic - trilinear| " << worst << ", float evaluation " << worstFloat);
    CHECK(worst <= 1e-5);
    CHECK(worstFloat <= 1e-5);
}

TEST_CASE("voxel cubic: coefficients of known fields", "[voxel-cubic]") {
    SECTION("main diagonal reproduces a prescribed cubic") {
        Voxel v = diagonalVoxel(0.25, -1.5, 2.0, -0.75);
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, glm::vec3(0.0f), glm::vec3(1.0f));
        CHECK(std::abs(c.x - 0.25f) < 1e-6f);
        CHECK(std::abs(c.y + 1.5f) < 1e-6f);
        CHECK(std::abs(c.z - 2.0f) < 1e-6f);
        CHECK(std::abs(c.w + 0.75f) < 1e-6f);
    }
    SECTION("linear fields have c2 = c3 = 0") {
        Rng rng(77u);
        for (int i = 0; i < 2000; ++i) {
            glm::vec3 n = test::randomVec(rng, -1.0f, 1.0f);
            float e = uniform(rng, -1.0f, 1.0f);
            Voxel v = linearVoxel(n, e);
            Segment s = randomSegment(rng);
            glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, s.o, s.d);
            double scale = std::max(1.0f, glm::length(s.d));
            INFO("case " << i);
            REQUIRE(std::abs(c.z) <= 1e-6 * scale * scale);
            REQUIRE(std::abs(c.w) <= 1e-6 * scale * scale * scale);
            REQUIRE(std::abs(c.y - glm::dot(n, s.d)) <= 1e-5 * scale);
            REQUIRE(std::abs(c.x - (glm::dot(n, s.o) + e)) <= 1e-5);
        }
    }
    SECTION("all-zero voxel has zero coefficients") {
        glm::vec4 c = gpu::voxelCubicCoefficients(glm::vec4(0.0f), glm::vec4(0.0f), glm::vec3(0.3f, 0.1f, 0.9f),
                                                  glm::vec3(0.5f, -0.2f, 0.1f));
        CHECK(c == glm::vec4(0.0f));
    }
}

TEST_CASE("voxel cubic: first root matches brute force on random voxels and rays", "[voxel-cubic]") {
    Rng rng(20261213u);
    int withRoot = 0, withoutRoot = 0, touches = 0, earlierThanBrute = 0, illConditioned = 0;
    int missed = 0, late = 0, spurious = 0, outside = 0, multiRoot = 0;
    double worstWellConditioned = 0.0;
    for (int i = 0; i < kRandomCases; ++i) {
        Voxel v = randomVoxel(rng);
        Segment s = randomSegment(rng);
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, s.o, s.d);
        float t = -1.0f;
        bool hit = gpu::voxelFirstRoot(c, s.t0, s.t1, t);
        Brute b = bruteForce(c, s.t0, s.t1, true);
        if (b.signChanges >= 2) ++multiRoot;
        double tol = tTolerance(s.t0, s.t1);
        if (hit && (t < s.t0 || t > s.t1)) {
            ++outside;
            continue;
        }
        if (b.found) {
            ++withRoot;
            if (!hit) {
                ++missed;
                UNSCOPED_INFO("missed root " << b.t << " in [" << s.t0 << ", " << s.t1 << "], c = " << c.x << " "
                                             << c.y << " " << c.z << " " << c.w);
                continue;
            }
            // Root shift the float evaluation can cause at the brute-force root (ill conditioning).
            double slope = std::abs(cubicSlopeD(c, b.t));
            double shift = evalError(c, b.t) / std::max(slope, 1e-30);
            if (shift > tol) ++illConditioned;
            double dt = double(t) - b.t;
            if (dt > tol + shift) {
                ++late;
                UNSCOPED_INFO("late: t " << t << ", brute " << b.t << ", tol " << tol << ", shift " << shift);
            } else if (dt < -(tol + shift)) {
                // Earlier than the first sampled sign change: must be a genuine zero (a touch, or a
                // pair of roots closer than the sample spacing).
                ++earlierThanBrute;
                if (!isZeroOf(c, t, s.t0, s.t1)) {
                    ++spurious;
                    UNSCOPED_INFO("early non-root: t " << t << ", f " << cubicD(c, t) << ", brute " << b.t);
                }
            } else if (shift <= tol) {
                worstWellConditioned = std::max(worstWellConditioned, std::abs(dt) / (double(s.t1) - double(s.t0)));
            }
        } else {
            ++withoutRoot;
            if (hit) {
                // No sign change anywhere: only a touch of zero within the stated epsilon is allowed.
                ++touches;
                if (!isZeroOf(c, t, s.t0, s.t1)) {
                    ++spurious;
                    UNSCOPED_INFO("spurious: t " << t << ", f " << cubicD(c, t) << ", min |f| " << b.minAbs);
                }
            }
        }
    }
    INFO("cases " << kRandomCases << ": " << withRoot << " with a sign change, " << withoutRoot << " without, " << multiRoot << " with 2+; "
                  << touches << " touches, " << earlierThanBrute << " earlier than brute force, " << illConditioned
                  << " ill-conditioned; worst well-conditioned |dt| / (t1 - t0) " << worstWellConditioned);
    CHECK(withRoot > kRandomCases / 4);
    CHECK(withoutRoot > kRandomCases / 10);
    CHECK(multiRoot > kRandomCases / 100);
    CHECK(outside == 0);
    CHECK(missed == 0);
    CHECK(late == 0);
    CHECK(spurious == 0);
    CHECK(worstWellConditioned <= 2.0 * gpu::VOXEL_CUBIC_REL_TOL);
}

TEST_CASE("voxel cubic: double and triple roots", "[voxel-cubic]") {
    const glm::vec3 o(0.0f), d(1.0f);
    SECTION("touching zero from above at a double root is a hit there") {
        Hit h = solve(doubleRootVoxel(-1.0, 0.3, 0.8, 0.0), o, d, 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.3f) < 1e-4f);
    }
    SECTION("touching zero from below at a double root is a hit there") {
        Hit h = solve(doubleRootVoxel(1.0, 0.3, 0.8, 0.0), o, d, 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.3f) < 1e-4f);
    }
    SECTION("a double root after the simple root") {
        // -(t - 0.7)^2 (t - 0.2): negative first, crosses at 0.2, touches at 0.7.
        Hit h = solve(doubleRootVoxel(-1.0, 0.7, 0.2, 0.0), o, d, 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.2f) < 1e-5f);
    }
    SECTION("lifted off zero: no touch, the later simple root") {
        Hit h = solve(doubleRootVoxel(-1.0, 0.3, 0.8, 1e-3), o, d, 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(h.t > 0.75f);
        Voxel v = doubleRootVoxel(-1.0, 0.3, 0.8, 1e-3);
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, o, d);
        Brute b = bruteForce(c, 0.0f, 1.0f);
        REQUIRE(b.found);
        CHECK(std::abs(h.t - b.t) < 1e-5);
    }
    SECTION("pushed through zero: the first of two close roots") {
        // -(t - 0.3)^2 (t - 0.8) - 1e-3 = 0 near t = 0.3 +- sqrt(1e-3 / 0.5).
        Voxel v = doubleRootVoxel(-1.0, 0.3, 0.8, -1e-3);
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, o, d);
        Hit h = solve(v, o, d, 0.0f, 1.0f);
        Brute b = bruteForce(c, 0.0f, 1.0f);
        REQUIRE(b.found);
        REQUIRE(h.hit);
        CHECK(b.t < 0.3);
        CHECK(std::abs(h.t - b.t) < 1e-5);
    }
    SECTION("a scaled direction measures t in units of |d|") {
        Hit h = solve(doubleRootVoxel(-1.0, 0.3, 0.8, 0.0), o, glm::vec3(2.0f), 0.0f, 0.5f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.15f) < 1e-4f);
    }
    SECTION("triple root") {
        // (t - 0.5)^3: |f| <= 1e-6 within 0.01 of the root, and it is a sign change.
        Hit h = solve(diagonalVoxel(-0.125, 0.75, -1.5, 1.0), o, d, 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.5f) <= 0.011f);
    }
}

TEST_CASE("voxel cubic: tangent and grazing rays", "[voxel-cubic]") {
    SECTION("tangent to the hyperbolic sheet xy = 1/4") {
        // f = xy - c; the ray (0,1,z) + t (1,-1,0) gives t (1 - t) - c, tangent at t = 0.5 for c = 1/4.
        auto sheet = [](float cc) {
            return Voxel{glm::vec4(-cc, -cc, -cc, 1.0f - cc), glm::vec4(-cc, -cc, -cc, 1.0f - cc)};
        };
        glm::vec3 o(0.0f, 1.0f, 0.3f), d(1.0f, -1.0f, 0.0f);
        Hit touch = solve(sheet(0.25f), o, d, 0.0f, 1.0f);
        REQUIRE(touch.hit);
        CHECK(std::abs(touch.t - 0.5f) < 1e-3f);
        Hit cross = solve(sheet(0.25f - 1e-3f), o, d, 0.0f, 1.0f); // roots 0.5 +- sqrt(1e-3)
        REQUIRE(cross.hit);
        CHECK(std::abs(cross.t - (0.5f - std::sqrt(1e-3f))) < 1e-4f);
        Hit miss = solve(sheet(0.25f + 1e-3f), o, d, 0.0f, 1.0f); // max f = -1e-3
        CHECK_FALSE(miss.hit);
    }
    SECTION("almost parallel to the plane z = 1/2") {
        Voxel plane = linearVoxel(glm::vec3(0.0f, 0.0f, 1.0f), -0.5f);
        // Starts 1e-4 above, descends 1e-4 over x in [0, 0.8]: crosses at t = 0.8.
        glm::vec3 o(0.0f, 0.2f, 0.5001f), d(1.0f, 0.3f, -1.25e-4f);
        float t0 = 0.0f, t1 = 1.0f;
        Hit h = solve(plane, o, d, t0, t1);
        glm::vec4 c = gpu::voxelCubicCoefficients(plane.lo, plane.hi, o, d);
        Brute b = bruteForce(c, t0, t1);
        REQUIRE(b.found);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - b.t) <= tTolerance(t0, t1));
        CHECK(std::abs(h.t - 0.8f) < 2e-3f);
        // Parallel 1e-4 above, and rising very slowly: never reaches zero.
        CHECK_FALSE(solve(plane, o, glm::vec3(1.0f, 0.3f, 0.0f), t0, t1).hit);
        CHECK_FALSE(solve(plane, o, glm::vec3(1.0f, 0.3f, 1e-6f), t0, t1).hit);
        // Inside the zero set: the whole segment is zero, the hit is at t0.
        Hit inPlane = solve(plane, glm::vec3(0.0f, 0.2f, 0.5f), glm::vec3(1.0f, 0.3f, 0.0f), 0.25f, 1.0f);
        REQUIRE(inPlane.hit);
        CHECK(inPlane.t == 0.25f);
    }
    SECTION("rays in a voxel face match brute force") {
        Rng rng(4242u);
        for (int i = 0; i < 2000; ++i) {
            Voxel v = randomVoxel(rng);
            float angle = uniform(rng, 0.0f, 6.2831853f);
            glm::vec3 o(uniform(rng, 0.0f, 1.0f), uniform(rng, 0.0f, 1.0f), float(i & 1));
            glm::vec3 d(std::cos(angle), std::sin(angle), 0.0f);
            float t0 = 0.0f, t1 = 0.0f;
            if (!clipToVoxel(o, d, t0, t1)) continue;
            glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, o, d);
            INFO("case " << i);
            REQUIRE(c.w == 0.0f); // dz = 0: at most quadratic
            Hit h = solve(v, o, d, t0, t1);
            Brute b = bruteForce(c, t0, t1);
            if (b.found) {
                REQUIRE(h.hit);
                REQUIRE(h.t <= b.t + tTolerance(t0, t1) + 1e-4);
                if (h.t < b.t - tTolerance(t0, t1)) REQUIRE(isZeroOf(c, h.t, t0, t1));
            } else if (h.hit) {
                REQUIRE(isZeroOf(c, h.t, t0, t1));
            }
        }
    }
}

TEST_CASE("voxel cubic: roots at the segment ends", "[voxel-cubic]") {
    Voxel v = linearVoxel(glm::vec3(1.0f, 0.0f, 0.0f), -0.5f); // f = x - 1/2, exact at the corners
    const glm::vec3 d(1.0f, 0.0f, 0.0f);
    const glm::vec3 o(0.0f, 0.4f, 0.7f);
    SECTION("root exactly at t0") {
        Hit h = solve(v, o, d, 0.5f, 1.0f);
        REQUIRE(h.hit);
        CHECK(h.t == 0.5f);
    }
    SECTION("root exactly at t1") {
        Hit h = solve(v, o, d, 0.0f, 0.5f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.5f) <= 1e-6f);
    }
    SECTION("root just past t1 is a miss") {
        CHECK_FALSE(solve(v, o, d, 0.0f, 0.49f).hit);
        CHECK_FALSE(solve(v, o, d, 0.51f, 1.0f).hit);
    }
    SECTION("a cubic root at t0 and t1 of a random ray") {
        Rng rng(99u);
        for (int i = 0; i < 1000; ++i) {
            Voxel r = randomVoxel(rng);
            Segment s = randomSegment(rng);
            glm::vec4 c = gpu::voxelCubicCoefficients(r.lo, r.hi, s.o, s.d);
            Brute b = bruteForce(c, s.t0, s.t1);
            if (!b.found || b.t <= double(s.t0) + 1e-3 || b.t >= double(s.t1) - 1e-3) continue;
            float root = float(b.t);
            INFO("case " << i << ", root " << root);
            Hit atStart = solve(r, s.o, s.d, root, s.t1);
            REQUIRE(atStart.hit);
            CHECK(std::abs(double(atStart.t) - b.t) <= tTolerance(root, s.t1) + 1e-6);
            Hit atEnd = solve(r, s.o, s.d, s.t0, root);
            REQUIRE(atEnd.hit);
            CHECK(std::abs(double(atEnd.t) - b.t) <= tTolerance(s.t0, root) + 1e-6);
        }
    }
    SECTION("degenerate segments") {
        CHECK_FALSE(solve(v, o, d, 0.8f, 0.2f).hit); // t1 < t0
        float nan = std::numeric_limits<float>::quiet_NaN();
        CHECK_FALSE(solve(v, o, d, nan, 1.0f).hit);
        CHECK_FALSE(solve(v, o, d, 0.0f, nan).hit);
        Hit point = solve(v, o, d, 0.5f, 0.5f); // a single point on the surface
        REQUIRE(point.hit);
        CHECK(point.t == 0.5f);
        CHECK_FALSE(solve(v, o, d, 0.25f, 0.25f).hit);
    }
}

TEST_CASE("voxel cubic: constant-sign, all-zero and linear voxels", "[voxel-cubic]") {
    Rng rng(31337u);
    SECTION("corners of one sign never hit") {
        for (int i = 0; i < 5000; ++i) {
            float sign = (i & 1) ? 1.0f : -1.0f;
            Voxel v;
            for (int k = 0; k < 4; ++k) {
                v.lo[k] = sign * uniform(rng, 1e-3f, 1.0f);
                v.hi[k] = sign * uniform(rng, 1e-3f, 1.0f);
            }
            Segment s = randomSegment(rng);
            INFO("case " << i);
            REQUIRE_FALSE(solve(v, s.o, s.d, s.t0, s.t1).hit);
        }
    }
    SECTION("all-zero voxel hits at t0") {
        for (int i = 0; i < 100; ++i) {
            Segment s = randomSegment(rng);
            Hit h = solve(Voxel{glm::vec4(0.0f), glm::vec4(0.0f)}, s.o, s.d, s.t0, s.t1);
            REQUIRE(h.hit);
            REQUIRE(h.t == s.t0);
        }
    }
    SECTION("linear fields hit at the analytic root") {
        int hits = 0;
        for (int i = 0; i < 5000; ++i) {
            glm::vec3 n = test::randomUnit(rng);
            float e = uniform(rng, -1.0f, 1.0f);
            Voxel v = linearVoxel(n, e);
            Segment s = randomSegment(rng);
            double slope = glm::dot(n, s.d);
            if (std::abs(slope) < 1e-2) continue; // conditioning: covered by the grazing cases
            double root = -(double(glm::dot(n, s.o)) + e) / slope;
            double fa = double(glm::dot(n, s.o)) + e + slope * s.t0;
            double fb = double(glm::dot(n, s.o)) + e + slope * s.t1;
            if (std::min(std::abs(fa), std::abs(fb)) <= 1e-5) continue; // near an end: a touch either way
            Hit h = solve(v, s.o, s.d, s.t0, s.t1);
            INFO("case " << i << ", root " << root << " in [" << s.t0 << ", " << s.t1 << "]");
            if ((fa < 0.0) != (fb < 0.0)) {
                REQUIRE(h.hit);
                REQUIRE(std::abs(h.t - root) <= tTolerance(s.t0, s.t1) + 1e-5 / std::abs(slope));
                ++hits;
            } else {
                REQUIRE_FALSE(h.hit);
            }
        }
        CHECK(hits > 500);
    }
}

TEST_CASE("voxel cubic: rays along edges and through corners", "[voxel-cubic]") {
    Voxel v{glm::vec4(-0.3f, 0.7f, 0.2f, 0.4f), glm::vec4(0.6f, -0.4f, -0.1f, 0.5f)};
    SECTION("along the x edge at y = z = 0: lerp(s000, s100)") {
        Hit h = solve(v, glm::vec3(0.0f), glm::vec3(1.0f, 0.0f, 0.0f), 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 0.3f) < 1e-6f);
    }
    SECTION("along the z edge at x = y = 1: lerp(s110, s111) stays positive") {
        CHECK_FALSE(solve(v, glm::vec3(1.0f, 1.0f, 0.0f), glm::vec3(0.0f, 0.0f, 1.0f), 0.0f, 1.0f).hit);
    }
    SECTION("along the y edge at x = 1, z = 1, backwards: lerp(s111, s101)") {
        // From (1,1,1) towards (1,0,1): 0.5 -> -0.4, zero at t = 5/9.
        Hit h = solve(v, glm::vec3(1.0f), glm::vec3(0.0f, -1.0f, 0.0f), 0.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - 5.0f / 9.0f) < 1e-6f);
    }
    SECTION("diagonal through opposite corners matches brute force") {
        glm::vec3 o(1.0f, 0.0f, 1.0f), d(-1.0f, 1.0f, -1.0f); // corner s101 to corner s010
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, o, d);
        CHECK(std::abs(c.x - (-0.4f)) < 1e-6f);
        CHECK(std::abs(gpu::voxelCubicEval(c, 1.0f) - 0.2f) < 1e-6f);
        Brute b = bruteForce(c, 0.0f, 1.0f);
        Hit h = solve(v, o, d, 0.0f, 1.0f);
        REQUIRE(b.found);
        REQUIRE(h.hit);
        CHECK(std::abs(h.t - b.t) <= tTolerance(0.0f, 1.0f));
    }
    SECTION("a ray that only touches a corner") {
        // Clipping leaves the single point t0 = t1 at corner (1,1,1).
        glm::vec3 o(2.0f, 0.0f, 1.0f), d(-1.0f, 1.0f, 0.0f);
        Voxel zeroCorner = v;
        zeroCorner.hi.w = 0.0f;
        Hit h = solve(zeroCorner, o, d, 1.0f, 1.0f);
        REQUIRE(h.hit);
        CHECK(h.t == 1.0f);
        CHECK_FALSE(solve(v, o, d, 1.0f, 1.0f).hit);
    }
}

TEST_CASE("voxel cubic: gradient of the trilinear field", "[voxel-cubic]") {
    Rng rng(5150u);
    for (int i = 0; i < 2000; ++i) {
        Voxel v = randomVoxel(rng);
        glm::vec3 p = test::randomVec(rng, 0.0f, 1.0f);
        glm::vec3 g = gpu::voxelTrilinearGradient(v.lo, v.hi, p);
        const double h = 1e-4;
        for (int k = 0; k < 3; ++k) {
            double a[3] = {p.x, p.y, p.z}, b[3] = {p.x, p.y, p.z};
            a[k] += h;
            b[k] -= h;
            double fd = (trilinearD(v, a[0], a[1], a[2]) - trilinearD(v, b[0], b[1], b[2])) / (2.0 * h);
            INFO("case " << i << ", axis " << k);
            REQUIRE(std::abs(g[k] - fd) < 1e-5);
        }
        REQUIRE(std::abs(gpu::voxelTrilinear(v.lo, v.hi, p) - trilinearD(v, p.x, p.y, p.z)) < 1e-6);
    }
    // A linear field's gradient is its normal everywhere.
    Voxel plane = linearVoxel(glm::vec3(0.25f, -0.5f, 0.75f), 0.1f);
    glm::vec3 g = gpu::voxelTrilinearGradient(plane.lo, plane.hi, glm::vec3(0.3f, 0.9f, 0.1f));
    CHECK(glm::length(g - glm::vec3(0.25f, -0.5f, 0.75f)) < 1e-6f);
}

TEST_CASE("voxel_cubic.h compiles as GLSL", "[voxel-cubic][glsl]") {
    test::requireCompilesAsGlsl("voxel_cubic", R"(#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_scalar_block_layout : require
#include "voxel_cubic.h"
layout(local_size_x = 64) in;
layout(scalar, binding = 0) readonly buffer A { vec4 inputs[]; };
layout(scalar, binding = 1) writeonly buffer B { vec4 results[]; };
void main() {
    uint i = gl_GlobalInvocationID.x;
    vec4 lo = inputs[4u * i];
    vec4 hi = inputs[4u * i + 1u];
    vec4 o = inputs[4u * i + 2u];
    vec4 d = inputs[4u * i + 3u];
    vec4 c = voxelCubicCoefficients(lo, hi, o.xyz, d.xyz);
    float t;
    bool hit = voxelFirstRoot(c, o.w, d.w, t);
    vec3 g = voxelTrilinearGradient(lo, hi, o.xyz + t * d.xyz);
    float f = voxelTrilinear(lo, hi, o.xyz);
    results[i] = vec4(hit ? t : -1.0f, g.x + f, g.y, g.z);
}
)");
}

TEST_CASE("voxel cubic: the slope is the derivative along the ray (> 0 where the ray leaves the solid)", "[voxel-cubic]") {
    Rng rng(20261215u);
    double worst = 0.0;
    for (int i = 0; i < 20000; ++i) {
        Voxel v = randomVoxel(rng);
        Segment s = randomSegment(rng);
        glm::vec4 c = gpu::voxelCubicCoefficients(v.lo, v.hi, s.o, s.d);
        double t = 0.5 * (double(s.t0) + double(s.t1));
        double h = 1e-3;
        double numeric = (cubicD(c, t + h) - cubicD(c, t - h)) / (2.0 * h);
        // The trilinear gradient dotted with the direction is the same derivative.
        glm::vec3 g = gpu::voxelTrilinearGradient(v.lo, v.hi, s.o + float(t) * s.d);
        double viaGradient = double(glm::dot(g, s.d));
        double slope = double(gpu::voxelCubicSlope(c, float(t)));
        worst = std::max({worst, std::abs(slope - numeric), std::abs(slope - viaGradient)});
    }
    INFO("worst slope error " << worst);
    CHECK(worst <= 1e-3);
}
