// Scene files (JSON, documented in docs/scene-format.md) into a validated Scene. Validation is
// strict: unknown keys, wrong types and out-of-range values are InputErrors naming the file and
// the field, because a silently ignored typo costs more time than a clear error.
#include "scene/scene.h"

#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"
#include "scene/json_fields.h"

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <functional>
#include <map>
#include <numbers>

namespace meldrt {

namespace {

namespace fs = std::filesystem;

// Shorter vectors cannot be normalised reliably in float.
constexpr float kMinDirectionLength = 1e-6f;
// Up vectors closer than ~0.06 degrees to the view direction give an unstable camera basis.
constexpr float kMinUpViewSine = 1e-3f;
constexpr int64_t kMaxImageSize = 16384;
constexpr int64_t kMinSdfResolution = 8;
constexpr int64_t kMaxSdfResolution = 512;
constexpr float kMinInstanceScale = 1e-4f;
constexpr float kMaxInstanceScale = 1e4f;
constexpr float kMaxCoordinate = 1e6f;

// ---- value constraints shared by several sections ----

float positiveNumber(const JsonValue& v) {
    float x = v.floatNumber();
    if (!(x > 0.0f)) v.fail("must be > 0, got " + formatNumber(x));
    return x;
}

float nonNegativeNumber(const JsonValue& v) {
    float x = v.floatNumber();
    if (x < 0.0f) v.fail("must be >= 0, got " + formatNumber(x));
    return x;
}

float numberInClosedRange(const JsonValue& v, float lo, float hi) {
    float x = v.floatNumber();
    if (x < lo || x > hi) v.fail("must be in [" + formatNumber(lo) + ", " + formatNumber(hi) + "], got " + formatNumber(x));
    return x;
}

int64_t integerInRange(const JsonValue& v, int64_t lo, int64_t hi) {
    int64_t x = v.integer();
    if (x < lo || x > hi) v.fail("must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(x));
    return x;
}

glm::vec3 colorVec3(const JsonValue& v) {
    glm::vec3 c = v.vec3();
    if (c.x < 0.0f || c.y < 0.0f || c.z < 0.0f) v.fail("colour components must be >= 0");
    return c;
}

glm::vec3 directionVec3(const JsonValue& v) {
    glm::vec3 d = v.vec3();
    if (!(glm::length(d) > kMinDirectionLength)) v.fail("must be a non-zero vector");
    return d;
}

template <typename E>
E enumValue(const JsonValue& v, std::initializer_list<std::pair<const char*, E>> options) {
    const std::string& s = v.string();
    std::string expected;
    for (const auto& [name, value] : options) {
        if (s == name) return value;
        expected += (expected.empty() ? "\"" : ", \"") + std::string(name) + "\"";
    }
    v.fail("must be one of " + expected + ", got \"" + s + "\"");
}

bool startsWith(const std::string& s, std::string_view prefix) { return s.rfind(prefix, 0) == 0; }

// Builds a Scene section by section; the order of the parse calls fixes which error comes first.
class SceneLoader {
public:
    explicit SceneLoader(const fs::path& file) : file_(file), name_(file.string()) {}

    Scene load() {
        Json doc = readJsonFile(file_);
        if (!doc.is_object()) throw InputError(name_, "", "the top level must be a JSON object");
        JsonObject root(JsonValue(doc, name_, ""), {"render", "camera", "light", "models", "objects", "instances",
                                                    "blend", "composition", "pipeline"});
        scene_.file = file_;
        if (auto v = root.find("render")) parseRender(*v);
        parseCamera(root.require("camera"));
        if (auto v = root.find("light")) parseLight(*v);
        if (auto v = root.find("models")) parseModels(*v);
        parseObjects(root.require("objects"));
        parseInstances(root.require("instances"));
        if (auto v = root.find("blend")) parseBlend(*v);
        if (auto v = root.find("composition")) parseComposition(*v);
        if (auto v = root.find("pipeline")) scene_.pipeline = parsePipeline(*v);
        return std::move(scene_);
    }

private:
    void parseRender(const JsonValue& v) {
        JsonObject render(v, {"width", "height", "background"});
        if (auto w = render.find("width")) scene_.render.width = uint32_t(integerInRange(*w, 1, kMaxImageSize));
        if (auto h = render.find("height")) scene_.render.height = uint32_t(integerInRange(*h, 1, kMaxImageSize));
        if (auto b = render.find("background")) scene_.render.background = colorVec3(*b);
    }

    void parseCamera(const JsonValue& v) {
        JsonObject camera(v, {"position", "target", "up", "fov_y_deg"});
        Camera& c = scene_.camera;
        c.position = camera.require("position").vec3();
        JsonValue target = camera.require("target");
        c.target = target.vec3();
        if (!(glm::length(c.target - c.position) > kMinDirectionLength)) target.fail("must differ from camera.position");
        std::optional<JsonValue> up = camera.find("up");
        c.up = up ? directionVec3(*up) : glm::vec3(0.0f, 1.0f, 0.0f);
        glm::vec3 view = glm::normalize(c.target - c.position);
        if (glm::length(glm::cross(view, glm::normalize(c.up))) < kMinUpViewSine) {
            throw InputError(name_, "camera.up", up ? "must not be parallel to the view direction"
                                                    : "the default [0, 1, 0] is parallel to the view direction; give camera.up");
        }
        if (auto fov = camera.find("fov_y_deg")) {
            c.fovYDeg = fov->floatNumber();
            if (!(c.fovYDeg > 0.0f && c.fovYDeg < 180.0f)) fov->fail("must be in (0, 180), got " + formatNumber(c.fovYDeg));
        }
    }

    void parseLight(const JsonValue& v) {
        JsonObject light(v, {"direction", "ambient", "shadows"});
        if (auto d = light.find("direction")) scene_.light.direction = directionVec3(*d);
        if (auto a = light.find("ambient")) scene_.light.ambient = numberInClosedRange(*a, 0.0f, 1.0f);
        if (auto s = light.find("shadows")) scene_.light.shadows = s->boolean();
    }

    // Every model is checked for existence (catches typos early); only used models are loaded.
    void parseModels(const JsonValue& v) {
        for (const auto& [name, entry] : v.members()) {
            // ':' is reserved for the "builtin:" and "primitive:" mesh namespaces.
            if (name.empty() || name.find(':') != std::string::npos) entry.fail("model names must be non-empty and must not contain ':'");
            const std::string& relative = entry.string();
            if (relative.empty()) entry.fail("must be a non-empty path");
            fs::path resolved = file_.parent_path() / fs::path(relative);
            std::error_code ec;
            if (!fs::exists(resolved, ec)) entry.fail("file not found: " + resolved.string());
            if (fs::is_directory(resolved, ec)) entry.fail("not a file: " + resolved.string());
            models_[name] = resolved;
        }
    }

    void parseObjects(const JsonValue& v) {
        auto members = v.members();
        if (members.empty()) v.fail("must contain at least one object");
        for (const auto& [name, entry] : members) {
            if (name.empty()) entry.fail("object names must be non-empty");
            objectIndex_[name] = uint32_t(scene_.objects.size());
            scene_.objects.push_back(parseObject(name, entry));
        }
    }

    Object parseObject(const std::string& name, const JsonValue& v) {
        JsonObject obj(v, {"type", "mesh", "primitive", "sdf", "color"});
        Object o;
        o.name = name;
        o.type = enumValue<ObjectType>(obj.require("type"), {{"triangle", ObjectType::Triangle}, {"hybrid", ObjectType::Hybrid}});
        if (o.type == ObjectType::Triangle) {
            if (auto p = obj.find("primitive")) p->fail("only hybrid objects can use a primitive; give a mesh");
            if (auto s = obj.find("sdf")) s->fail("sdf settings are only allowed on hybrid objects");
            o.meshIndex = meshFor(obj.require("mesh"));
        } else {
            std::optional<JsonValue> mesh = obj.find("mesh"), primitive = obj.find("primitive");
            if (mesh && primitive) v.fail("give either mesh or primitive, not both");
            if (!mesh && !primitive) v.fail("a hybrid object needs either mesh or primitive");
            if (mesh) {
                o.meshIndex = meshFor(*mesh);
            } else {
                o.primitive = parsePrimitive(*primitive);
                o.meshIndex = primitiveMesh(o.primitive);
            }
            if (auto s = obj.find("sdf")) o.sdf = parseSdf(*s);
        }
        if (auto c = obj.find("color")) o.color = colorVec3(*c);
        return o;
    }

    static Primitive parsePrimitive(const JsonValue& v) {
        return enumValue<Primitive>(v, {{"sphere", Primitive::Sphere}, {"box", Primitive::Box},
                             {"capsule", Primitive::Capsule}, {"torus", Primitive::Torus}});
    }

    static SdfSettings parseSdf(const JsonValue& v) {
        JsonObject sdf(v, {"resolution", "sign"});
        SdfSettings s;
        if (auto r = sdf.find("resolution")) s.resolution = uint32_t(integerInRange(*r, kMinSdfResolution, kMaxSdfResolution));
        if (auto g = sdf.find("sign")) s.sign = enumValue<SdfSign>(*g, {{"winding", SdfSign::Winding}, {"flood", SdfSign::Flood}});
        return s;
    }

    uint32_t meshFor(const JsonValue& v) {
        const std::string& name = v.string();
        if (startsWith(name, "builtin:")) {
            if (name == "builtin:plane") return addMesh(name, [] { return makePlaneMesh(); });
            if (name == "builtin:sphere") return addMesh(name, [] { return makeSphereMesh(); });
            if (name == "builtin:box") return addMesh(name, [] { return makeBoxMesh(); });
            v.fail("unknown builtin mesh \"" + name + "\" (builtins: builtin:plane, builtin:sphere, builtin:box)");
        }
        auto it = models_.find(name);
        if (it == models_.end()) v.fail("unknown mesh \"" + name + "\": neither a key of models nor builtin:plane|sphere|box");
        const fs::path& path = it->second;
        return addMesh(name, [&path] {
            Mesh mesh = loadGltfMesh(path);
            normaliseToModelCube(mesh, path.string());
            return mesh;
        });
    }

    uint32_t primitiveMesh(Primitive p) {
        switch (p) {
        case Primitive::Sphere: return addMesh("primitive:sphere", [] { return makeSphereMesh(0.4f); });
        case Primitive::Box: return addMesh("primitive:box", [] { return makeBoxMesh(0.4f); });
        case Primitive::Capsule: return addMesh("primitive:capsule", [] { return makeCapsuleMesh(); });
        case Primitive::Torus: return addMesh("primitive:torus", [] { return makeTorusMesh(); });
        case Primitive::None: break;
        }
        throw Error("primitiveMesh: no primitive");
    }

    // Meshes are shared by name so several objects on one model load and store it once.
    uint32_t addMesh(const std::string& name, const std::function<Mesh()>& make) {
        auto it = meshIndex_.find(name);
        if (it != meshIndex_.end()) return it->second;
        uint32_t index = uint32_t(scene_.meshes.size());
        scene_.meshes.push_back(make());
        scene_.meshNames.push_back(name);
        meshIndex_[name] = index;
        return index;
    }

    void parseInstances(const JsonValue& v) {
        std::vector<JsonValue> elements = v.elements();
        if (elements.empty()) v.fail("must contain at least one instance");
        for (const JsonValue& e : elements) scene_.instances.push_back(parseInstance(e));
    }

    Instance parseInstance(const JsonValue& v) {
        JsonObject inst(v, {"object", "position", "rotation_deg", "scale", "animation"});
        Instance i;
        JsonValue object = inst.require("object");
        auto it = objectIndex_.find(object.string());
        if (it == objectIndex_.end()) object.fail("unknown object \"" + object.string() + "\"");
        i.objectIndex = it->second;
        if (auto p = inst.find("position")) i.position = p->vec3();
        if (auto r = inst.find("rotation_deg")) i.rotationDeg = r->vec3();
        if (auto s = inst.find("scale")) {
            if (s->json().is_array()) s->fail("scale must be a single number: only uniform scale is supported");
            i.scale = positiveNumber(*s);
            // Object-space epsilons and blend paddings (radius / scale) break down far from 1.
            if (i.scale < kMinInstanceScale || i.scale > kMaxInstanceScale)
                s->fail("must be within [" + formatNumber(kMinInstanceScale) + ", " + formatNumber(kMaxInstanceScale) +
                        "] (float precision of the object transforms), got " + formatNumber(i.scale));
        }
        if (glm::any(glm::greaterThan(glm::abs(i.position), glm::vec3(kMaxCoordinate))))
            inst.require("position").fail("every coordinate must be within +-" + formatNumber(kMaxCoordinate) +
                                           " (float precision), got " + formatNumber(std::max({std::fabs(i.position.x), std::fabs(i.position.y), std::fabs(i.position.z)})));
        if (auto a = inst.find("animation")) i.animation = parseAnimation(*a);
        return i;
    }

    // "oscillate" needs axis, amplitude and period_s; "none" accepts (and checks) the same keys
    // so an animation can be switched off without deleting it.
    static Animation parseAnimation(const JsonValue& v) {
        JsonObject anim(v, {"type", "axis", "amplitude", "period_s", "phase"});
        Animation a;
        a.type = enumValue<Animation::Type>(anim.require("type"), {{"none", Animation::Type::None}, {"oscillate", Animation::Type::Oscillate}});
        bool required = a.type == Animation::Type::Oscillate;
        auto field = [&](std::string_view key) { return required ? std::optional(anim.require(key)) : anim.find(key); };
        if (auto axis = field("axis")) a.axis = glm::normalize(directionVec3(*axis));
        if (auto amp = field("amplitude")) a.amplitude = nonNegativeNumber(*amp);
        if (auto period = field("period_s")) a.periodS = positiveNumber(*period);
        if (auto phase = anim.find("phase")) a.phase = phase->floatNumber();
        return a;
    }

    void parseBlend(const JsonValue& v) {
        JsonObject blend(v, {"operator", "radius"});
        if (auto op = blend.find("operator"))
            scene_.blend.op = enumValue<BlendOperator>(*op, {{"quadratic", BlendOperator::Quadratic}, {"lse", BlendOperator::Lse}});
        if (auto r = blend.find("radius")) scene_.blend.radius = positiveNumber(*r);
    }

    void parseComposition(const JsonValue& v) {
        JsonObject comp(v, {"lower", "upper"});
        Composition& c = scene_.composition;
        if (auto lo = comp.find("lower")) c.lower = nonNegativeNumber(*lo);
        if (auto hi = comp.find("upper")) {
            c.upper = nonNegativeNumber(*hi);
            if (c.lower && *c.upper < *c.lower)
                hi->fail("must be >= composition.lower (" + formatNumber(*c.lower) + "), got " + formatNumber(*c.upper));
        }
    }

    static PipelineKind parsePipeline(const JsonValue& v) {
        return enumValue<PipelineKind>(v, {{"triangle", PipelineKind::Triangle}, {"sdf-only", PipelineKind::SdfOnly},
                             {"hybrid-a", PipelineKind::HybridA}, {"hybrid-b", PipelineKind::HybridB}});
    }

    fs::path file_;
    std::string name_;
    Scene scene_;
    std::map<std::string, fs::path> models_;       // name -> resolved path
    std::map<std::string, uint32_t> meshIndex_;    // mesh name -> index into scene_.meshes
    std::map<std::string, uint32_t> objectIndex_;  // object name -> index into scene_.objects
};

glm::vec3 animationOffset(const Animation& a, float timeS) {
    if (a.type == Animation::Type::None) return glm::vec3(0.0f);
    // Reduce to one cycle in double so long-running animations keep their precision.
    double cycles = double(timeS) / double(a.periodS) + double(a.phase);
    cycles -= std::floor(cycles);
    float s = float(std::sin(2.0 * std::numbers::pi * cycles));
    return a.axis * (a.amplitude * s);
}

} // namespace

Scene loadScene(const std::filesystem::path& file) { return SceneLoader(file).load(); }

glm::mat4 Scene::worldFromObject(size_t instanceIndex, float timeS) const {
    if (instanceIndex >= instances.size()) {
        throw Error("worldFromObject: instance " + std::to_string(instanceIndex) + " out of range (" +
                    std::to_string(instances.size()) + " instances)");
    }
    const Instance& inst = instances[instanceIndex];
    // glm::rotate post-multiplies, so this builds T * Rz * Ry * Rx * S: X is applied first.
    glm::mat4 m = glm::translate(glm::mat4(1.0f), inst.position + animationOffset(inst.animation, timeS));
    m = glm::rotate(m, glm::radians(inst.rotationDeg.z), glm::vec3(0.0f, 0.0f, 1.0f));
    m = glm::rotate(m, glm::radians(inst.rotationDeg.y), glm::vec3(0.0f, 1.0f, 0.0f));
    m = glm::rotate(m, glm::radians(inst.rotationDeg.x), glm::vec3(1.0f, 0.0f, 0.0f));
    return glm::scale(m, glm::vec3(inst.scale));
}

const char* toString(PipelineKind kind) {
    switch (kind) {
    case PipelineKind::Triangle: return "triangle";
    case PipelineKind::SdfOnly: return "sdf-only";
    case PipelineKind::HybridA: return "hybrid-a";
    case PipelineKind::HybridB: return "hybrid-b";
    }
    return "unknown";
}

} // namespace meldrt
