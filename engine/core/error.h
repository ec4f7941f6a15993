// Error types shared by every layer. Input problems (bad scene, bad model) carry the file and
// the field they concern and map to exit code 2; everything else maps to exit code 1.
#pragma once

#include <stdexcept>
#include <string>

namespace meldrt {

// A failure that is not the user's input: Vulkan errors, I/O failures, missing features.
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// A feature that is specified but not built yet. Never fall back to a plausible wrong result.
class NotImplementedError : public Error {
public:
    explicit NotImplementedError(const std::string& what) : Error(what + ": not implemented yet") {}
};

// The run was interrupted (SIGINT, SIGTERM, SIGHUP) while interrupts were deferred; main exits
// with 128 + the signal number, as a shell reports a process ended by that signal.
class Interrupted : public std::runtime_error {
public:
    explicit Interrupted(int signal) : std::runtime_error("interrupted by signal " + std::to_string(signal)), signal_(signal) {}
    int signal() const { return signal_; }

private:
    int signal_;
};

// Invalid user input. what() reads "FILE: FIELD: message" (FIELD omitted when empty).
class InputError : public Error {
public:
    InputError(std::string file, std::string field, std::string message)
        : Error(format(file, field, message)), file_(std::move(file)), field_(std::move(field)),
          message_(std::move(message)) {}

    const std::string& file() const { return file_; }
    const std::string& field() const { return field_; }
    const std::string& message() const { return message_; }

private:
    static std::string format(const std::string& file, const std::string& field, const std::string& message) {
        std::string out = file.empty() ? std::string("<input>") : file;
        if (!field.empty()) out += ": " + field;
        return out + ": " + message;
    }
    std::string file_, field_, message_;
};

// A scene that needs more memory or work than this machine or a MeldRT limit allows: an input
// error (exit 2). Thrown deep inside the renderer with an empty file; withSceneFile adds it.
class ResourceError : public InputError {
public:
    ResourceError(std::string file, std::string field, std::string message)
        : InputError(std::move(file), std::move(field), std::move(message)) {}
    ResourceError withSceneFile(const std::string& sceneFile) const {
        return file().empty() ? ResourceError(sceneFile, field(), message()) : *this;
    }
};

} // namespace meldrt
