// The validated scene: everything a renderer needs, with meshes already loaded and normalised.
#pragma once

#include "scene/mesh.h"
#include "sdf/sdf_sign.h"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace meldrt {

enum class ObjectType { Triangle, Hybrid };
enum class Primitive { None, Sphere, Box, Capsule, Torus };
enum class BlendOperator { Quadratic, Lse };
enum class PipelineKind { Triangle, SdfOnly, HybridA, HybridB };

struct RenderSettings {
    uint32_t width = 512;
    uint32_t height = 288;
    glm::vec3 background{0.6f, 0.7f, 0.9f};
};

// Pinhole camera; fovYDeg is the full vertical field of view.
struct Camera {
    glm::vec3 position{0.0f, 2.5f, 4.0f};
    glm::vec3 target{0.0f};
    glm::vec3 up{0.0f, 1.0f, 0.0f};
    float fovYDeg = 45.0f;
};

struct Light {
    glm::vec3 direction{-0.4f, -1.0f, -0.3f}; // direction the light travels (not normalised here)
    float ambient = 0.15f;
    bool shadows = true;
};

struct SdfSettings {
    uint32_t resolution = 64;          // coarse grid resolution per axis
    SdfSign sign = SdfSign::Winding;   // how mesh grids decide inside from outside
};

struct Object {
    std::string name;
    ObjectType type = ObjectType::Triangle;
    Primitive primitive = Primitive::None; // hybrid objects: analytic field instead of a mesh SDF
    uint32_t meshIndex = 0;                // into Scene::meshes (primitives get a generated mesh)
    SdfSettings sdf;
    glm::vec3 color{0.8f, 0.8f, 0.8f};
};

struct Animation {
    enum class Type { None, Oscillate };
    Type type = Type::None;
    glm::vec3 axis{1.0f, 0.0f, 0.0f}; // normalised at load
    float amplitude = 0.0f;
    float periodS = 1.0f;
    float phase = 0.0f; // in cycles: offset = amplitude * sin(2 pi (t / period + phase))
};

struct Instance {
    uint32_t objectIndex = 0;
    glm::vec3 position{0.0f};
    glm::vec3 rotationDeg{0.0f}; // applied X, then Y, then Z
    float scale = 1.0f;          // uniform only
    Animation animation;
};

struct Blend {
    BlendOperator op = BlendOperator::Quadratic;
    float radius = 0.1f;
};

// Thresholds on the triangle/SDF separation; unset values get defaults derived from the
// coarse voxel size once the hybrid pipelines exist.
struct Composition {
    std::optional<float> lower;
    std::optional<float> upper;
};

struct Scene {
    std::filesystem::path file; // the scene file, for messages
    RenderSettings render;
    Camera camera;
    Light light;
    std::vector<Mesh> meshes;   // unique meshes (models, builtins, primitive meshes)
    std::vector<std::string> meshNames; // "models" key, "builtin:plane", "primitive:sphere", ...
    std::vector<Object> objects;
    std::vector<Instance> instances;
    Blend blend;
    Composition composition;
    PipelineKind pipeline = PipelineKind::Triangle;

    // Object-to-world transform of instance i at time t (animation applied).
    glm::mat4 worldFromObject(size_t instanceIndex, float timeS) const;
};

// Loads and validates a scene file. Throws InputError naming the file and field on bad input.
Scene loadScene(const std::filesystem::path& file);

const char* toString(PipelineKind kind);

} // namespace meldrt
