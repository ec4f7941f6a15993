// The benchmark's memory figures are the tagged allocations: checked on small scenes against
// sizes computed by hand (element count x element size, rounded up as the driver requires for
// a buffer of that size and usage).
#include "gpu_test_util.h"

#include "frame/sdf_scene.h"
#include "gpu/buffer.h"
#include "render/renderer.h"
#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"

using namespace meldrt;
using namespace meldrt::test;

namespace {

uint64_t bytesOf(const MemoryStats& s, MemoryCategory c) { return s.bytes[std::size_t(c)]; }

// What the driver makes us allocate for a buffer of `size` bytes with the usage Buffer gives
// it: asked of Vulkan directly, not of our Buffer class.
uint64_t driverBytes(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage) {
    usage |= VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    if (ctx.backend() == BackendKind::RayTracing) usage |= VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = size;
    info.usage = usage;
    VkBuffer b;
    VK_CHECK(vkCreateBuffer(ctx.device(), &info, nullptr, &b));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx.device(), b, &req);
    vkDestroyBuffer(ctx.device(), b, nullptr);
    return req.size;
}

Scene oneBoxScene() {
    Scene s;
    s.render.width = 32;
    s.render.height = 18;
    s.meshes.push_back(makeBoxMesh());
    s.meshNames.push_back("primitive:box");
    Object o;
    o.name = "box";
    o.type = ObjectType::Triangle;
    s.objects.push_back(o);
    s.instances.push_back(Instance{});
    s.camera.position = {0.0f, 1.0f, 3.0f};
    return s;
}

} // namespace

TEST_CASE("bench memory: a tagged buffer counts the driver's allocation size until it is freed", "[gpu][bench][memory]") {
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        MemoryStats before = ctx.memoryStats();
        uint64_t expected = driverBytes(ctx, 1000, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
        {
            Buffer b(ctx, 1000, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryCategory::BrickData);
            CHECK(bytesOf(ctx.memoryStats(), MemoryCategory::BrickData) - bytesOf(before, MemoryCategory::BrickData) ==
                  expected);
            CHECK(expected >= 1000);
        }
        CHECK(bytesOf(ctx.memoryStats(), MemoryCategory::BrickData) == bytesOf(before, MemoryCategory::BrickData));
    }
}

TEST_CASE("bench memory: one triangle object: vertex/index memory is positions + normals + triangles", "[gpu][bench][memory]") {
    Scene scene = oneBoxScene();
    const Mesh& mesh = scene.meshes[0];
    // By hand: tightly packed vec3 positions and normals, uvec3 triangles (12 bytes each).
    uint64_t positions = mesh.positions.size() * 12, normals = mesh.normals.size() * 12, triangles = mesh.triangles.size() * 12;
    REQUIRE(positions == 24 * 12); // makeBoxMesh: flat faces, 4 vertices each
    REQUIRE(triangles == 12 * 12);
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        VkBufferUsageFlags asInput = backend == BackendKind::RayTracing
            ? VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR : 0;
        uint64_t expected = driverBytes(ctx, positions, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | asInput) +
                            driverBytes(ctx, normals, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT) +
                            driverBytes(ctx, triangles, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | asInput);
        {
            Renderer r(ctx, scene);
            r.render({32, 18, 0.0f, PipelineKind::Triangle});
            const MemoryStats& m = r.memory();
            INFO("backend " << toString(backend));
            CHECK(bytesOf(m, MemoryCategory::VertexIndex) == expected);
            // No fields in this scene and no Hybrid-B: the grid array is the one placeholder float
            // every storage buffer gets so that empty arrays still bind; nothing for bricks.
            CHECK(bytesOf(m, MemoryCategory::SdfInitial) == driverBytes(ctx, sizeof(float), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT));
            CHECK(bytesOf(m, MemoryCategory::SdfRecalculated) == 0);
            CHECK(bytesOf(m, MemoryCategory::BrickData) == 0);
            // The AOV output: one PixelAov (48 bytes) per pixel, host-visible.
            CHECK(sizeof(gpu::PixelAov) == 48);
            CHECK(bytesOf(m, MemoryCategory::Images) == driverBytes(ctx, 32 * 18 * 48, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT));
            CHECK(bytesOf(m, MemoryCategory::AccelStructures) > 0);
        }
        // Everything the renderer allocated is released with it.
        for (uint64_t b : ctx.memoryStats().bytes) CHECK(b == 0);
        CHECK(ctx.validationMessageCount() == 0);
    }
}

TEST_CASE("bench memory: a mesh SDF object: the initial SDF data is exactly its dense grid", "[gpu][bench][memory]") {
    Scene scene = oneBoxScene();
    Mesh monkey = loadGltfMesh(sourceDir() / "scenes/assets/suzanne.glb");
    normaliseToModelCube(monkey, "suzanne.glb");
    scene.meshes.push_back(std::move(monkey));
    scene.meshNames.push_back("suzanne");
    Object hybrid;
    hybrid.name = "monkey";
    hybrid.type = ObjectType::Hybrid;
    hybrid.meshIndex = 1;
    hybrid.sdf.resolution = 64;
    scene.objects.push_back(hybrid);
    Instance inst;
    inst.objectIndex = 1;
    inst.position = {1.0f, 0.0f, 0.0f};
    scene.instances.push_back(inst);
    for (BackendKind backend : testBackends()) {
        INFO("backend " << toString(backend));
        for (auto [pipeline, n] : {std::pair{PipelineKind::SdfOnly, kFineGridResolution}, std::pair{PipelineKind::HybridA, 64u}}) {
            Context ctx({backend, true});
            // n^3 floats: 256^3 -> 67,108,864 bytes, the thesis's "67100 KB"; 64^3 -> 1,048,576 ("1050 KB").
            uint64_t grid = uint64_t(n) * n * n * 4;
            Renderer r(ctx, scene);
            r.render({32, 18, 0.0f, pipeline});
            CHECK(bytesOf(r.memory(), MemoryCategory::SdfInitial) == driverBytes(ctx, grid, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT));
            CHECK(bytesOf(r.memory(), MemoryCategory::SdfInitial) >= grid);
            CHECK(ctx.validationMessageCount() == 0);
        }
    }
}
