// Strict, typed access to JSON input files. Every accessor throws InputError naming the file and
// a JSON-path-like field ("camera.position", "instances[2].scale") so users can find the mistake.
#pragma once

#include "core/error.h"
#include "core/math.h"
#include "scene/json_limits.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace meldrt {

// ordered_json keeps the file's key order, so e.g. object indices follow the order of the file.
using Json = nlohmann::ordered_json;

// Limits of a scene file, checked before parsing (docs/scene-format.md states them).
constexpr uintmax_t kMaxSceneFileBytes = uintmax_t(64) << 20;
constexpr int kMaxSceneJsonDepth = 64;

// Reads and parses a JSON file. Missing file, syntax error (with line and column), duplicate key
// or a number that overflows a double all become InputError.
Json readJsonFile(const std::filesystem::path& file);
Json parseJsonText(const std::string& text, const std::string& file);

std::string childPath(const std::string& parent, std::string_view key); // "a" + "b" -> "a.b"
std::string indexPath(const std::string& parent, size_t index);         // "a" + 2 -> "a[2]"
std::string formatNumber(double value);                                  // short form for messages

// A JSON value together with where it came from, for messages.
class JsonValue {
public:
    JsonValue(const Json& value, std::string file, std::string path)
        : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

    const Json& json() const { return *value_; }
    const std::string& file() const { return file_; }
    const std::string& path() const { return path_; }
    [[noreturn]] void fail(const std::string& message) const;

    double number() const;       // finite and within float range (renderers use float)
    float floatNumber() const { return static_cast<float>(number()); }
    int64_t integer() const;     // written as an integer literal: 512, not 512.0
    bool boolean() const;
    const std::string& string() const;
    glm::vec3 vec3() const;      // exactly three finite numbers
    std::vector<JsonValue> elements() const;                        // requires an array
    std::vector<std::pair<std::string, JsonValue>> members() const; // requires an object

private:
    const Json* value_;
    std::string file_, path_;
};

// A JSON object whose keys must all be known: typos are errors rather than silently ignored.
class JsonObject {
public:
    JsonObject(const JsonValue& value, std::initializer_list<std::string_view> allowedKeys);

    bool has(std::string_view key) const;
    std::optional<JsonValue> find(std::string_view key) const;
    JsonValue require(std::string_view key) const; // "missing required field" when absent
    const JsonValue& self() const { return value_; }

private:
    JsonValue value_;
};

} // namespace meldrt
