// Resource budgets (frame/resource_budget.h): estimates computed from the scene alone match what
// the builders allocate, and every over-budget or ill-conditioned scene is a ResourceError (an
// InputError: exit 2) naming the field, the quantity and both sizes. Also the interrupt cleanup
// of temporary files (core/platform.h).
#include "core/error.h"
#include "core/platform.h"
#include "frame/frame_setup.h"
#include "frame/resource_budget.h"
#include "frame/sdf_scene.h"
#include "scene/builtin_meshes.h"
#include "sdf/brick_set.h"
#include "sdf/cpu_sdf_data.h"

#include <catch2/catch_test_macros.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

using namespace meldrt;
namespace fs = std::filesystem;

namespace {

Scene primitiveScene(uint32_t instances, float radius, float scale = 1.0f, Primitive p = Primitive::Box) {
    Scene s;
    s.file = "budget.json";
    s.meshes.push_back(makeBoxMesh(0.4f));
    Object o;
    o.name = "b";
    o.type = ObjectType::Hybrid;
    o.primitive = p;
    s.objects.push_back(o);
    for (uint32_t i = 0; i < instances; ++i) {
        Instance in;
        in.position = glm::vec3(float(i), 0.0f, 0.0f);
        in.scale = scale;
        s.instances.push_back(in);
    }
    s.blend.radius = radius;
    return s;
}

ResourceRequest request(PipelineKind p, uint32_t w = 64, uint32_t h = 36) {
    ResourceRequest r;
    r.pipelines = {p};
    FrameDesc frame; // the grids a frame of this pipeline samples, as the renderer asks for them
    frame.pipeline = p;
    r.coarseGrids = needsCoarseGrids(frame);
    r.fineGrids = needsFineGrids(frame);
    r.width = w;
    r.height = h;
    return r;
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

template <class F> ResourceError requireResourceError(F&& f) {
    try {
        f();
    } catch (const ResourceError& e) {
        return e;
    }
    FAIL("no ResourceError");
    throw Error("unreachable");
}

} // namespace

TEST_CASE("the lattice estimate covers the lattice buildBrickSet builds", "[budget]") {
    for (float radius : {0.05f, 0.18f, 0.5f, 1.5f}) {
        for (uint32_t res : {16u, 64u}) {
            Scene s = primitiveScene(2, radius);
            s.objects[0].sdf.resolution = res;
            SdfSceneData fields = buildSdfSceneData(s, {true, false}, fs::path(MELDRT_TEST_TMP) / "budget-cache");
            BrickSetData set = buildBrickSet(s, fields.objects, fields.gridValues);
            uint64_t dims = set.objects[0].dims.x;
            ResourceLimits limits;
            ResourceEstimate e = estimateResources(s, request(PipelineKind::HybridB), limits);
            const ResourceItem& lattice = e.items.back();
            REQUIRE(lattice.quantity == "Hybrid-B brick lattices");
            uint64_t texels = gpu::BRICK_VOXELS * dims + 1;
            INFO("radius " << radius << " resolution " << res << " dims " << dims);
            // Conservative (never below what is built) and tight (at most one brick more per axis).
            CHECK(lattice.samples >= texels * texels * texels);
            uint64_t more = gpu::BRICK_VOXELS * (dims + 1) + 1;
            CHECK(lattice.samples <= more * more * more);
            CHECK(lattice.hostBytes >= texels * texels * texels * sizeof(float));
        }
    }
}

TEST_CASE("a padding too large for the lattice names blend.radius and the instance", "[budget]") {
    Scene s = primitiveScene(1, 1e4f);
    ResourceError e = requireResourceError([&] { checkResources(s, request(PipelineKind::HybridB), {}); });
    CHECK(e.field() == "blend.radius");
    CHECK(contains(e.what(), "bricks per axis, more than the 1023"));
    CHECK(contains(e.what(), "instances[0]"));
    CHECK(e.withSceneFile("scene.json").file() == "scene.json");
    // The same scene is fine for the pipelines without a lattice.
    CHECK_NOTHROW(checkResources(s, request(PipelineKind::HybridA), {}));
    // A small scale makes the same padding from a normal radius.
    Scene tiny = primitiveScene(3, 0.1f);
    tiny.instances[2].scale = 1e-4f;
    ResourceError t = requireResourceError([&] { checkResources(tiny, request(PipelineKind::HybridB), {}); });
    CHECK(contains(t.what(), "instances[2]"));
}

TEST_CASE("host, device and build-sample budgets name the largest quantity", "[budget]") {
    Scene s = primitiveScene(4, 0.1f);
    ResourceLimits host;
    host.hostBytes = 1 << 20;
    ResourceError h = requireResourceError([&] { checkResources(s, request(PipelineKind::Triangle, 4096, 4096), host); });
    CHECK(h.field() == "render");
    CHECK(contains(h.what(), "host memory"));
    CHECK(contains(h.what(), "4096x4096"));
    CHECK(contains(h.what(), "1.0 MiB"));

    ResourceLimits device;
    device.deviceBytes = 1 << 20;
    ResourceError d = requireResourceError([&] { checkResources(s, request(PipelineKind::Triangle, 512, 512), device); });
    CHECK(contains(d.what(), "device-memory budget of 1.0 MiB"));
    // 512x512 x 48 B = 12 MiB of output
    CHECK(contains(d.what(), "images, 12.0 MiB"));

    // On a CPU device, device memory counts against the host limit too.
    ResourceLimits shared;
    shared.hostBytes = 36u << 20; // the 512x512 frame needs 28 MiB of host memory, 12 MiB of device memory
    shared.deviceBytes = 1ull << 40;
    CHECK_NOTHROW(checkResources(s, request(PipelineKind::Triangle, 512, 512), shared));
    shared.deviceIsHost = true;
    CHECK_THROWS_AS(checkResources(s, request(PipelineKind::Triangle, 512, 512), shared), ResourceError);

    Scene many = primitiveScene(300, 0.1f);
    many.objects.resize(300, many.objects[0]);
    for (uint32_t i = 0; i < 300; ++i) {
        many.objects[i].name = "o" + std::to_string(i);
        many.objects[i].sdf.resolution = 256;
        many.instances[i].objectIndex = i;
    }
    ResourceError samples = requireResourceError([&] { checkResources(many, request(PipelineKind::HybridB), {}); });
    CHECK(samples.field() == "objects.o0.sdf.resolution");
    CHECK(contains(samples.what(), "field samples"));
}

TEST_CASE("grids are counted once per mesh and resolution, fine grids only for sdf-only", "[budget]") {
    Scene s = primitiveScene(0, 0.1f);
    s.objects[0].primitive = Primitive::None;
    s.objects[0].sdf.resolution = 32;
    s.objects.push_back(s.objects[0]); // a second object on the same mesh and resolution
    s.objects[1].name = "c";
    Instance a, b;
    b.objectIndex = 1;
    s.instances = {a, b};
    auto gridBytes = [&](ResourceRequest r) {
        for (const ResourceItem& i : estimateResources(s, r, {}).items)
            if (i.quantity == "SDF grids") return i.deviceBytes;
        return uint64_t(0);
    };
    CHECK(gridBytes(request(PipelineKind::HybridA)) == 32ull * 32 * 32 * 4);
    CHECK(gridBytes(request(PipelineKind::SdfOnly)) == 256ull * 256 * 256 * 4);
    CHECK(gridBytes(request(PipelineKind::Triangle)) == 0);
    // And they match what buildSdfSceneData stores.
    SdfSceneData data = buildSdfSceneData(s, {true, false}, fs::path(MELDRT_TEST_TMP) / "budget-cache");
    CHECK(data.gridValues.size() * sizeof(float) == gridBytes(request(PipelineKind::HybridA)));
}

TEST_CASE("stacked hybrid instances are refused past the overlap limit, spread ones are not", "[budget]") {
    Scene stacked = primitiveScene(65, 1.0f, 1.0f, Primitive::Sphere);
    for (Instance& in : stacked.instances) in.position = glm::vec3(0.0f);
    ResourceError e = requireResourceError([&] { checkResources(stacked, request(PipelineKind::HybridA), {}); });
    CHECK(contains(e.field(), "instances["));
    CHECK(contains(e.what(), "limit 64"));
    stacked.instances.resize(64);
    CHECK_NOTHROW(checkResources(stacked, request(PipelineKind::HybridA), {}));
    // The triangle pipeline traces meshes only: no field work per ray.
    Scene all = primitiveScene(1000, 1.0f, 1.0f, Primitive::Sphere);
    for (Instance& in : all.instances) in.position = glm::vec3(0.0f);
    CHECK_NOTHROW(checkResources(all, request(PipelineKind::Triangle), {}));
    // 10^4 instances in a row, each reaching only its neighbours.
    Scene row = primitiveScene(10000, 0.1f, 1.0f, Primitive::Sphere);
    CHECK_NOTHROW(checkResources(row, request(PipelineKind::HybridB), {}));
}

TEST_CASE("hostMemoryLimit reads MELDRT_HOST_MEMORY_LIMIT_MB and rejects bad values", "[budget]") {
    ::setenv("MELDRT_HOST_MEMORY_LIMIT_MB", "123", 1);
    CHECK(hostMemoryLimit() == 123ull << 20);
    ::setenv("MELDRT_HOST_MEMORY_LIMIT_MB", "12x", 1);
    CHECK_THROWS_AS(hostMemoryLimit(), InputError);
    ::setenv("MELDRT_HOST_MEMORY_LIMIT_MB", "0", 1);
    CHECK_THROWS_AS(hostMemoryLimit(), InputError);
    ::unsetenv("MELDRT_HOST_MEMORY_LIMIT_MB");
    CHECK(hostMemoryLimit() > (64ull << 20));
}

TEST_CASE("formatBytes", "[budget]") {
    CHECK(formatBytes(17) == "17 B");
    CHECK(formatBytes(1536) == "1.5 KiB");
    CHECK(formatBytes(3ull << 30) == "3.0 GiB");
}

TEST_CASE("an interrupt removes registered temporary files and ends the process by its signal", "[platform]") {
    fs::path dir = fs::path(MELDRT_TEST_TMP) / "interrupt";
    fs::create_directories(dir);
    fs::path kept = dir / "kept.tmp", removed = dir / "removed.tmp", released = dir / "released.tmp";
    for (const fs::path& p : {kept, removed, released}) std::ofstream(p) << "x";
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        std::ofstream(removed) << "x";
        pid_t pid = ::fork();
        REQUIRE(pid >= 0);
        if (pid == 0) {
            installInterruptCleanup();
            { TemporaryFileRegistration gone(released); } // registered, then released: stays
            TemporaryFileRegistration reg(removed);
            std::raise(sig);
            ::_exit(0); // not reached
        }
        int status = 0;
        REQUIRE(::waitpid(pid, &status, 0) == pid);
        CHECK(WIFSIGNALED(status));
        CHECK(WTERMSIG(status) == sig);
        CHECK_FALSE(fs::exists(removed));
        CHECK(fs::exists(kept));
        CHECK(fs::exists(released));
    }
    // Deferred: the handler removes the files, sets the flag and returns.
    std::ofstream(removed) << "x";
    pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        installInterruptCleanup();
        DeferredInterrupts defer;
        TemporaryFileRegistration reg(removed);
        std::raise(SIGTERM);
        ::_exit(interruptRequested() && interruptSignal() == SIGTERM && !fs::exists(removed) ? 7 : 1);
    }
    int status = 0;
    REQUIRE(::waitpid(pid, &status, 0) == pid);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 7);
}

TEST_CASE("grid builds count only grids missing from the cache, and are bounded", "[budget]") {
    Scene s = primitiveScene(0, 0.1f);
    s.objects[0].primitive = Primitive::None;
    s.objects[0].sdf.resolution = 16;
    Instance a;
    s.instances = {a};
    fs::path cache = fs::path(MELDRT_TEST_TMP) / "budget-grid-cache";
    fs::remove_all(cache);
    ResourceRequest r = request(PipelineKind::HybridA);
    r.cacheDir = cache;
    CHECK(estimateResources(s, r, {}).gridVoxels() == 16u * 16 * 16);
    (void)buildSdfSceneData(s, {true, false}, cache); // builds and caches the grid
    CHECK(estimateResources(s, r, {}).gridVoxels() == 0);
    // Three meshes at 512^3, none cached: past the default limit of 2^28 voxels.
    Scene big = primitiveScene(0, 0.1f);
    for (int m = 0; m < 3; ++m) {
        big.meshes.push_back(makeSphereMesh(0.1f + 0.1f * float(m)));
        Object o = big.objects[0];
        o.name = "m" + std::to_string(m);
        o.primitive = Primitive::None;
        o.meshIndex = uint32_t(big.meshes.size() - 1);
        o.sdf.resolution = 512;
        big.objects.push_back(o);
        Instance in;
        in.objectIndex = uint32_t(big.objects.size() - 1);
        in.position.x = float(m);
        big.instances.push_back(in);
    }
    ResourceError e = requireResourceError([&] { checkResources(big, r, {}); });
    CHECK(contains(e.field(), ".sdf.resolution"));
    CHECK(contains(e.what(), "not in the cache takes 402653184 voxels"));
    big.instances.pop_back(); // two grids: exactly the limit
    CHECK_NOTHROW(checkResources(big, r, {}));
}
