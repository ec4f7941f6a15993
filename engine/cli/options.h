// Command-line parsing for the meldrt executable.
#pragma once

#include "core/error.h"
#include "frame/frame_setup.h"
#include "gpu/context.h"

#include <filesystem>
#include <optional>
#include <string>

namespace meldrt {

// A malformed command line (exit code 2).
class UsageError : public Error {
public:
    explicit UsageError(const std::string& m) : Error(m) {}
};

struct InfoOptions {
    BackendKind backend = BackendKind::Auto;
    bool validation = false;
};

struct RenderOptions {
    std::filesystem::path scene;
    std::filesystem::path output;
    std::filesystem::path png;
    std::optional<PipelineKind> pipeline;
    PassKind pass = PassKind::Composite;
    BackendKind backend = BackendKind::Auto;
    std::optional<uint32_t> width, height;
    float timeS = 0.0f;
    bool validation = false;
    bool stats = false;
    BrickUpdate brickUpdate = BrickUpdate::Incremental;
    HybridScheme scheme = HybridScheme::Selective;
};

struct Command {
    enum class Kind { Help, CommandHelp, Info, Render };
    Kind kind = Kind::Help;
    std::string helpText;
    InfoOptions info;
    RenderOptions render;
};

Command parseCommandLine(int argc, char** argv);

// Option values shared by the sub-commands (same spellings and messages everywhere).
BackendKind parseBackend(const std::string& v);
PipelineKind parsePipeline(const std::string& v);
uint32_t parseDimension(const std::string& s, const std::string& whole); // one side of --size WxH

} // namespace meldrt
