// Per-voxel ray / trilinear-SDF intersection of Hybrid-B (Söderlund, Evans and Akenine-Möller 2022,
// "Ray Tracing of Signed Distance Function Grids", JCGT 11(3)): inside one voxel the field is the
// trilinear interpolation of its 8 corner values, so along a ray it is a cubic in t; the first
// zero of that cubic on the clipped segment is the hit. Shared by GLSL (compute/intersection
// shaders) and C++ (CPU reference, unit tests).
//
// Conventions
//   Voxel-local space: the voxel is the unit cube [0,1]^3. A point is o + t d, d need not be unit
//   length (t is in units of |d|); the caller clips [t0, t1] to the voxel beforehand.
//   Corner values s_xyz (x, y, z in {0,1}, x is the first digit) travel as two vec4:
//     lo = (s000, s100, s010, s110)   the z = 0 face, index x + 2y
//     hi = (s001, s101, s011, s111)   the z = 1 face, index x + 2y
//   Corner values are best given in voxel units (distance / voxel size), so that the absolute
//   epsilon VOXEL_CUBIC_ZERO_EPS below means "1e-6 of a voxel".
//
// Root definition (voxelFirstRoot)
//   The segment is split at the real roots of the derivative 3 c3 t^2 + 2 c2 t + c1 that lie
//   inside (t0, t1), giving up to 3 sub-intervals on which the cubic is monotone. They are visited
//   in order; for each sub-interval [a, b]:
//     * if |f(a)| <= VOXEL_CUBIC_ZERO_EPS the hit is t = a (an exact zero, a root at t0, or a
//       double root / tangency that touches zero from either side within the epsilon);
//     * else if f(a) and f(b) have opposite signs (f(b) == 0 counts as the sign of "not negative",
//       and an f(b) == 0 that is not a sign change is caught as the next sub-interval's f(a)),
//       the hit is refined by bisection inside [a, b];
//   and finally |f(t1)| <= VOXEL_CUBIC_ZERO_EPS gives t = t1. A field that stays at least
//   VOXEL_CUBIC_ZERO_EPS away from zero on the segment is a miss, as is an empty or NaN segment
//   (t1 < t0). An all-zero voxel is therefore a hit at t0, and a ray that starts on the surface
//   hits at t0: callers that must not re-hit their own origin pass a t0 past it.
//
// Tolerance and cost
//   Bisection stops when the bracket is no wider than VOXEL_CUBIC_REL_TOL * (t1 - t0), when a
//   midpoint evaluates to exactly 0, or when float resolution is reached (the midpoint equals an
//   end); it runs at most VOXEL_CUBIC_MAX_ITERATIONS (32) steps (about 20 are needed for the
//   relative tolerance 1e-6, so the cap only bounds the loop). The returned midpoint is within
//   0.5e-6 (t1 - t0) of the root of the float-evaluated cubic, i.e. within about 0.9e-6 of a voxel
//   along the ray (the clipped segment is at most sqrt(3) voxels long), plus float rounding of t.
#ifndef MELDRT_SHARED_VOXEL_CUBIC_H
#define MELDRT_SHARED_VOXEL_CUBIC_H

#include "common.h"

MELDRT_NAMESPACE_BEGIN

// |f| at or below this counts as a zero (a touch / exact root); field units (voxel units advised).
SHARED_CONST float VOXEL_CUBIC_ZERO_EPS = 1e-6f;
// Bisection stops once the bracket is no wider than this fraction of the segment t1 - t0.
SHARED_CONST float VOXEL_CUBIC_REL_TOL = 1e-6f;
// Hard cap on bisection steps (fixed loop bound).
SHARED_CONST int VOXEL_CUBIC_MAX_ITERATIONS = 32;

// Bilinear weights of the face corners (00, 10, 01, 11) at (x, y).
SHARED_INLINE vec4 voxelBilinearWeights(float x, float y) {
    return vec4((1.0f - x) * (1.0f - y), x * (1.0f - y), (1.0f - x) * y, x * y);
}

// Trilinear interpolation of the corners at voxel-local point p (extrapolates outside [0,1]^3).
SHARED_INLINE float voxelTrilinear(IN(vec4) lo, IN(vec4) hi, IN(vec3) p) {
    vec4 w = voxelBilinearWeights(p.x, p.y);
    return (1.0f - p.z) * dot(lo, w) + p.z * dot(hi, w);
}

// Gradient of the trilinear field at voxel-local point p (per voxel-local unit; not normalised).
SHARED_INLINE vec3 voxelTrilinearGradient(IN(vec4) lo, IN(vec4) hi, IN(vec3) p) {
    vec4 wx = vec4(-(1.0f - p.y), 1.0f - p.y, -p.y, p.y);   // d/dx of the bilinear weights
    vec4 wy = vec4(-(1.0f - p.x), -p.x, 1.0f - p.x, p.x);   // d/dy of the bilinear weights
    vec4 w = voxelBilinearWeights(p.x, p.y);
    float gx = (1.0f - p.z) * dot(lo, wx) + p.z * dot(hi, wx);
    float gy = (1.0f - p.z) * dot(lo, wy) + p.z * dot(hi, wy);
    float gz = dot(hi, w) - dot(lo, w);
    return vec3(gx, gy, gz);
}

// Coefficients (c0, c1, c2, c3) of f(t) = c3 t^3 + c2 t^2 + c1 t + c0 = trilinear(o + t d).
// Derivation: with x = ox + t dx, y = oy + t dy, each bilinear weight of voxelBilinearWeights is a
// quadratic W0 + W1 t + W2 t^2 (below); a face value is then P(t) = dot(lo, W(t)) (z = 0) and
// Q(t) = dot(hi, W(t)) (z = 1), and f = (1 - z) P + z Q with 1 - z = (1 - oz) - t dz, z = oz + t dz:
//   c0 = (1-oz) P0 + oz Q0
//   c1 = (1-oz) P1 + oz Q1 + dz (Q0 - P0)
//   c2 = (1-oz) P2 + oz Q2 + dz (Q1 - P1)
//   c3 = dz (Q2 - P2)
// (the same cubic as the k0..k7 form of the paper, but with convex weights for o inside the voxel).
SHARED_INLINE vec4 voxelCubicCoefficients(IN(vec4) lo, IN(vec4) hi, IN(vec3) origin, IN(vec3) direction) {
    float ox = origin.x, oy = origin.y, oz = origin.z;
    float dx = direction.x, dy = direction.y, dz = direction.z;
    float ux = 1.0f - ox, uy = 1.0f - oy;
    float dxdy = dx * dy;
    vec4 w0 = vec4(ux * uy, ox * uy, ux * oy, ox * oy);
    vec4 w1 = vec4(-(dx * uy + dy * ux), dx * uy - ox * dy, ux * dy - dx * oy, ox * dy + oy * dx);
    vec4 w2 = vec4(dxdy, -dxdy, -dxdy, dxdy);
    float p0 = dot(lo, w0), p1 = dot(lo, w1), p2 = dot(lo, w2);
    float q0 = dot(hi, w0), q1 = dot(hi, w1), q2 = dot(hi, w2);
    float uz = 1.0f - oz;
    return vec4(uz * p0 + oz * q0,
                uz * p1 + oz * q1 + dz * (q0 - p0),
                uz * p2 + oz * q2 + dz * (q1 - p1),
                dz * (q2 - p2));
}

// The cubic at t (Horner).
SHARED_INLINE float voxelCubicEval(IN(vec4) c, float t) {
    return ((c.w * t + c.z) * t + c.y) * t + c.x;
}

// Its derivative at t: > 0 where the ray leaves the solid (the field rises along it).
SHARED_INLINE float voxelCubicSlope(IN(vec4) c, float t) {
    return (3.0f * c.w * t + 2.0f * c.z) * t + c.y;
}

// The real roots r0 <= r1 of the derivative 3 c3 t^2 + 2 c2 t + c1, clamped to [t0, t1]; a missing
// root (no real roots, c3 = 0, constant derivative) is reported as t1. Uses the cancellation-free
// form q = -(B + sign(B) sqrt(B^2 - 4AC)) / 2, roots q / A and C / q (so c3 ~ 0 gives the linear root
// C / q = -c1 / (2 c2) accurately and a huge q / A that the clamp removes).
SHARED_INLINE void voxelCubicSplitPoints(IN(vec4) c, float t0, float t1, OUT(float) r0, OUT(float) r1) {
    float A = 3.0f * c.w;
    float B = 2.0f * c.z;
    float C = c.y;
    float ra = t1;
    float rb = t1;
    float disc = B * B - 4.0f * A * C;
    if (disc >= 0.0f) {
        float sq = sqrt(disc);
        float q = -0.5f * (B + (B >= 0.0f ? sq : -sq));
        if (A != 0.0f) ra = q / A;
        if (q != 0.0f) rb = C / q;
    }
    // Clamp (also maps +-inf from a denormal A into the segment ends); NaN cannot arise for finite
    // inputs, but min/max keep the result inside [t0, t1] on most implementations anyway.
    ra = clamp(ra, t0, t1);
    rb = clamp(rb, t0, t1);
    r0 = min(ra, rb);
    r1 = max(ra, rb);
}

// Bisection of the bracket [a, b] with f(a) of sign `aNegative` and f(b) of the other sign.
SHARED_INLINE float voxelCubicBisect(IN(vec4) c, float a, float b, bool aNegative, float tol) {
    float lo = a;
    float hi = b;
    for (int i = 0; i < VOXEL_CUBIC_MAX_ITERATIONS; ++i) {
        if (hi - lo <= tol) break;
        float m = 0.5f * (lo + hi);
        if (m <= lo || m >= hi) break; // float resolution reached
        float fm = voxelCubicEval(c, m);
        if (fm == 0.0f) return m;
        if ((fm < 0.0f) == aNegative) lo = m;
        else hi = m;
    }
    return 0.5f * (lo + hi);
}

// The first t in [t0, t1] where the cubic `c` (from voxelCubicCoefficients) is zero, as defined at
// the top of this file. Returns false (t = t1) on a miss.
SHARED_INLINE bool voxelFirstRoot(IN(vec4) c, float t0, float t1, OUT(float) t) {
    t = t1;
    if (!(t1 >= t0)) return false;
    float r0;
    float r1;
    voxelCubicSplitPoints(c, t0, t1, r0, r1);
    float p[4];
    p[0] = t0;
    p[1] = r0;
    p[2] = r1;
    p[3] = t1;
    float tol = VOXEL_CUBIC_REL_TOL * (t1 - t0);
    float fa = voxelCubicEval(c, t0);
    // The first monotonic piece whose ends change sign is bisected after the loop: one call site
    // of the bisection (shader compilers unroll this loop and would copy it three times).
    bool bracketed = false;
    float a = t0;
    float b = t1;
    bool aNegative = false;
    for (int i = 0; i < 3; ++i) {
        a = p[i];
        b = p[i + 1];
        if (abs(fa) <= VOXEL_CUBIC_ZERO_EPS) {
            t = a;
            return true;
        }
        float fb = voxelCubicEval(c, b);
        if ((fa < 0.0f) != (fb < 0.0f)) {
            bracketed = true;
            aNegative = fa < 0.0f;
            break;
        }
        fa = fb;
    }
    if (bracketed) {
        t = voxelCubicBisect(c, a, b, aNegative, tol);
        return true;
    }
    if (abs(fa) <= VOXEL_CUBIC_ZERO_EPS) {
        t = t1;
        return true;
    }
    return false;
}

MELDRT_NAMESPACE_END

#endif
