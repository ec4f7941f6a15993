// Exact-distance reference of the blended field (see exact_blend.h).
//
// Sphere tracing with exact distances converges onto the surface, except where the winding
// number's sign jumps without a zero crossing (the w = 0.5 "membrane" that closes a hole):
// there a step lands past the jump, so a negative field value is bisected back to its sign
// change.
#include "frame/exact_blend.h"

#include "core/error.h"
#include "frame/sdf_scene.h"
#include "sdf/mesh_distance.h"
#include "shared/sdf_blend.h"
#include "shared/shading.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <thread>

namespace meldrt {
namespace {

constexpr double kHitEpsilon = 1e-5;   // world units: converged when the field is below this
constexpr uint32_t kMaxSteps = 4000;
constexpr double kShadowOffset = 1e-3; // world units along the normal, clear of kHitEpsilon
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Contributor {
    glm::dmat4 objectFromWorld{1.0};
    glm::dmat3 rotation{1.0}; // world from object without the scale
    double scale = 1.0;
    glm::vec3 color{0.0f};
    const MeshDistance* mesh = nullptr; // null: the primitive below
    uint32_t primitive = 0;
    glm::dvec3 lo{0.0}, hi{0.0}; // world box of the surface: distance lower bound
};

struct WorldTriangle {
    glm::dvec3 a, b, c;
    glm::vec3 color;
};

struct Sample {
    double distance = kInf;
    glm::dvec3 normal{0.0, 1.0, 0.0};
    glm::vec3 color{0.0f};
};

double boxDistance(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
    return glm::length(glm::max(glm::max(lo - p, p - hi), glm::dvec3(0.0)));
}

// Möller-Trumbore; t in (tMin, best) or kInf.
double intersect(const WorldTriangle& tri, const glm::dvec3& o, const glm::dvec3& d, double tMin) {
    const glm::dvec3 e1 = tri.b - tri.a, e2 = tri.c - tri.a, pv = glm::cross(d, e2);
    const double det = glm::dot(e1, pv);
    if (std::abs(det) < 1e-18) return kInf;
    const double inv = 1.0 / det;
    const glm::dvec3 tv = o - tri.a;
    const double u = glm::dot(tv, pv) * inv;
    if (u < 0.0 || u > 1.0) return kInf;
    const glm::dvec3 qv = glm::cross(tv, e1);
    const double v = glm::dot(d, qv) * inv;
    if (v < 0.0 || u + v > 1.0) return kInf;
    const double t = glm::dot(e2, qv) * inv;
    return t > tMin ? t : kInf;
}

class ExactScene {
public:
    ExactScene(const Scene& scene, float timeS, const gpu::FrameConstants& fc) : fc_(fc) {
        for (size_t i = 0; i < scene.instances.size(); ++i) {
            const Instance& inst = scene.instances[i];
            const Object& obj = scene.objects[inst.objectIndex];
            const glm::dmat4 worldFromObject(scene.worldFromObject(i, timeS));
            const Mesh& mesh = scene.meshes[obj.meshIndex];
            if (obj.type == ObjectType::Triangle) {
                auto world = [&](uint32_t v) { return glm::dvec3(worldFromObject * glm::dvec4(glm::dvec3(mesh.positions[v]), 1.0)); };
                for (const glm::uvec3& t : mesh.triangles) triangles_.push_back({world(t.x), world(t.y), world(t.z), obj.color});
                continue;
            }
            Contributor c;
            c.objectFromWorld = glm::inverse(worldFromObject);
            c.scale = double(inst.scale);
            c.rotation = glm::dmat3(worldFromObject) / c.scale;
            c.color = obj.color;
            if (obj.primitive == Primitive::None) c.mesh = meshDistance(obj.meshIndex, mesh);
            else c.primitive = sdfPrimitiveKind(obj.primitive);
            const Aabb b = mesh.bounds();
            c.lo = glm::dvec3(kInf);
            c.hi = glm::dvec3(-kInf);
            for (int k = 0; k < 8; ++k) {
                const glm::dvec3 corner((k & 1) ? b.hi.x : b.lo.x, (k & 2) ? b.hi.y : b.lo.y, (k & 4) ? b.hi.z : b.lo.z);
                const glm::dvec3 w(worldFromObject * glm::dvec4(corner, 1.0));
                c.lo = glm::min(c.lo, w);
                c.hi = glm::max(c.hi, w);
            }
            contributors_.push_back(c);
            allLo_ = glm::min(allLo_, c.lo);
            allHi_ = glm::max(allHi_, c.hi);
        }
        // Below this lower bound a step is safe whatever the blend does: quadratic lowers the
        // minimum by at most radius / 4, LSE by log(n) / sharpness.
        const double radius = fc.blendRadius;
        const double n = double(std::max<size_t>(1, contributors_.size()));
        blendDrop_ = radius > 0.0 ? std::max(0.25 * radius, std::log(n) / double(gpu::lseSharpness(fc.blendRadius))) : 0.0;
    }

    // The blended field at p; far from every contributor only a safe lower bound (normal unset).
    Sample field(const glm::dvec3& p) const {
        Sample s;
        if (contributors_.empty()) return s;
        std::vector<std::pair<double, uint32_t>> bounds; // box distance, contributor
        bounds.reserve(contributors_.size());
        for (uint32_t i = 0; i < contributors_.size(); ++i)
            bounds.emplace_back(boxDistance(p, contributors_[i].lo, contributors_[i].hi), i);
        std::sort(bounds.begin(), bounds.end());
        // Generous for both operators: LSE weights are exactly 0 from gpu::lseReach (1.25 radius)
        // above the nearest distance, so the terms kept past that add nothing.
        const double reach = 2.0 * (double(fc_.blendRadius) + blendDrop_);
        if (bounds[0].first > reach) {
            s.distance = bounds[0].first - blendDrop_;
            return s;
        }
        // Exact distances, nearest boxes first, until no box left can come within reach of the
        // nearest surface found; then blended in instance order, as the renderers' lists are.
        std::vector<std::pair<double, glm::dvec3>> exact(contributors_.size(), {kInf, glm::dvec3(0.0)});
        double nearest = kInf;
        for (const auto& [bound, i] : bounds) {
            if (bound > nearest + reach) break;
            exact[i] = distance(contributors_[i], p);
            nearest = std::min(nearest, exact[i].first);
        }
        gpu::BlendAccumulator acc = gpu::blendInit();
        for (size_t i = 0; i < contributors_.size(); ++i) {
            if (!(exact[i].first <= nearest + reach)) continue;
            gpu::blendAdd(acc, float(exact[i].first), glm::vec3(exact[i].second), contributors_[i].color,
                          fc_.blendOperator, fc_.blendRadius);
        }
        const gpu::FieldSample f = gpu::blendFinish(acc, fc_.blendOperator, fc_.blendRadius);
        s.distance = f.distance;
        s.normal = glm::normalize(glm::dvec3(f.normal));
        s.color = f.color;
        return s;
    }

    // Closest triangle-object hit along the ray: t and the index, or kInf.
    double traceTriangles(const glm::dvec3& o, const glm::dvec3& d, double tMin, size_t& index) const {
        double best = kInf;
        for (size_t i = 0; i < triangles_.size(); ++i) {
            const double t = intersect(triangles_[i], o, d, tMin);
            if (t < best) best = t, index = i;
        }
        return best;
    }

    // First t in [tMin, tMax) where the field reaches the surface, or kInf; false in `converged`
    // when the step budget ran out close to a surface.
    double traceField(const glm::dvec3& o, const glm::dvec3& d, double tMin, double tMax, bool& converged) const {
        converged = true;
        // Only the contributors' joint box (grown by the blend's reach) can hold the surface.
        const double pad = 2.0 * (double(fc_.blendRadius) + blendDrop_);
        double enter = tMin, exit = tMax;
        for (int a = 0; a < 3; ++a) {
            const double inv = 1.0 / d[a];
            double t0 = (allLo_[a] - pad - o[a]) * inv, t1 = (allHi_[a] + pad - o[a]) * inv;
            if (t0 > t1) std::swap(t0, t1);
            enter = std::max(enter, t0);
            exit = std::min(exit, t1);
        }
        if (!(enter <= exit)) return kInf;
        tMax = exit;
        double t = enter, previous = enter;
        for (uint32_t step = 0; step < kMaxSteps && t < tMax; ++step) {
            const double f = field(o + t * d).distance;
            if (f < -kHitEpsilon) return bisect(o, d, previous, t);
            if (f < kHitEpsilon) return t;
            previous = t;
            t += f;
        }
        converged = t >= tMax;
        return kInf;
    }

    const WorldTriangle& triangle(size_t i) const { return triangles_[i]; }

private:
    const MeshDistance* meshDistance(uint32_t meshIndex, const Mesh& mesh) {
        auto it = meshes_.find(meshIndex);
        if (it == meshes_.end()) it = meshes_.emplace(meshIndex, std::make_unique<MeshDistance>(mesh)).first;
        return it->second.get();
    }

    // World distance and unit world normal of one contributor.
    static std::pair<double, glm::dvec3> distance(const Contributor& c, const glm::dvec3& p) {
        const glm::dvec3 q(c.objectFromWorld * glm::dvec4(p, 1.0));
        if (c.mesh) {
            const MeshDistance::Result r = (*c.mesh)(q);
            return {r.distance * c.scale, glm::normalize(c.rotation * r.normal)};
        }
        const glm::vec3 qf(q);
        return {double(gpu::sdfPrimitive(c.primitive, qf)) * c.scale,
                glm::normalize(c.rotation * glm::dvec3(gpu::sdfPrimitiveNormal(c.primitive, qf)))};
    }

    // The sign change of the field in [lo, hi] (field(lo) > 0 > field(hi)).
    double bisect(const glm::dvec3& o, const glm::dvec3& d, double lo, double hi) const {
        for (int i = 0; i < 60 && hi - lo > 0.1 * kHitEpsilon; ++i) {
            const double mid = 0.5 * (lo + hi);
            (field(o + mid * d).distance > 0.0 ? lo : hi) = mid;
        }
        return hi;
    }

    const gpu::FrameConstants& fc_;
    std::vector<Contributor> contributors_;
    std::vector<WorldTriangle> triangles_;
    std::map<uint32_t, std::unique_ptr<MeshDistance>> meshes_;
    double blendDrop_ = 0.0;
    glm::dvec3 allLo_{kInf}, allHi_{-kInf};
};

class PixelTracer {
public:
    PixelTracer(const ExactScene& scene, const gpu::FrameConstants& fc) : scene_(scene), fc_(fc) {}

    gpu::PixelAov trace(uint32_t x, uint32_t y, bool& converged) const {
        const gpu::Ray ray = gpu::primaryRay(fc_, glm::uvec2(x, y));
        const glm::dvec3 o(ray.origin), d(ray.direction);
        size_t tri = 0;
        const double tTri = scene_.traceTriangles(o, d, 0.0, tri);
        const double tSdf = scene_.traceField(o, d, 0.0, tTri, converged);
        if (tTri == kInf && tSdf == kInf) return gpu::missAov(fc_);
        const bool sdf = tSdf <= tTri;
        const double t = sdf ? tSdf : tTri;
        const glm::dvec3 p = o + t * d;
        glm::dvec3 n;
        glm::vec3 albedo;
        if (sdf) {
            const Sample s = scene_.field(p);
            n = s.normal;
            albedo = s.color;
        } else {
            const WorldTriangle& w = scene_.triangle(tri);
            n = glm::normalize(glm::cross(w.b - w.a, w.c - w.a));
            albedo = w.color;
        }
        if (glm::dot(n, d) > 0.0) n = -n; // the side the ray sees, as the renderers shade it
        const glm::dvec3 toLight = -glm::dvec3(fc_.lightDirection);
        bool lit = glm::dot(n, toLight) > 0.0;
        if (lit && fc_.shadows != 0u) lit = !occluded(p + kShadowOffset * n, toLight);
        const float ndotl = float(std::max(glm::dot(n, toLight), 0.0));
        gpu::PixelAov px = gpu::missAov(fc_);
        px.color = glm::vec4(albedo * (fc_.ambient + (1.0f - fc_.ambient) * (lit ? ndotl : 0.0f)), 1.0f);
        px.depth = float(t);
        px.normal = glm::vec3(n);
        px.source = sdf ? 1.0f : 0.0f;
        return px;
    }

private:
    bool occluded(const glm::dvec3& o, const glm::dvec3& d) const {
        size_t tri = 0;
        const double tTri = scene_.traceTriangles(o, d, 0.0, tri);
        bool converged = true;
        return tTri < kInf || scene_.traceField(o, d, 0.0, kInf, converged) < kInf;
    }

    const ExactScene& scene_;
    const gpu::FrameConstants& fc_;
};

} // namespace

AovImage renderExactBlend(const Scene& scene, const FrameDesc& desc, const std::vector<uint8_t>& mask,
                          ExactBlendStats* stats) {
    const size_t count = size_t(desc.width) * desc.height;
    if (!mask.empty() && mask.size() != count) throw Error("exact blend: mask size does not match the image");
    const gpu::FrameConstants fc = makeFrameConstants(scene, desc);
    const ExactScene exact(scene, desc.timeS, fc);
    const PixelTracer tracer(exact, fc);
    AovImage image;
    image.width = desc.width;
    image.height = desc.height;
    image.pixels.assign(count, gpu::missAov(fc));
    std::vector<uint8_t> unconverged(count, 0);
    const unsigned workers = std::max(1u, std::thread::hardware_concurrency());
    std::vector<std::thread> threads;
    for (unsigned w = 0; w < workers; ++w)
        threads.emplace_back([&, w] {
            for (uint32_t y = w; y < desc.height; y += workers)
                for (uint32_t x = 0; x < desc.width; ++x) {
                    const size_t i = size_t(y) * desc.width + x;
                    if (!mask.empty() && !mask[i]) continue;
                    bool converged = true;
                    image.pixels[i] = tracer.trace(x, y, converged);
                    unconverged[i] = converged ? 0 : 1;
                }
        });
    for (std::thread& t : threads) t.join();
    if (stats) {
        stats->pixels = mask.empty() ? count : uint64_t(std::count_if(mask.begin(), mask.end(), [](uint8_t m) { return m != 0; }));
        stats->unconverged = uint64_t(std::count(unconverged.begin(), unconverged.end(), uint8_t(1)));
    }
    return image;
}

} // namespace meldrt
