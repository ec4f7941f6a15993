// Strict JSON reading: parsing with located errors, and typed field accessors (see json_fields.h).
#include "scene/json_fields.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace meldrt {

namespace {

// nlohmann messages start with "[json.exception.parse_error.101] parse error at line 1, column 4: ";
// keep only the explanation, since we report the position ourselves.
std::string stripNlohmannPrefix(const std::string& what) {
    size_t column = what.find("column ");
    if (column != std::string::npos) {
        size_t colon = what.find(": ", column);
        if (colon != std::string::npos) return what.substr(colon + 2);
    }
    size_t bracket = what.find("] ");
    return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

// Line and column as nlohmann's lexer counts them; `byte` is the count of characters read.
std::string positionOf(const std::string& text, size_t byte) {
    size_t end = std::min(byte, text.size());
    size_t line = 1, lineStart = 0;
    for (size_t i = 0; i < end; ++i) {
        if (text[i] == '\n') { ++line; lineStart = i + 1; }
    }
    size_t column = byte >= lineStart ? byte - lineStart : 0;
    return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

// Follows a SAX pass through the document so that duplicate keys and overflowing numbers can
// name their field: nlohmann reports the former not at all and the latter without a location.
// A SAX pass, not the DOM parser's callback: that callback rescans the parent array at every
// object's end, which is quadratic in the number of instances.
class LocationTracker {
public:
    LocationTracker(const std::string& file, const std::string& text) : file_(file), text_(text) {}

    bool null() { return value(); }
    bool boolean(bool) { return value(); }
    bool number_integer(Json::number_integer_t) { return value(); }
    bool number_unsigned(Json::number_unsigned_t) { return value(); }
    bool number_float(Json::number_float_t, const Json::string_t&) { return value(); }
    bool string(Json::string_t&) { return value(); }
    bool binary(Json::binary_t&) { return value(); }
    bool start_object(std::size_t) { push(false); return true; }
    bool start_array(std::size_t) { push(true); return true; }
    bool end_object() { stack_.pop_back(); return true; }
    bool end_array() { stack_.pop_back(); return true; }
    bool key(Json::string_t& key) {
        Frame& top = stack_.back();
        top.lastKey = key;
        // nlohmann silently keeps the last duplicate; a repeated key is almost always a mistake.
        if (!top.keys.insert(key).second) throw InputError(file_, childPath(top.path, key), "duplicate key");
        return true;
    }
    bool parse_error(std::size_t byte, const std::string&, const nlohmann::detail::exception& e) {
        // Out-of-range (406) is a number such as 1e999 that overflows a double: name its field.
        if (e.id == 406) throw InputError(file_, currentPath(), "invalid JSON: " + stripNlohmannPrefix(e.what()));
        throw InputError(file_, "", "invalid JSON at " + positionOf(text_, byte) + ": " + stripNlohmannPrefix(e.what()));
    }

private:
    struct Frame {
        bool isArray = false;
        std::string path;
        size_t count = 0;      // arrays: elements started so far
        std::string lastKey;   // objects: key of the value being read
        std::set<std::string> keys;
    };

    bool value() {
        if (!stack_.empty() && stack_.back().isArray) ++stack_.back().count;
        return true;
    }

    // Path of the value the parser is currently reading.
    std::string currentPath() const {
        if (stack_.empty()) return "";
        const Frame& top = stack_.back();
        return top.isArray ? indexPath(top.path, top.count) : childPath(top.path, top.lastKey);
    }

    void push(bool isArray) {
        Frame frame;
        frame.isArray = isArray;
        frame.path = currentPath();
        if (!stack_.empty() && stack_.back().isArray) ++stack_.back().count;
        stack_.push_back(std::move(frame));
    }

    const std::string& file_;
    const std::string& text_;
    std::vector<Frame> stack_;
};

std::string quoteKeys(std::initializer_list<std::string_view> keys) {
    std::string out;
    for (std::string_view k : keys) out += (out.empty() ? "" : ", ") + std::string(k);
    return out;
}

} // namespace

void checkJsonNesting(std::string_view text, int maxDepth, const std::string& file) {
    int depth = 0;
    bool inString = false, escaped = false;
    for (char c : text) {
        if (inString) {
            if (escaped) escaped = false;
            else if (c == '\\') escaped = true;
            else if (c == '"') inString = false;
        } else if (c == '"') {
            inString = true;
        } else if (c == '{' || c == '[') {
            if (++depth > maxDepth)
                throw InputError(file, "", "JSON is nested deeper than " + std::to_string(maxDepth) + " levels");
        } else if (c == '}' || c == ']') {
            --depth;
        }
    }
}

Json parseJsonText(const std::string& text, const std::string& file) {
    // The location tracker keeps a path per open level, so depth must be bounded before parsing.
    checkJsonNesting(text, kMaxSceneJsonDepth, file);
    LocationTracker tracker(file, text);
    Json::sax_parse(text, &tracker, Json::input_format_t::json, /*strict=*/true, /*ignore_comments=*/false);
    try {
        return Json::parse(text, nullptr, /*allow_exceptions=*/true, /*ignore_comments=*/false);
    } catch (const Json::exception& e) { // the SAX pass has reported every syntax error already
        throw InputError(file, "", std::string("invalid JSON: ") + stripNlohmannPrefix(e.what()));
    }
}

Json readJsonFile(const std::filesystem::path& file) {
    const std::string name = file.string();
    std::error_code ec;
    // A directory opens fine as a stream on Linux and only fails on read; say what it is.
    if (std::filesystem::is_directory(file, ec)) throw InputError(name, "", "cannot open file: it is a directory");
    // Only regular files: a FIFO or /dev/zero would block or never end.
    if (std::filesystem::exists(file, ec) && !std::filesystem::is_regular_file(file, ec))
        throw InputError(name, "", "cannot open file: not a regular file");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError(name, "", "cannot open file");
    const uintmax_t size = std::filesystem::file_size(file, ec);
    if (ec) throw InputError(name, "", "cannot read its size");
    if (size > kMaxSceneFileBytes)
        throw InputError(name, "", "file is " + std::to_string(size) + " bytes, larger than the limit of " +
                                       std::to_string(kMaxSceneFileBytes) + " bytes (64 MiB)");
    std::string text(static_cast<size_t>(size), '\0');
    in.read(text.data(), static_cast<std::streamsize>(size));
    if (in.bad() || static_cast<uintmax_t>(in.gcount()) != size) throw InputError(name, "", "cannot read file");
    return parseJsonText(text, name);
}

std::string childPath(const std::string& parent, std::string_view key) {
    return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string indexPath(const std::string& parent, size_t index) {
    return parent + "[" + std::to_string(index) + "]";
}

std::string formatNumber(double value) {
    std::ostringstream out;
    out << value;
    return out.str();
}

void JsonValue::fail(const std::string& message) const { throw InputError(file_, path_, message); }

double JsonValue::number() const {
    if (!value_->is_number()) fail(std::string("must be a number, got ") + value_->type_name());
    double d = value_->get<double>();
    if (!std::isfinite(d)) fail("must be a finite number");
    // Everything downstream is float; a silent conversion to infinity would poison the render.
    if (std::fabs(d) > double(std::numeric_limits<float>::max())) fail("number out of range: " + formatNumber(d));
    return d;
}

int64_t JsonValue::integer() const {
    if (value_->is_number_unsigned()) {
        uint64_t u = value_->get<uint64_t>();
        if (u > uint64_t(std::numeric_limits<int64_t>::max())) fail("integer out of range");
        return int64_t(u);
    }
    if (value_->is_number_integer()) return value_->get<int64_t>();
    // dump() keeps "512.0" as written, which explains why an integral-looking value is refused.
    if (value_->is_number()) fail("must be an integer (no decimal point or exponent), got " + value_->dump());
    fail(std::string("must be an integer, got ") + value_->type_name());
}

bool JsonValue::boolean() const {
    if (!value_->is_boolean()) fail(std::string("must be a boolean (true or false), got ") + value_->type_name());
    return value_->get<bool>();
}

const std::string& JsonValue::string() const {
    if (!value_->is_string()) fail(std::string("must be a string, got ") + value_->type_name());
    return value_->get_ref<const std::string&>();
}

glm::vec3 JsonValue::vec3() const {
    if (!value_->is_array() || value_->size() != 3) {
        std::string got = value_->is_array() ? "an array of " + std::to_string(value_->size()) + " elements"
                                             : std::string(value_->type_name());
        fail("must be an array of 3 numbers, got " + got);
    }
    glm::vec3 v;
    for (int i = 0; i < 3; ++i) v[i] = JsonValue((*value_)[size_t(i)], file_, indexPath(path_, size_t(i))).floatNumber();
    return v;
}

std::vector<JsonValue> JsonValue::elements() const {
    if (!value_->is_array()) fail(std::string("must be an array, got ") + value_->type_name());
    std::vector<JsonValue> out;
    for (size_t i = 0; i < value_->size(); ++i) out.emplace_back((*value_)[i], file_, indexPath(path_, i));
    return out;
}

std::vector<std::pair<std::string, JsonValue>> JsonValue::members() const {
    if (!value_->is_object()) fail(std::string("must be an object, got ") + value_->type_name());
    std::vector<std::pair<std::string, JsonValue>> out;
    for (auto it = value_->begin(); it != value_->end(); ++it) {
        out.emplace_back(it.key(), JsonValue(*it, file_, childPath(path_, it.key())));
    }
    return out;
}

JsonObject::JsonObject(const JsonValue& value, std::initializer_list<std::string_view> allowedKeys) : value_(value) {
    if (!value.json().is_object()) value.fail(std::string("must be an object, got ") + value.json().type_name());
    for (auto it = value.json().begin(); it != value.json().end(); ++it) {
        const std::string& key = it.key();
        bool known = false;
        for (std::string_view allowed : allowedKeys) known = known || key == allowed;
        if (!known) {
            throw InputError(value.file(), childPath(value.path(), key),
                             "unknown key (expected one of: " + quoteKeys(allowedKeys) + ")");
        }
    }
}

bool JsonObject::has(std::string_view key) const { return value_.json().contains(std::string(key)); }

std::optional<JsonValue> JsonObject::find(std::string_view key) const {
    auto it = value_.json().find(std::string(key));
    if (it == value_.json().end()) return std::nullopt;
    return JsonValue(*it, value_.file(), childPath(value_.path(), key));
}

JsonValue JsonObject::require(std::string_view key) const {
    std::optional<JsonValue> v = find(key);
    if (!v) throw InputError(value_.file(), childPath(value_.path(), key), "missing required field");
    return *v;
}

} // namespace meldrt
