#include "frame/resource_budget.h"

#include "accel/bvh.h"
#include "core/error.h"
#include "frame/sdf_scene.h"
#include "scene/json_fields.h"
#include "sdf/brick_set.h"
#include "sdf/cpu_sdf_data.h"
#include "sdf/sdf_cache.h"
#include "shared/gpu_types.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <tuple>

namespace meldrt {

namespace {

bool uses(const ResourceRequest& r, PipelineKind p) {
    return std::find(r.pipelines.begin(), r.pipelines.end(), p) != r.pipelines.end();
}

bool usesFields(const ResourceRequest& r) {
    return std::any_of(r.pipelines.begin(), r.pipelines.end(), [](PipelineKind p) { return p != PipelineKind::Triangle; });
}

std::vector<bool> usedObjects(const Scene& scene) {
    std::vector<bool> used(scene.objects.size(), false);
    for (const Instance& in : scene.instances) used[in.objectIndex] = true;
    return used;
}

// Unique (mesh, resolution) grids of hybrid mesh objects, as buildSdfSceneData stores them.
ResourceItem gridItem(const Scene& scene, const ResourceRequest& request) {
    std::vector<bool> used = usedObjects(scene);
    std::set<std::tuple<uint32_t, uint32_t, SdfSign>> grids;
    std::string field = "objects";
    uint32_t largest = 0;
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        const Object& obj = scene.objects[o];
        if (!used[o] || obj.type != ObjectType::Hybrid || obj.primitive != Primitive::None) continue;
        if (request.coarseGrids) grids.insert({obj.meshIndex, obj.sdf.resolution, obj.sdf.sign});
        if (request.fineGrids) grids.insert({obj.meshIndex, kFineGridResolution, obj.sdf.sign});
        if (obj.sdf.resolution > largest) { largest = obj.sdf.resolution; field = "objects." + obj.name + ".sdf.resolution"; }
    }
    ResourceItem item{"SDF grids", field, "", 0, 0, 0};
    uint32_t uncached = 0;
    for (const auto& [mesh, res, sign] : grids) {
        uint64_t voxels = uint64_t(res) * res * res;
        item.deviceBytes += voxels * sizeof(float);
        std::error_code ec;
        bool hit = !request.cacheDir.empty() &&
                   std::filesystem::is_regular_file(
                       meshSdfCacheFile(request.cacheDir, meshSdfCacheKey(scene.meshes[mesh], res, sdfGridBand(res), sign)), ec);
        if (!hit) item.gridVoxels += voxels, ++uncached;
    }
    // The build holds the dense grid twice at its peak (OpenVDB's result and the flat copy); the
    // winding sign pass after it needs under half a dense grid (winding_sign.cpp).
    item.hostBytes = 2 * item.deviceBytes;
    item.detail = std::to_string(grids.size()) + " dense grid(s), " + std::to_string(uncached) + " not in the cache";
    return item;
}

// Hybrid-B: every used hybrid object's brick lattice, evaluated densely on the CPU once.
ResourceItem latticeItem(const Scene& scene, const ResourceLimits& limits) {
    std::vector<bool> used = usedObjects(scene);
    ResourceItem item{"Hybrid-B brick lattices", "blend.radius", "", 0, 0, 0};
    uint64_t worstBricks = 0, denseBytes = 0;
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        const Object& obj = scene.objects[o];
        if (!used[o] || obj.type != ObjectType::Hybrid) continue;
        // The same lattice extent as makeLattice, in double so absurd paddings cannot overflow.
        double pad = brickPadding(scene, o);
        uint32_t smallest = 0; // the instance whose scale sets the padding
        for (uint32_t i = 0; i < scene.instances.size(); ++i)
            if (scene.instances[i].objectIndex == o &&
                (scene.instances[smallest].objectIndex != o || scene.instances[i].scale < scene.instances[smallest].scale))
                smallest = i;
        double voxel = 1.0 / obj.sdf.resolution;
        double span = 2.0 * (gpu::MODEL_HALF_EXTENT + pad) + 2.0 * voxel;
        double perAxis = std::ceil(span / (gpu::BRICK_VOXELS * voxel));
        if (!(perAxis <= limits.maxLatticeBricksPerAxis))
            throw ResourceError("", "blend.radius",
                                "object \"" + obj.name + "\": a blend padding of " + formatNumber(pad) +
                                    " object units (blend.radius " + formatNumber(scene.blend.radius) + " over the scale " +
                                    formatNumber(scene.instances[smallest].scale) + " of instances[" + std::to_string(smallest) +
                                    "]) needs a Hybrid-B "
                                    "brick lattice of " + formatNumber(perAxis) + " bricks per axis, more than the " +
                                    std::to_string(limits.maxLatticeBricksPerAxis) + " a lattice can address");
        uint64_t bricks = uint64_t(perAxis) * uint64_t(perAxis) * uint64_t(perAxis);
        uint64_t texels = uint64_t(gpu::BRICK_VOXELS * perAxis + 1);
        texels = texels * texels * texels;
        // Dense texel values live for one object at a time; kept bricks and BVHs add up.
        denseBytes = std::max(denseBytes, texels * sizeof(float));
        item.hostBytes += bricks * (1 + sizeof(gpu::GpuBrick) + 2 * sizeof(gpu::BvhNode));
        item.samples += texels;
        if (bricks > worstBricks) {
            worstBricks = bricks;
            item.detail = "object \"" + obj.name + "\": " + std::to_string(uint64_t(perAxis)) + "^3 bricks at sdf.resolution " +
                          std::to_string(obj.sdf.resolution) + " for a padding of " + formatNumber(pad) + " object units";
            // A large padding comes from the radius (or a small scale), else from the resolution.
            item.field = pad > 1.0 ? "blend.radius" : "objects." + obj.name + ".sdf.resolution";
        }
    }
    item.hostBytes += denseBytes;
    return item;
}

// Per-frame entries, their BVHs, proximity data and (rt) the TLAS, for the larger of the
// pipelines' entry counts (a hybrid instance is two entries in the hybrid pipelines).
ResourceItem instanceItem(const Scene& scene, const ResourceRequest& request) {
    uint64_t hybrids = 0;
    for (const Instance& in : scene.instances) hybrids += scene.objects[in.objectIndex].type == ObjectType::Hybrid;
    uint64_t entries = scene.instances.size() + (usesFields(request) ? hybrids : 0);
    uint64_t perEntry = sizeof(gpu::GpuInstance) + 2 * sizeof(gpu::BvhNode) + sizeof(uint32_t) + sizeof(gpu::GpuBox) +
                        2 * sizeof(gpu::BvhNode) + sizeof(uint32_t);
    // VkAccelerationStructureInstanceKHR (64 B), and a TLAS plus build scratch of a few nodes each.
    uint64_t tlasPerEntry = request.rt ? 64 + 4 * 128 : 0;
    ResourceItem item{"instances", "instances", std::to_string(entries) + " traced entries", 0, 0, 0};
    item.deviceBytes = entries * (perEntry + tlasPerEntry);
    item.hostBytes = 2 * entries * perEntry + scene.instances.size() * sizeof(Instance);
    return item;
}

ResourceItem meshItem(const Scene& scene, const ResourceRequest& request) {
    uint64_t vertices = 0, triangles = 0;
    for (const Mesh& m : scene.meshes) {
        vertices += m.positions.size();
        triangles += m.triangles.size();
    }
    ResourceItem item{"mesh geometry", "models", std::to_string(triangles) + " triangles", 0, 0, 0};
    uint64_t flat = vertices * 2 * sizeof(glm::vec3) + triangles * (sizeof(glm::uvec3) + 2 * sizeof(gpu::BvhNode));
    item.deviceBytes = flat + (request.rt ? triangles * 128 : 0); // BLAS nodes and build scratch
    item.hostBytes = flat;
    return item;
}

ResourceItem imageItem(const ResourceRequest& request) {
    uint64_t pixels = uint64_t(request.width) * request.height;
    ResourceItem item{"images", "render", std::to_string(request.width) + "x" + std::to_string(request.height), 0, 0, 0};
    item.deviceBytes = pixels * sizeof(gpu::PixelAov);
    // Read-back frames, plus the EXR/PNG encoders' copies (a few floats per pixel).
    item.hostBytes = pixels * (uint64_t(std::max(1u, request.images)) * sizeof(gpu::PixelAov) + 64);
    return item;
}

// Hybrid instances whose padded boxes hold the centre of one of them: a ray through that
// point sphere-traces every one, so the count bounds the work per ray. Stops past the limit.
void checkOverlap(const Scene& scene, const ResourceLimits& limits) {
    std::vector<Aabb> boxes;
    std::vector<uint32_t> instanceOf;
    for (uint32_t i = 0; i < scene.instances.size(); ++i) {
        const Instance& in = scene.instances[i];
        if (scene.objects[in.objectIndex].type != ObjectType::Hybrid) continue;
        float reach = (gpu::MODEL_HALF_EXTENT * std::sqrt(3.0f)) * in.scale + sceneBlendPadding(scene) + in.animation.amplitude;
        Aabb b;
        b.lo = in.position - glm::vec3(reach);
        b.hi = in.position + glm::vec3(reach);
        boxes.push_back(b);
        instanceOf.push_back(i);
    }
    if (boxes.size() <= limits.maxOverlap) return;
    InstanceBvh bvh = buildInstanceBvh(boxes);
    std::vector<uint32_t> stack;
    for (size_t q = 0; q < boxes.size(); ++q) {
        glm::vec3 p = scene.instances[instanceOf[q]].position;
        uint32_t count = 0;
        stack.assign(1, 0u);
        while (!stack.empty() && count <= limits.maxOverlap) {
            const gpu::BvhNode& n = bvh.nodes[stack.back()];
            stack.pop_back();
            if (glm::any(glm::lessThan(p, n.lo)) || glm::any(glm::greaterThan(p, n.hi))) continue;
            if (n.count == 0) {
                stack.push_back(n.first);
                stack.push_back(n.first + 1);
                continue;
            }
            for (uint32_t k = 0; k < n.count; ++k) {
                const Aabb& b = boxes[bvh.indices[n.first + k]];
                count += glm::all(glm::greaterThanEqual(p, b.lo)) && glm::all(glm::lessThanEqual(p, b.hi));
            }
        }
        if (count > limits.maxOverlap)
            throw ResourceError("", "instances[" + std::to_string(instanceOf[q]) + "].position",
                                "more than " + std::to_string(limits.maxOverlap) +
                                    " hybrid instances reach the centre of this one within the blend radius (limit " +
                                    std::to_string(limits.maxOverlap) +
                                    "): every ray there would trace all of their fields; spread them out or reduce blend.radius");
    }
}

template <class Get> const ResourceItem& largest(const ResourceEstimate& e, Get get) {
    return *std::max_element(e.items.begin(), e.items.end(),
                             [&](const ResourceItem& a, const ResourceItem& b) { return get(a) < get(b); });
}

[[noreturn]] void overBudget(const ResourceEstimate& e, const char* what, uint64_t total, uint64_t limit,
                             uint64_t (*get)(const ResourceItem&), const char* limitName) {
    const ResourceItem& top = largest(e, get);
    throw ResourceError("", top.field,
                        std::string("the scene needs ") + formatBytes(total) + " of " + what + " (largest: " + top.quantity +
                            ", " + formatBytes(get(top)) + ", " + top.detail + "), more than the " + limitName + " of " +
                            formatBytes(limit));
}

} // namespace

uint64_t megabytesFromEnvironment(const char* name) {
    const char* env = std::getenv(name);
    if (!env) return 0;
    char* end = nullptr;
    unsigned long long mb = std::strtoull(env, &end, 10);
    if (end && *end == '\0' && mb > 0 && mb < (1ull << 40)) return uint64_t(mb) << 20;
    throw InputError(name, "", "must be a positive integer (MiB), got \"" + std::string(env) + "\"");
}

uint64_t hostMemoryLimit() {
    if (uint64_t bytes = megabytesFromEnvironment("MELDRT_HOST_MEMORY_LIMIT_MB")) return bytes;
    long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    if (pages <= 0 || page <= 0) return uint64_t(8) << 30;
    return uint64_t(pages) * uint64_t(page) / 4 * 3;
}

uint64_t ResourceEstimate::total(uint64_t ResourceItem::*field) const {
    uint64_t n = 0;
    for (const ResourceItem& i : items) n += i.*field;
    return n;
}

ResourceEstimate estimateResources(const Scene& scene, const ResourceRequest& request, const ResourceLimits& limits) {
    ResourceEstimate e;
    e.items.push_back(meshItem(scene, request));
    e.items.push_back(instanceItem(scene, request));
    e.items.push_back(imageItem(request));
    if (usesFields(request)) {
        e.items.push_back(gridItem(scene, request));
        checkOverlap(scene, limits);
    }
    if (uses(request, PipelineKind::HybridB)) e.items.push_back(latticeItem(scene, limits));
    return e;
}

void checkResources(const Scene& scene, const ResourceRequest& request, const ResourceLimits& limits) {
    ResourceEstimate e = estimateResources(scene, request, limits);
    uint64_t hostLimit = limits.hostBytes ? limits.hostBytes : hostMemoryLimit();
    // On a CPU device (lavapipe) every device allocation is host memory as well.
    uint64_t host = e.hostBytes() + (limits.deviceIsHost ? e.deviceBytes() : 0);
    auto hostOf = [](const ResourceItem& i) { return i.hostBytes; };
    auto deviceOf = [](const ResourceItem& i) { return i.deviceBytes; };
    auto samplesOf = [](const ResourceItem& i) { return i.samples; };
    if (host > hostLimit) overBudget(e, "host memory", host, hostLimit, +hostOf, "host-memory limit");
    if (limits.deviceBytes && e.deviceBytes() > limits.deviceBytes)
        overBudget(e, "device memory", e.deviceBytes(), limits.deviceBytes, +deviceOf, "device-memory budget");
    if (e.gridVoxels() > limits.gridBuildVoxels) {
        const ResourceItem& top = largest(e, [](const ResourceItem& i) { return i.gridVoxels; });
        throw ResourceError("", top.field,
                            "building the SDF grids that are not in the cache takes " + std::to_string(e.gridVoxels()) +
                                " voxels (" + top.detail + "), more than the limit of " +
                                std::to_string(limits.gridBuildVoxels) +
                                " per run; lower sdf.resolution, or build them a few at a time (built grids are cached)");
    }
    if (e.samples() > limits.buildSamples) {
        const ResourceItem& top = largest(e, samplesOf);
        throw ResourceError("", top.field,
                            "building " + top.quantity + " takes " + std::to_string(e.samples()) +
                                " field samples (" + top.detail + "), more than the limit of " +
                                std::to_string(limits.buildSamples) + "; lower sdf.resolution or blend.radius, or use fewer objects");
    }
}

std::string formatBytes(uint64_t bytes) {
    const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
    double v = double(bytes);
    int u = 0;
    while (v >= 1024.0 && u < 6) { v /= 1024.0; ++u; }
    char buf[32];
    std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
    return buf;
}

} // namespace meldrt
