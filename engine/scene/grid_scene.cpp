#include "scene/grid_scene.h"

#include "core/error.h"
#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"

#include <algorithm>
#include <cmath>

namespace meldrt {

GridShape gridShape(uint32_t count) {
    GridShape s;
    for (uint32_t r = 1; r * r <= count; ++r)
        if (count % r == 0) s.rows = r;
    s.cols = count / s.rows;
    return s;
}

glm::vec2 gridSpacing(const Aabb& meshBounds, const GridSceneOptions& o) {
    glm::vec3 e = meshBounds.extent();
    float gap = o.restGapFraction * o.blendRadius;
    return {e.x + gap, e.z + gap};
}

namespace {

// Smallest camera distance along -forward at which every point of `box` projects inside the
// frustum (exact per corner: a corner at lateral offset x and depth z along forward needs
// d >= |x| / tan(half fov) - z).
float framingDistance(const Aabb& box, const glm::vec3& target, const glm::vec3& forward, const glm::vec3& right,
                      const glm::vec3& up, float tanHalfX, float tanHalfY) {
    float d = 0.0f;
    for (int i = 0; i < 8; ++i) {
        glm::vec3 c{(i & 1) ? box.hi.x : box.lo.x, (i & 2) ? box.hi.y : box.lo.y, (i & 4) ? box.hi.z : box.lo.z};
        glm::vec3 v = c - target;
        float z = glm::dot(v, forward);
        d = std::max({d, std::abs(glm::dot(v, right)) / tanHalfX - z, std::abs(glm::dot(v, up)) / tanHalfY - z});
    }
    return d;
}

} // namespace

Scene makeGridScene(const GridSceneOptions& o) {
    if (o.count == 0) throw Error("makeGridScene: count must be at least 1");
    if (o.width == 0 || o.height == 0) throw Error("makeGridScene: image size must be positive");
    if (!std::filesystem::is_regular_file(o.model))
        throw InputError(o.model.string(), "", "model not found (pass --model PATH to the glTF of the monkey)");

    Scene scene;
    scene.file = o.model; // messages about the scene name the model it came from
    scene.render.width = o.width;
    scene.render.height = o.height;

    Mesh monkey = loadGltfMesh(o.model);
    normaliseToModelCube(monkey, o.model.string());
    Aabb mb = monkey.bounds();
    scene.meshes.push_back(std::move(monkey));
    scene.meshNames.push_back("suzanne");
    scene.meshes.push_back(makePlaneMesh());
    scene.meshNames.push_back("builtin:plane");

    Object hybrid;
    hybrid.name = "monkey";
    hybrid.type = ObjectType::Hybrid;
    hybrid.meshIndex = 0;
    hybrid.sdf.resolution = o.sdfResolution;
    hybrid.color = {0.9f, 0.55f, 0.3f};
    Object floor;
    floor.name = "floor";
    floor.type = ObjectType::Triangle;
    floor.meshIndex = 1;
    scene.objects = {hybrid, floor};

    GridShape shape = gridShape(o.count);
    glm::vec2 spacing = gridSpacing(mb, o);
    // Centred on the origin in XZ; model-space bounds are centred too (normaliseToModelCube).
    float x0 = -0.5f * spacing.x * float(shape.cols - 1);
    float z0 = -0.5f * spacing.y * float(shape.rows - 1);
    float amplitude = o.amplitudeFraction * o.blendRadius;
    Aabb gridBox; // every instance's surface at any time
    for (uint32_t r = 0; r < shape.rows; ++r)
        for (uint32_t c = 0; c < shape.cols; ++c) {
            Instance inst;
            inst.objectIndex = 0;
            inst.position = {x0 + spacing.x * float(c), 0.0f, z0 + spacing.y * float(r)};
            if (o.animated) {
                // Opposite phases in neighbouring columns: pairs of columns close in and part,
                // so gaps swing into and out of blend reach.
                inst.animation.type = Animation::Type::Oscillate;
                inst.animation.axis = {1.0f, 0.0f, 0.0f};
                inst.animation.amplitude = amplitude;
                inst.animation.periodS = o.periodS;
                inst.animation.phase = (c % 2) ? 0.5f : 0.0f;
            }
            glm::vec3 swing{o.animated ? amplitude : 0.0f, 0.0f, 0.0f};
            gridBox.expand(inst.position + mb.lo - swing);
            gridBox.expand(inst.position + mb.hi + swing);
            scene.instances.push_back(inst);
        }

    // The floor just below the monkeys (a triangle object: it never blends), large enough to
    // fill the view behind the grid.
    Instance floorInst;
    floorInst.objectIndex = 1;
    floorInst.position = {0.0f, mb.lo.y - 0.02f, 0.0f};
    floorInst.scale = 4.0f * std::max({gridBox.extent().x, gridBox.extent().z, 2.0f});
    scene.instances.push_back(floorInst);

    scene.blend.op = BlendOperator::Quadratic;
    scene.blend.radius = o.blendRadius;
    scene.pipeline = PipelineKind::Triangle;

    // Camera in front of the grid (the monkeys face +Z), raised by elevationDeg, at the
    // distance where the grid box (padded by the blend radius) just fits, plus a 5 % margin.
    Aabb framed = gridBox;
    framed.lo -= glm::vec3(o.blendRadius);
    framed.hi += glm::vec3(o.blendRadius);
    glm::vec3 target = framed.centre();
    float el = glm::radians(o.elevationDeg);
    glm::vec3 forward = -glm::vec3(0.0f, std::sin(el), std::cos(el)); // from camera to target
    glm::vec3 right = glm::normalize(glm::cross(forward, glm::vec3(0.0f, 1.0f, 0.0f)));
    glm::vec3 up = glm::cross(right, forward);
    float tanHalfY = std::tan(glm::radians(o.fovYDeg) * 0.5f);
    float tanHalfX = tanHalfY * float(o.width) / float(o.height);
    float d = 1.05f * framingDistance(framed, target, forward, right, up, tanHalfX, tanHalfY);
    scene.camera.position = target - forward * d;
    scene.camera.target = target;
    scene.camera.up = {0.0f, 1.0f, 0.0f};
    scene.camera.fovYDeg = o.fovYDeg;
    return scene;
}

} // namespace meldrt
