// Command line of `meldrt demo`.
#pragma once

#include "frame/frame_setup.h"
#include "gpu/context.h"

#include <filesystem>
#include <optional>
#include <string>

namespace meldrt {

// What the demo window shows: a pass of the current pipeline, or the composite's `source`
// channel as a false-colour mask.
enum class PassView { Composite, Triangle, Sdf, Source, Regions };

const char* toString(PassView view);

struct DemoOptions {
    bool help = false;
    std::filesystem::path scene;
    BackendKind backend = BackendKind::Auto;
    std::optional<PipelineKind> pipeline;
    PassView pass = PassView::Composite;
    std::optional<uint32_t> width, height; // initial window size (default: the scene's render size)
    std::optional<float> timeS;            // start the animation at this time, paused
    std::optional<float> stepS;            // advance the animation by this much per frame, not by wall time
    uint32_t frames = 0;                   // 0: run until the window is closed
    std::filesystem::path screenshot;      // PNG of the last presented image (needs --frames)
    bool overlay = true;
    bool vsync = true;
    bool validation = false;
    bool testResize = false;   // resize the window every few frames (tests)
    bool testSwitches = false; // press the demo's keys and move the camera every few frames (tests)
};

extern const char* const kDemoHelp;

// Parses the arguments after `demo` (argv[0] is "demo"). Throws UsageError.
DemoOptions parseDemoOptions(int argc, char** argv);

} // namespace meldrt
