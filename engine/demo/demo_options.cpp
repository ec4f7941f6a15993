#include "demo/demo_options.h"

#include "cli/options.h"

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace meldrt {

const char* const kDemoHelp =
    "usage: meldrt demo SCENE.json [options]\n"
    "\n"
    "Opens a window and renders the scene live with the same renderer as 'meldrt render'.\n"
    "Controls are listed in the overlay and in docs/demo.md.\n"
    "\n"
    "  --pipeline P           triangle | sdf-only | hybrid-a | hybrid-b (default: the scene's)\n"
    "  --pass P               composite | triangle | sdf | source | regions (default composite)\n"
    "  --backend B            auto | rt | compute (default auto, as for 'meldrt render')\n"
    "  --size WxH             initial window size (default: the scene's render size)\n"
    "  --time SECONDS         start the animation at this time, paused\n"
    "  --step SECONDS         advance the animation by this much per frame instead of wall time\n"
    "  --frames N             exit after presenting N frames\n"
    "  --screenshot OUT.png   with --frames: save the last presented image as a PNG\n"
    "  --no-overlay           start with the overlay hidden (H toggles it)\n"
    "  --no-vsync             start with vsync off (V toggles it)\n"
    "  --validation           enable the Vulkan validation layer; any message fails the run\n"
    "                         (also enabled by MELDRT_VALIDATION=1)\n"
    "  --test-resize          resize the window every few frames and recreate the surface once\n"
    "                         (for tests)\n"
    "  --test-switches        press every switch key and move the camera, one every few frames\n"
    "                         (for tests; needs --frames 75 to get through all of them)\n";

const char* toString(PassView view) {
    switch (view) {
    case PassView::Composite: return "composite";
    case PassView::Triangle: return "triangle";
    case PassView::Sdf: return "sdf";
    case PassView::Source: return "source";
    case PassView::Regions: return "regions";
    }
    return "?";
}

namespace {

PassView parsePass(const std::string& v) {
    if (v == "composite") return PassView::Composite;
    if (v == "triangle") return PassView::Triangle;
    if (v == "sdf") return PassView::Sdf;
    if (v == "source") return PassView::Source;
    if (v == "regions") return PassView::Regions;
    throw UsageError("--pass: expected composite, triangle, sdf, source or regions, got '" + v + "'");
}


float parseSeconds(const std::string& option, const std::string& v, bool positive) {
    char* end = nullptr;
    float t = std::strtof(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !std::isfinite(t))
        throw UsageError(option + ": expected a finite number, got '" + v + "'");
    if (positive && !(t > 0.0f)) throw UsageError(option + ": expected a positive number, got '" + v + "'");
    return t;
}

uint32_t parseCount(const std::string& option, const std::string& v) {
    if (v.empty() || v.size() > 7 || v.find_first_not_of("0123456789") != std::string::npos || std::stoul(v) == 0)
        throw UsageError(option + ": expected a positive integer, got '" + v + "'");
    return uint32_t(std::stoul(v));
}

} // namespace

DemoOptions parseDemoOptions(int argc, char** argv) {
    DemoOptions o;
    o.validation = validationRequestedByEnvironment();
    std::vector<std::string> args(argv + 1, argv + argc);
    size_t i = 0;
    auto value = [&](const std::string& option) {
        if (i >= args.size()) throw UsageError(option + ": missing value");
        return args[i++];
    };
    while (i < args.size()) {
        std::string a = args[i++];
        if (a == "-h" || a == "--help") { o.help = true; return o; }
        else if (a == "--pipeline") o.pipeline = parsePipeline(value(a));
        else if (a == "--pass") o.pass = parsePass(value(a));
        else if (a == "--backend") o.backend = parseBackend(value(a));
        else if (a == "--time") o.timeS = parseSeconds(a, value(a), false);
        else if (a == "--step") o.stepS = parseSeconds(a, value(a), true);
        else if (a == "--frames") o.frames = parseCount(a, value(a));
        else if (a == "--screenshot") o.screenshot = value(a);
        else if (a == "--no-overlay") o.overlay = false;
        else if (a == "--no-vsync") o.vsync = false;
        else if (a == "--validation") o.validation = true;
        else if (a == "--test-resize") o.testResize = true;
        else if (a == "--test-switches") o.testSwitches = true;
        else if (a == "--size") {
            std::string v = value(a);
            size_t x = v.find('x');
            if (x == std::string::npos) throw UsageError("--size: expected WxH, got '" + v + "'");
            o.width = parseDimension(v.substr(0, x), v);
            o.height = parseDimension(v.substr(x + 1), v);
        } else if (!a.empty() && a[0] == '-') throw UsageError("demo: unknown option '" + a + "'");
        else if (o.scene.empty()) o.scene = a;
        else throw UsageError("demo: more than one scene file given ('" + o.scene.string() + "', '" + a + "')");
    }
    if (o.scene.empty()) throw UsageError("demo: missing SCENE.json");
    if (!o.screenshot.empty() && o.frames == 0) throw UsageError("--screenshot: needs --frames N (the image of frame N is saved)");
    return o;
}

} // namespace meldrt
