// Sphere tracing (Hart 1995; thesis 2.1.2) of the blended field of a contributor list, shared by
// GLSL and C++.
//
// Data-access contract: that of sdf_field.h (the field) and bvh_traversal.h (included for Ray;
// a GLSL includer defines its fetch functions too, as every MeldRT shader does).
//
// Steps never pass the surface of a field that is a distance bound (|f(x)| <= distance to the
// surface; sdf_blend.h keeps blends 1-Lipschitz), so the march cannot tunnel through thin
// features; it can only run out of steps (grazing rays converge linearly), and that counts as a
// miss, never as a hit past a surface. A plain step advances by the field value d: the ball of
// radius d around the point holds no surface. A relaxed step (after Keinert et al. 2014,
// "Enhanced sphere tracing") goes further, by up to 2 d / (1 - slope) with the field's slope
// along the ray over the last step: as far as the next ball still meets this one where the
// field is a plane. It is kept only if the two balls do cover the step (d + d' >= step, which
// also needs d' > 0); otherwise the march goes back to the plain step. So every step kept is
// covered by balls free of surface, as a plain one is, and the march reaches the first
// crossing as a plain one would (within the tolerance below). A march that starts inside and
// leaves that solid (fromOutside) takes plain steps until it is out; none of them is relaxed.
// Rays leaving a surface (shadow rays) gain most: plain steps grow by only (1 + sin phi) each
// at elevation phi; at 10-80 degrees relaxed ones take under half the evaluations
// (test_sphere_trace.cpp), and on the bench grid (64 instances, depth-5 regions) the C++
// reference reads 17 % fewer field values for Hybrid-A and 21 % fewer for SDF-only.
#ifndef MELDRT_SHARED_SPHERE_TRACE_H
#define MELDRT_SHARED_SPHERE_TRACE_H

#include "blend_regions.h"
#include "bvh_traversal.h"
#include "sdf_field.h"

MELDRT_NAMESPACE_BEGIN

// Most field evaluations of the march (a hit's refinement adds at most 1 + SPHERE_TRACE_REFINE_STEPS).
// Near a surface seen at elevation phi the march converges linearly, in ~ln(h0 / eps) / sin(phi)
// steps from height h0: 512 reaches the tolerance from h0 = 1 down to phi ~ 1.5 degrees.
SHARED_CONST uint SPHERE_TRACE_MAX_STEPS = 512u;
// A point counts as on the surface when the field is below SPHERE_TRACE_EPSILON * max(1, t)
// (world units): relative beyond t = 1, since float positions lose absolute precision with t.
SHARED_CONST float SPHERE_TRACE_EPSILON = 1.0e-4f;
// Refinement probes this many tolerances past the first point within tolerance.
SHARED_CONST float SPHERE_TRACE_PROBE = 4.0f;
SHARED_CONST uint SPHERE_TRACE_REFINE_STEPS = 3u;
// Relaxed steps: a margin under the planar limit 2 / (1 - slope), and a cap for slopes near 1
// (the limit grows without bound there, and curved fields bend away from it). 0.8-0.95 and 8-16
// measured the same on the bench grid; 0.9 and 8 read the fewest values.
SHARED_CONST float SPHERE_TRACE_RELAX_SAFETY = 0.9f;
SHARED_CONST float SPHERE_TRACE_RELAX_MAX = 8.0f;

SHARED_CONST uint SPHERE_TRACE_MISS = 0u;      // left [tEnter, tExit]
SHARED_CONST uint SPHERE_TRACE_HIT = 1u;
SHARED_CONST uint SPHERE_TRACE_EXHAUSTED = 2u; // ran out of steps (reported as a miss)

struct SphereTraceResult {
    uint status; // SPHERE_TRACE_*
    float t;     // hit: refined hit distance; otherwise where the march stopped
    uint steps;  // field evaluations of the march
    bool inside; // the field was negative at tEnter: the ray started inside the solid
};

SHARED_INLINE float sphereTraceTolerance(float t) {
    return SPHERE_TRACE_EPSILON * max(1.0f, t);
}

// cells: a blend region's cell grid (blendRegionCellList), or a whole walk for every contributor.
SHARED_INLINE float sphereTraceField(IN(Ray) ray, float t, IN(ContributorList) list, uint op, float radius, bool fine,
                                     IN(BlendRegionCellWalk) cells) {
    return evalBlendedDistance(ray.origin + t * ray.direction, blendRegionCellList(cells, list, t), op, radius, fine);
}

SHARED_INLINE float sphereTraceSecant(float tA, float dA, float tB, float dB) {
    return tA + (tB - tA) * (dA / (dA - dB)); // dA >= 0 > dB: no division by zero, result in [tA, tB]
}

// Phases of sphereTraceMarch.
SHARED_CONST uint SPHERE_TRACE_PHASE_MARCH = 0u;
SHARED_CONST uint SPHERE_TRACE_PHASE_PROBE = 1u;
SHARED_CONST uint SPHERE_TRACE_PHASE_REFINE = 2u;

// The march, with its outcome. A ray that starts inside (field < 0 at tEnter) hits at tEnter,
// unless fromOutside: then it first leaves that solid (steps of |field| plus one tolerance until
// the field exceeds the tolerance, so the exit crossing is never reported) and reports the first
// surface it then enters.
// Shadow rays of composed surfaces need that: their origin can lie just inside the blended
// solid where the triangle is the surface shown (see composition.h).
//
// Refinement: the first point tA within tolerance is outside (dA >= 0). If the field is negative
// at tB, one probe length further, SPHERE_TRACE_REFINE_STEPS Illinois steps (regula falsi that
// halves the value kept at a stale end, so it converges superlinearly) and a final secant inside
// [tA, tB] give an accurate crossing. Otherwise (the ray only grazes, or has left a very thin
// feature again) the hit is one more exact step, tA + dA, which still cannot pass the surface.
//
// It is one loop with one field evaluation per iteration: march steps, then the probe, then the
// refinement. Shader compilers inline everything, so a single call site of the field keeps the
// shader several times smaller than separate march and refinement loops would.
// cells: where the march evaluates only the contributors that matter (a blend region's cell
// grid: the same field, fewer evaluations), or a whole walk (sphereTraceMarch).
SHARED_INLINE SphereTraceResult sphereTraceMarchCells(IN(Ray) ray, float tEnter, float tExit, IN(ContributorList) list,
                                                      uint op, float radius, bool fine, bool fromOutside,
                                                      IN(BlendRegionCellWalk) cells) {
    SphereTraceResult r;
    r.status = SPHERE_TRACE_MISS;
    r.t = tEnter;
    r.steps = 0u;
    r.inside = false;
    if (!(tEnter <= tExit)) return r;
    float t = tEnter;
    float tA = 0.0f, dA = 0.0f, tB = 0.0f, dB = 0.0f;
    uint phase = SPHERE_TRACE_PHASE_MARCH;
    uint refined = 0u;
    int kept = 0; // which end the last refinement step kept: -1 tA, +1 tB
    bool leaving = false; // fromOutside, started inside: still on the way out
    // The last point an ordinary step left from, and its field value (> 0: there was one).
    float prevT = t, prevD = 0.0f;
    bool relaxed = false; // the step to t was longer than prevD
    for (uint i = 0u; i < SPHERE_TRACE_MAX_STEPS + 1u + SPHERE_TRACE_REFINE_STEPS; ++i) {
        float tEval = phase == SPHERE_TRACE_PHASE_MARCH ? t
                    : (phase == SPHERE_TRACE_PHASE_PROBE ? tB : sphereTraceSecant(tA, dA, tB, dB));
        float d = sphereTraceField(ray, tEval, list, op, radius, fine, cells);
        if (phase == SPHERE_TRACE_PHASE_MARCH) {
            r.steps += 1u;
            // The spheres of the last two points leave a gap (or t is inside): the relaxed step
            // to t could have crossed the surface, so t is not taken (never at the first step).
            bool rejected = relaxed && !(prevD + d >= t - prevT);
            if (!rejected) r.t = t;
            if (r.steps == 1u && d < 0.0f) {
                r.inside = true;
                if (!fromOutside) {
                    r.status = SPHERE_TRACE_HIT;
                    return r;
                }
                leaving = true;
            }
            if (rejected) {
                relaxed = false;
                t = prevT + prevD; // back to the plain step from prevT
            } else if (leaving && !(d > sphereTraceTolerance(t))) {
                // |d| bounds the distance to the exit crossing; the tolerance on top carries the
                // march past it, so the surface it leaves is never taken for one it enters.
                t += sphereTraceTolerance(t) + abs(d);
            } else if (d < sphereTraceTolerance(t)) {
                r.status = SPHERE_TRACE_HIT;
                if (!(d > 0.0f)) return r; // on the surface, or a rounding step just inside it
                tA = t;
                dA = d;
                tB = t + SPHERE_TRACE_PROBE * sphereTraceTolerance(t);
                phase = SPHERE_TRACE_PHASE_PROBE;
                continue;
            } else {
                // Outside (and out of any starting solid): an ordinary step.
                leaving = false;
                float step = d;
                if (prevD > 0.0f && t + d < tExit) {
                    float slope = (d - prevD) / max(t - prevT, 1e-30f);
                    float omega = slope < 1.0f ? SPHERE_TRACE_RELAX_SAFETY * 2.0f / (1.0f - slope) : SPHERE_TRACE_RELAX_MAX;
                    step = min(clamp(omega, 1.0f, SPHERE_TRACE_RELAX_MAX) * d, tExit - t);
                }
                relaxed = step > d;
                prevT = t;
                prevD = d; // >= the tolerance, so > 0
                t += step;
            }
            if (t > tExit) return r;
            if (r.steps == SPHERE_TRACE_MAX_STEPS) {
                r.status = SPHERE_TRACE_EXHAUSTED;
                return r;
            }
        } else if (phase == SPHERE_TRACE_PHASE_PROBE) {
            if (!(d < 0.0f)) {
                r.t = tA + dA;
                return r;
            }
            dB = d;
            phase = SPHERE_TRACE_PHASE_REFINE;
        } else {
            if (d < 0.0f) {
                tB = tEval;
                dB = d;
                if (kept == -1) dA *= 0.5f;
                kept = -1;
            } else {
                tA = tEval;
                dA = d;
                if (kept == 1) dB *= 0.5f;
                kept = 1;
            }
            refined += 1u;
            if (refined == SPHERE_TRACE_REFINE_STEPS) {
                r.t = sphereTraceSecant(tA, dA, tB, dB);
                return r;
            }
        }
    }
    return r; // not reached: every phase returns within the loop's bound
}

SHARED_INLINE SphereTraceResult sphereTraceMarch(IN(Ray) ray, float tEnter, float tExit, IN(ContributorList) list,
                                                 uint op, float radius, bool fine, bool fromOutside) {
    return sphereTraceMarchCells(ray, tEnter, tExit, list, op, radius, fine, fromOutside,
                                 blendRegionWholeWalk(ray, tEnter, tExit));
}

// Sphere traces ray (unit world direction) over [tEnter, tExit] through the blended field of
// `list` (operator op, radius, fine grids or coarse). On a hit, tHit is the refined distance
// (within [tEnter, tExit + SPHERE_TRACE_PROBE * tolerance]); on a miss it is tExit.
SHARED_INLINE bool sphereTraceFrom(IN(Ray) ray, float tEnter, float tExit, IN(ContributorList) list, uint op,
                                   float radius, bool fine, bool fromOutside, OUT(float) tHit) {
    SphereTraceResult r = sphereTraceMarch(ray, tEnter, tExit, list, op, radius, fine, fromOutside);
    tHit = r.status == SPHERE_TRACE_HIT ? r.t : tExit;
    return r.status == SPHERE_TRACE_HIT;
}

SHARED_INLINE bool sphereTrace(IN(Ray) ray, float tEnter, float tExit, IN(ContributorList) list, uint op, float radius,
                               bool fine, OUT(float) tHit) {
    return sphereTraceFrom(ray, tEnter, tExit, list, op, radius, fine, false, tHit);
}

MELDRT_NAMESPACE_END

#endif
