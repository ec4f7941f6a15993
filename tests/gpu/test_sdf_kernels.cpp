// The shared SDF functions compiled as GLSL (tests/gpu/kernels/sdf_kernels.comp) against their
// C++ build, on thousands of random inputs, with the validation layer on. Tolerances cover only
// float rounding (FMA contraction, the GPU's exp/log/sqrt): 1e-5 absolute for distances, weights
// and colours, 1e-4 per component for normals; contributor lists must agree exactly.
// Sphere tracing branches on rounded values (within tolerance or not, probe inside or not), so
// near-tangent rays may legitimately take different branches in the two builds: hit/miss must
// agree on >= 99.9% of rays, t within 1e-4 * max(1, t) on >= 99.9% of common hits, and within
// (SPHERE_TRACE_PROBE + 1) * SPHERE_TRACE_EPSILON * max(1, t) (a probe length plus one step,
// the most a branch difference can move the result) on all of them.
#include "kernel_runner.h"

#include "scene/builtin_meshes.h"
#include "sdf/cpu_sdf_data.h"
#include "shaders/meldrt_kernel_shaders.h"
#include "shared/sphere_trace.h"

#include <catch2/catch_test_macros.hpp>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <bit>
#include <cstring>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "../common/sdf_test_objects.h"
#include "../common/test_random.h"

using namespace meldrt;
using namespace meldrt::test;

namespace {

// Kernel modes and bindings (sdf_kernels.comp).
enum KernelMode : uint32_t { Primitive, SmoothMin, Blend, Gather, Grid, Object, Field, Trace };
enum KernelBinding : uint32_t { In, Out, GridValues, Objects, ProxNodes, ProxIndices, Bounds, Instances, BindingCount };

// The kernel's push constants, plus the mode (its specialisation constant).
struct KernelParams {
    uint32_t mode = 0, count = 0, inStride = 0, outStride = 0, op = 0, fine = 0;
    float radius = 0.0f;
    uint32_t pad0 = 0;
};
static_assert(sizeof(KernelParams) == 32);

constexpr float kDistanceTol = 1e-5f;
constexpr float kNormalTol = 1e-4f;
constexpr float kTraceTol = 1e-4f;
constexpr float kTraceBound = (gpu::SPHERE_TRACE_PROBE + 1.0f) * gpu::SPHERE_TRACE_EPSILON;

// 32-bit words of one test input or output: floats as their bit patterns.
struct Words {
    std::vector<uint32_t> w;
    void u(uint32_t v) { w.push_back(v); }
    void f(float v) { w.push_back(std::bit_cast<uint32_t>(v)); }
    void v(const glm::vec3& x) { f(x.x); f(x.y); f(x.z); }
};

struct Reader {
    const std::vector<uint32_t>& w;
    size_t base;
    uint32_t u(size_t k) const { return w[base + k]; }
    float f(size_t k) const { return std::bit_cast<float>(w[base + k]); }
    glm::vec3 v(size_t k) const { return {f(k), f(k + 1), f(k + 2)}; }
};

// The arrays a kernel run reads besides its inputs.
struct KernelScene {
    std::vector<float> grid;
    std::vector<gpu::GpuSdfObject> objects;
    std::vector<gpu::BvhNode> nodes;
    std::vector<uint32_t> indices;
    std::vector<gpu::GpuBox> bounds;
    std::vector<gpu::GpuInstance> instances;

    static KernelScene of(const CpuSdfData& sdf, const std::vector<gpu::GpuInstance>& instances) {
        return {sdf.gridValues, sdf.objects, sdf.proximity.nodes, sdf.proximity.indices, sdf.instanceBounds, instances};
    }
};

class SdfKernels {
public:
    SdfKernels() : ctx_({BackendKind::Compute, true}),
                   runner_(ctx_, spirv::kernels_sdf_kernels_comp, BindingCount, sizeof(KernelParams)) {}

    Context& context() { return ctx_; }

    std::vector<uint32_t> run(KernelParams params, const Words& input, const KernelScene& scene) {
        std::vector<Bytes> buffers(BindingCount);
        buffers[In] = bytesOf(input.w);
        buffers[GridValues] = bytesOf(scene.grid);
        buffers[Objects] = bytesOf(scene.objects);
        buffers[ProxNodes] = bytesOf(scene.nodes);
        buffers[ProxIndices] = bytesOf(scene.indices);
        buffers[Bounds] = bytesOf(scene.bounds);
        buffers[Instances] = bytesOf(scene.instances);
        REQUIRE(input.w.size() == size_t(params.count) * params.inStride);
        Bytes out = runner_.run(params.mode, buffers, Out, size_t(params.count) * params.outStride * 4, &params,
                                params.count);
        std::vector<uint32_t> words(out.size() / 4);
        std::memcpy(words.data(), out.data(), out.size());
        return words;
    }

private:
    Context ctx_;
    KernelRunner runner_;
};

KernelParams paramsOf(KernelMode mode, uint32_t count, uint32_t inStride, uint32_t outStride) {
    KernelParams p;
    p.mode = mode;
    p.count = count;
    p.inStride = inStride;
    p.outStride = outStride;
    return p;
}

// Counts and reports mismatches of one quantity.
struct Tally {
    std::string what;
    float tol;
    uint32_t bad = 0;
    float worst = 0;
    void add(float gpu, float cpu, float scale = 1.0f) {
        float err = std::fabs(gpu - cpu) / scale;
        ++total;
        if (!(err <= tol)) ++bad; // NaN counts as bad
        if (err > worst || err != err) worst = err;
    }
    void add(const glm::vec3& gpu, const glm::vec3& cpu) {
        for (int a = 0; a < 3; ++a) add(gpu[a], cpu[a]);
    }
    uint32_t total = 0;
    void check(float allowedFraction = 0.0f) const {
        INFO(what << ": " << bad << " of " << total << " outside " << tol << ", worst " << worst);
        CHECK(bad <= uint32_t(allowedFraction * float(total)));
    }
};

// ---------------------------------------------------------------- scenes

void appendGrid(std::vector<float>& values, uint32_t n, float (*field)(glm::vec3)) {
    for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
            for (uint32_t x = 0; x < n; ++x)
                values.push_back(field(-0.5f + (glm::vec3(float(x), float(y), float(z)) + 0.5f) / float(n)));
}

float torusField(glm::vec3 p) { return gpu::sdfPrimitive(gpu::SDF_KIND_TORUS, p); }
float boxField(glm::vec3 p) { return gpu::sdfPrimitive(gpu::SDF_KIND_BOX, p * 1.2f) / 1.2f; }

// Objects 0..5 by kind (1 is a torus grid, coarse 16 / fine 32), plus object 6: a box grid with
// only a coarse grid of 12.
struct FieldScene {
    std::vector<gpu::GpuInstance> instances;
    std::vector<Aabb> boxes;
    std::vector<gpu::GpuSdfObject> objects = kindObjects();
    std::vector<float> grid;
    float radius = 0;
};

FieldScene randomFieldScene(Rng& rng, uint32_t n) {
    FieldScene s;
    s.objects[gpu::SDF_KIND_GRID] = {gpu::SDF_KIND_GRID, 0, 16, 16 * 16 * 16, 32, 0, 0, 0};
    appendGrid(s.grid, 16, torusField);
    appendGrid(s.grid, 32, torusField);
    s.objects.push_back({gpu::SDF_KIND_GRID, uint32_t(s.grid.size()), 12, 0, 0, 0, 0, 0});
    appendGrid(s.grid, 12, boxField);
    s.radius = uniform(rng, 0.05f, 0.3f);
    for (uint32_t i = 0; i < n; ++i) {
        glm::mat4 m = glm::translate(glm::mat4(1.0f), randomVec(rng, -1.0f, 1.0f));
        m = glm::scale(glm::rotate(m, uniform(rng, 0, 6), randomUnit(rng)), glm::vec3(uniform(rng, 0.4f, 1.5f)));
        uint32_t object = below(rng, 7); // includes SDF_KIND_NONE (triangle objects)
        s.instances.push_back(makeGpuInstance(m, 0, gpu::MASK_HYBRID_PROCEDURAL, randomVec(rng, 0, 1), object));
        s.boxes.push_back(paddedFieldBounds(m, s.radius));
    }
    return s;
}

CpuSdfScene cpuSceneOf(const FieldScene& s) {
    return CpuSdfScene({makeBoxMesh()}, s.instances, s.boxes, s.objects, s.grid);
}

glm::vec3 instanceCentre(const gpu::GpuInstance& inst) { return glm::vec3(inst.worldFromObject[3]); }

} // namespace

TEST_CASE("GPU primitives and blend operators match their C++ build", "[gpu][kernels]") {
    SdfKernels kernels;
    Rng rng(31);
    KernelScene none;
    none.objects = kindObjects();

    // Primitives: random points plus the singular ones, every kind (NONE and GRID give far).
    {
        const uint32_t count = 8192;
        Words in;
        std::vector<glm::vec3> ps;
        const glm::vec3 singular[] = {{0, 0, 0}, {0, 0.1f, 0}, {0.28f, 0, 0}, {0.1f, 0.1f, 0.1f}, {0.4f, 0.4f, 0.4f}, {0, 0.2f, 0}};
        for (uint32_t i = 0; i < count; ++i) {
            glm::vec3 p = i < 6 * 6 ? singular[i % 6] : randomVec(rng, -1.0f, 1.0f);
            ps.push_back(p);
            in.v(p);
            in.u(i % 6);
        }
        std::vector<uint32_t> out = kernels.run(paramsOf(Primitive, count, 4, 4), in, none);
        Tally d{"primitive distance", kDistanceTol}, n{"primitive normal", kNormalTol};
        for (uint32_t i = 0; i < count; ++i) {
            Reader r{out, size_t(i) * 4};
            d.add(r.f(0), gpu::sdfPrimitive(i % 6, ps[i]));
            n.add(r.v(1), gpu::sdfPrimitiveNormal(i % 6, ps[i]));
        }
        d.check();
        n.check();
    }

    // Two-input smooth minimum, both operators: distances and weights (radius 0 included).
    {
        const uint32_t count = 8192;
        Words in;
        std::vector<glm::vec3> abk;
        for (uint32_t i = 0; i < count; ++i) {
            float k = i % 50 == 0 ? 0.0f : uniform(rng, 0.005f, 0.5f);
            float a = uniform(rng, -1.0f, 1.0f), b = a + uniform(rng, -2.0f, 2.0f) * std::max(k, 0.01f);
            abk.push_back({a, b, k});
            in.v(abk.back());
        }
        std::vector<uint32_t> out = kernels.run(paramsOf(SmoothMin, count, 3, 8), in, none);
        Tally d{"smooth-min distance", kDistanceTol}, w{"smooth-min weight", kDistanceTol};
        for (uint32_t i = 0; i < count; ++i) {
            Reader r{out, size_t(i) * 8};
            float a = abk[i].x, b = abk[i].y, k = abk[i].z;
            d.add(r.f(0), gpu::smoothMinQuadratic(a, b, k));
            w.add(r.f(1), gpu::smoothMinQuadraticWeight(a, b, k));
            for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE}) {
                gpu::BlendAccumulator acc = gpu::blendInit();
                gpu::blendAdd(acc, a, {1, 0, 0}, {1, 0, 0}, op, k);
                gpu::blendAdd(acc, b, {0, 1, 0}, {0, 1, 0}, op, k);
                gpu::FieldSample s = gpu::blendFinish(acc, op, k);
                size_t at = op == gpu::BLEND_QUADRATIC ? 2 : 5;
                d.add(r.f(at), s.distance);
                w.add(r.f(at + 1), s.color.x);
                w.add(r.f(at + 2), s.color.y);
            }
        }
        d.check();
        w.check();
    }

    // Accumulated blends of 1..8 contributors.
    {
        const uint32_t count = 8192, stride = 3 + 7 * gpu::MAX_BLEND_CONTRIBUTORS;
        Words in;
        std::vector<gpu::FieldSample> expect;
        for (uint32_t i = 0; i < count; ++i) {
            uint32_t n = 1 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS), op = i % 2;
            float radius = i % 97 == 0 ? 0.0f : uniform(rng, 0.01f, 0.5f);
            in.u(n);
            in.u(op);
            in.f(radius);
            gpu::BlendAccumulator acc = gpu::blendInit();
            for (uint32_t k = 0; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) {
                float d = uniform(rng, -0.5f, 1.0f);
                glm::vec3 nrm = randomUnit(rng), c = randomVec(rng, 0, 1);
                in.f(d);
                in.v(nrm);
                in.v(c);
                if (k < n) gpu::blendAdd(acc, d, nrm, c, op, radius);
            }
            expect.push_back(gpu::blendFinish(acc, op, radius));
        }
        std::vector<uint32_t> out = kernels.run(paramsOf(Blend, count, stride, 7), in, none);
        Tally d{"blend distance", kDistanceTol}, n{"blend normal", kNormalTol}, c{"blend colour", kDistanceTol};
        for (uint32_t i = 0; i < count; ++i) {
            Reader r{out, size_t(i) * 7};
            d.add(r.f(0), expect[i].distance);
            n.add(r.v(1), expect[i].normal);
            c.add(r.v(4), expect[i].color);
        }
        d.check();
        n.check();
        c.check();
    }

    // LSE with 2..8 contributors around the reach: most terms inside the fade band
    // (LSE_FADE_START to 1 reach above the minimum) or just past it, and a sweep of one
    // contributor across the reach, whose GPU results must change by O(step) per step.
    {
        const uint32_t random = 8192, sweep = 4096, count = random + sweep;
        const uint32_t stride = 3 + 7 * gpu::MAX_BLEND_CONTRIBUTORS;
        const float sweepRadius = 0.2f, sweepReach = gpu::lseReach(sweepRadius);
        const float sweepFrom = 0.4f * sweepReach, sweepStep = 0.8f * sweepReach / float(sweep - 1);
        Words in;
        std::vector<gpu::FieldSample> expect;
        uint64_t inBand = 0, pastReach = 0, terms = 0;
        for (uint32_t i = 0; i < count; ++i) {
            bool swept = i >= random;
            uint32_t n = swept ? 4 : 2 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS - 1);
            float radius = swept ? sweepRadius : uniform(rng, 0.02f, 0.5f), reach = gpu::lseReach(radius);
            float m = uniform(rng, -0.3f, 0.3f);
            in.u(n);
            in.u(gpu::BLEND_LSE);
            in.f(radius);
            gpu::BlendAccumulator acc = gpu::blendInit();
            for (uint32_t k = 0; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) {
                float d = k == 0 ? m : m + uniform(rng, 0.3f, 1.3f) * reach;
                glm::vec3 nrm = randomUnit(rng), c = randomVec(rng, 0, 1);
                if (swept) { // fixed contributors, the second one swept
                    const float fixedD[] = {0.0f, 0.0f, 0.03f, 0.3f};
                    d = k == 1 ? sweepFrom + float(i - random) * sweepStep : (k < 4 ? fixedD[k] : 1.0f);
                    nrm = glm::normalize(glm::vec3(k == 0 ? 1.0f : -0.3f, k == 2 ? 1.0f : 0.2f, k == 3 ? 1.0f : 0.1f));
                    c = glm::vec3(k == 0 ? 1.0f : 0.0f, k == 1 ? 1.0f : 0.0f, k >= 2 ? 1.0f : 0.0f);
                }
                in.f(d);
                in.v(nrm);
                in.v(c);
                if (k < n) {
                    gpu::blendAdd(acc, d, nrm, c, gpu::BLEND_LSE, radius);
                    if (k > 0 && !swept) {
                        ++terms;
                        float u = d - m;
                        inBand += u >= gpu::LSE_FADE_START * reach && u < reach ? 1 : 0;
                        pastReach += u >= reach ? 1 : 0;
                    }
                }
            }
            expect.push_back(gpu::blendFinish(acc, gpu::BLEND_LSE, radius));
        }
        INFO(terms << " non-minimum terms, " << inBand << " in the fade band, " << pastReach << " past the reach");
        CHECK(inBand * 5 > terms * 2); // about half
        CHECK(pastReach * 10 > terms);
        std::vector<uint32_t> out = kernels.run(paramsOf(Blend, count, stride, 7), in, none);
        Tally d{"LSE fade distance", kDistanceTol}, n{"LSE fade normal", kNormalTol}, c{"LSE fade colour", kDistanceTol};
        float jumpD = 0.0f, jumpN = 0.0f, jumpC = 0.0f;
        for (uint32_t i = 0; i < count; ++i) {
            Reader r{out, size_t(i) * 7};
            d.add(r.f(0), expect[i].distance);
            n.add(r.v(1), expect[i].normal);
            c.add(r.v(4), expect[i].color);
            if (i > random) {
                Reader q{out, size_t(i - 1) * 7};
                jumpD = std::max(jumpD, std::fabs(r.f(0) - q.f(0)));
                for (int a = 0; a < 3; ++a) {
                    jumpN = std::max(jumpN, std::fabs(r.v(1)[a] - q.v(1)[a]));
                    jumpC = std::max(jumpC, std::fabs(r.v(4)[a] - q.v(4)[a]));
                }
            }
        }
        d.check();
        n.check();
        c.check();
        // The old operator cut the swept term off with weight 16^-2 (its proximity padding):
        // a colour jump of ~2e-3 in one step. Here each step of 2.4e-4 radius moves it by O(step).
        INFO("GPU sweep across the reach: largest step change distance " << jumpD << ", normal " << jumpN << ", colour "
                                                                          << jumpC << " (step " << sweepStep << ")");
        CHECK(jumpD <= 1.01f * sweepStep + 1e-6f);
        CHECK(jumpN <= 30.0f * sweepStep / sweepRadius);
        CHECK(jumpC <= 30.0f * sweepStep / sweepRadius);
        // Past the reach the swept term has no weight: the colour's green channel (its one-hot) is 0.
        Reader last{out, size_t(count - 1) * 7};
        CHECK(last.v(4).y == 0.0f);
    }
    CHECK(kernels.context().validationMessageCount() == 0);
}

TEST_CASE("GPU proximity query, grids, blended fields and sphere tracing match their C++ build", "[gpu][kernels]") {
    SdfKernels kernels;
    Rng rng(32);

    // gatherContributors on random box scenes (clustered, so the cap is exercised).
    {
        uint64_t overflowed = 0, queries = 0;
        for (int scene = 0; scene < 6; ++scene) {
            uint32_t n = 40 + below(rng, 161);
            std::vector<Aabb> boxes;
            float spread = uniform(rng, 1.0f, 8.0f);
            for (uint32_t i = 0; i < n; ++i) {
                glm::vec3 c = randomVec(rng, -spread, spread), h = randomVec(rng, 0.1f, 1.5f);
                boxes.push_back(i % 37 == 5 ? Aabb{} : Aabb{c - h, c + h});
            }
            std::vector<uint32_t> ids;
            for (uint32_t i = 0; i < n; ++i)
                if (i % 11 != 3) ids.push_back(i); // a few instances outside the tree
            CpuSdfData data;
            data.proximity = buildProximityBvh(boxes, ids);
            data.instanceBounds = toGpuBoxes(boxes);
            Words in;
            for (uint32_t i = 0; i < n; ++i) in.u(i);
            std::vector<uint32_t> out = kernels.run(paramsOf(Gather, n, 1, 10), in, KernelScene::of(data, {}));
            CpuSdfData::Bind bind(data);
            for (uint32_t q = 0; q < n; ++q) {
                Reader r{out, size_t(q) * 10};
                gpu::ContributorList want = gpu::gatherContributors(q);
                INFO("scene " << scene << " query " << q);
                REQUIRE(r.u(0) == want.count);
                REQUIRE(r.u(1) == want.overflow);
                for (uint32_t k = 0; k < want.count; ++k) REQUIRE(r.u(2 + k) == want.ids[k]);
                overflowed += want.overflow;
                ++queries;
            }
        }
        INFO(queries << " queries, " << overflowed << " past the cap");
        CHECK(overflowed > 50);
        CHECK(queries - overflowed > 50);
    }

    // sampleGrid inside and outside the voxel-centre span, resolutions 1, 7 and 32, random values.
    {
        std::vector<float> values;
        const uint32_t res[3] = {1, 7, 32};
        uint32_t offsets[3];
        for (int g = 0; g < 3; ++g) {
            offsets[g] = uint32_t(values.size());
            for (uint32_t k = 0; k < res[g] * res[g] * res[g]; ++k) values.push_back(uniform(rng, -0.5f, 0.5f));
        }
        KernelScene scene;
        scene.grid = values;
        const uint32_t count = 8192;
        Words in;
        std::vector<glm::vec3> ps;
        for (uint32_t i = 0; i < count; ++i) {
            ps.push_back(randomVec(rng, -1.5f, 1.5f) * (i % 2 ? 0.35f : 1.0f));
            in.v(ps.back());
            in.u(offsets[i % 3]);
            in.u(res[i % 3]);
        }
        std::vector<uint32_t> out = kernels.run(paramsOf(Grid, count, 5, 1), in, scene);
        CpuSdfData data;
        data.gridValues = values;
        CpuSdfData::Bind bind(data);
        Tally v{"grid sample", kDistanceTol};
        for (uint32_t i = 0; i < count; ++i) v.add(Reader{out, i}.f(0), gpu::sampleGrid(offsets[i % 3], res[i % 3], ps[i]));
        v.check();
    }

    // Object fields (grid central-difference normals included), then blended fields and sphere
    // tracing over random scenes, for both operators and both grid choices.
    for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE})
        for (uint32_t fine : {0u, 1u}) {
            FieldScene fs = randomFieldScene(rng, 12);
            CpuSdfScene cpu = cpuSceneOf(fs);
            KernelScene scene = KernelScene::of(cpu.sdf(), fs.instances);
            const uint32_t n = uint32_t(fs.instances.size());
            std::string label = std::string(op == gpu::BLEND_LSE ? "LSE" : "quadratic") + (fine ? " fine" : " coarse");

            const uint32_t count = 4096;
            Words objIn, fieldIn, traceIn;
            std::vector<glm::vec3> objP, fieldP;
            std::vector<uint32_t> objIndex, fieldQuery, traceQuery;
            std::vector<gpu::Ray> rays;
            std::vector<glm::vec2> spans;
            for (uint32_t i = 0; i < count; ++i) {
                objP.push_back(randomVec(rng, -0.7f, 0.7f));
                objIndex.push_back(below(rng, uint32_t(fs.objects.size())));
                objIn.v(objP.back());
                objIn.u(objIndex.back());

                uint32_t q = below(rng, n);
                const gpu::GpuInstance& inst = fs.instances[q];
                fieldQuery.push_back(q);
                fieldP.push_back(instanceCentre(inst) + randomVec(rng, -0.6f, 0.6f) * inst.scale);
                fieldIn.v(fieldP.back());
                fieldIn.u(q);

                uint32_t t = below(rng, n);
                const Aabb& box = fs.boxes[t];
                glm::vec3 target = box.centre() + randomVec(rng, -0.5f, 0.5f) * box.extent();
                gpu::Ray ray;
                ray.origin = target + randomUnit(rng) * uniform(rng, 1.0f, 3.0f);
                ray.direction = glm::normalize(target - ray.origin);
                float tEnter = 0.0f, tExit = 0.0f;
                {   // the ray's interval in the query instance's padded box (hybrid-A's bounds)
                    glm::vec3 inv = 1.0f / ray.direction;
                    glm::vec3 t0 = (box.lo - ray.origin) * inv, t1 = (box.hi - ray.origin) * inv;
                    glm::vec3 tn = glm::min(t0, t1), tf = glm::max(t0, t1);
                    tEnter = std::max({tn.x, tn.y, tn.z, 0.0f});
                    tExit = std::min({tf.x, tf.y, tf.z});
                }
                rays.push_back(ray);
                spans.push_back({tEnter, tExit});
                traceQuery.push_back(t);
                traceIn.v(ray.origin);
                traceIn.v(ray.direction);
                traceIn.f(tEnter);
                traceIn.f(tExit);
                traceIn.u(t);
            }
            KernelParams po = paramsOf(Object, count, 4, 4), pf = paramsOf(Field, count, 4, 9),
                         pt = paramsOf(Trace, count, 9, 2);
            for (KernelParams* p : {&po, &pf, &pt}) {
                p->op = op;
                p->fine = fine;
                p->radius = fs.radius;
            }
            std::vector<uint32_t> objOut = kernels.run(po, objIn, scene);
            std::vector<uint32_t> fieldOut = kernels.run(pf, fieldIn, scene);
            std::vector<uint32_t> traceOut = kernels.run(pt, traceIn, scene);

            CpuSdfScene::Bind bind(cpu);
            INFO(label);
            Tally od{"object distance", kDistanceTol}, on{"object normal", kNormalTol};
            Tally fd{"field distance", kDistanceTol}, fn{"field normal", kNormalTol}, fc{"field colour", kDistanceTol};
            Tally tt{"sphere-trace t", kTraceTol}, tb{"sphere-trace t (bound)", kTraceBound};
            uint32_t countMismatch = 0, hitMismatch = 0, hits = 0;
            for (uint32_t i = 0; i < count; ++i) {
                Reader ro{objOut, size_t(i) * 4};
                od.add(ro.f(0), gpu::objectDistance(objIndex[i], objP[i], fine));
                on.add(ro.v(1), gpu::objectNormal(objIndex[i], objP[i], fine));

                Reader rf{fieldOut, size_t(i) * 9};
                gpu::ContributorList list = gpu::gatherContributors(fieldQuery[i]);
                gpu::FieldSample s = gpu::evalBlendedField(fieldP[i], list, op, fs.radius, fine);
                fd.add(rf.f(0), s.distance);
                fn.add(rf.v(1), s.normal);
                fc.add(rf.v(4), s.color);
                fd.add(rf.f(7), gpu::evalBlendedDistance(fieldP[i], list, op, fs.radius, fine));
                countMismatch += rf.u(8) != list.count;

                Reader rt{traceOut, size_t(i) * 2};
                float tHit = -1.0f;
                bool hit = gpu::sphereTrace(rays[i], spans[i].x, spans[i].y, gpu::gatherContributors(traceQuery[i]), op,
                                            fs.radius, fine, tHit);
                hitMismatch += (rt.u(0) == 1u) != hit;
                if (hit && rt.u(0) == 1u) {
                    tt.add(rt.f(1), tHit, std::max(1.0f, tHit));
                    tb.add(rt.f(1), tHit, std::max(1.0f, tHit));
                    ++hits;
                }
            }
            od.check();
            on.check();
            fd.check();
            fn.check();
            fc.check();
            tt.check(1e-3f);
            tb.check();
            CHECK(countMismatch == 0);
            INFO(hits << " hits of " << count << " rays, " << hitMismatch << " hit/miss differences");
            CHECK(hitMismatch <= count / 1000);
            CHECK(hits > count / 10);
        }
    CHECK(kernels.context().validationMessageCount() == 0);
}
