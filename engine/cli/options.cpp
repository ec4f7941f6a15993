#include "cli/options.h"

#include <cmath>
#include <cstdlib>
#include <vector>

namespace meldrt {

namespace {

const char* kInfoHelp =
    "usage: meldrt info [--backend auto|rt|compute] [--validation]\n"
    "\n"
    "Reports the selected Vulkan device, its driver and API version, whether it supports the\n"
    "ray tracing pipeline and ray queries, and the backend that --backend would choose.\n";

const char* kRenderHelp =
    "usage: meldrt render SCENE.json -o OUT.exr [options]\n"
    "\n"
    "  -o, --output OUT.exr   EXR with channels R,G,B,A, Z, N.X,N.Y,N.Z, source (required)\n"
    "  --png OUT.png          also write an sRGB PNG preview of the colour\n"
    "  --pipeline P           triangle | sdf-only | hybrid-a | hybrid-b (default: the scene's)\n"
    "  --pass P               composite | triangle | sdf | all (default composite); all writes\n"
    "                         OUT_<pass>.exr for every pass and a contact sheet OUT_sheet.png\n"
    "                         (or the --png path)\n"
    "  --backend B            auto | rt | compute (default auto: rt where the device has the ray\n"
    "                         tracing pipeline and ray queries, else compute)\n"
    "  --size WxH             override render.width/height\n"
    "  --time SECONDS         evaluate animations at this time (default 0)\n"
    "  --brick-update M       hybrid-b: incremental (default) | full (every brick every frame)\n"
    "  --scheme S             hybrid-a: selective (default: SDF work only in blend regions) |\n"
    "                         thesis (sphere-trace every hybrid instance's padded box)\n"
    "  --stats                print per-pass timings and bricks updated for each image\n"
    "  --validation           enable the Vulkan validation layer; any message fails the run\n"
    "                         (also enabled by MELDRT_VALIDATION=1)\n";

PassKind parsePass(const std::string& v) {
    if (v == "composite") return PassKind::Composite;
    if (v == "triangle") return PassKind::Triangle;
    if (v == "sdf") return PassKind::Sdf;
    if (v == "all") return PassKind::All;
    throw UsageError("--pass: expected composite, triangle, sdf or all, got '" + v + "'");
}


float parseTime(const std::string& v) {
    char* end = nullptr;
    float t = std::strtof(v.c_str(), &end);
    if (v.empty() || *end != '\0' || !std::isfinite(t)) throw UsageError("--time: expected a finite number, got '" + v + "'");
    return t;
}

// Walks argv, handing each option and its value to `handle`.
class Args {
public:
    Args(int argc, char** argv, int first) : args_(argv + first, argv + argc) {}
    bool done() const { return i_ >= args_.size(); }
    std::string next() { return args_[i_++]; }
    std::string value(const std::string& option) {
        if (done()) throw UsageError(option + ": missing value");
        return next();
    }

private:
    std::vector<std::string> args_;
    size_t i_ = 0;
};

Command parseInfo(Args& args) {
    Command cmd;
    cmd.kind = Command::Kind::Info;
    cmd.info.validation = validationRequestedByEnvironment();
    while (!args.done()) {
        std::string a = args.next();
        if (a == "-h" || a == "--help") return {Command::Kind::CommandHelp, kInfoHelp};
        else if (a == "--backend") cmd.info.backend = parseBackend(args.value(a));
        else if (a == "--validation") cmd.info.validation = true;
        else throw UsageError("info: unknown option '" + a + "'");
    }
    return cmd;
}

Command parseRender(Args& args) {
    Command cmd;
    cmd.kind = Command::Kind::Render;
    RenderOptions& r = cmd.render;
    r.validation = validationRequestedByEnvironment();
    while (!args.done()) {
        std::string a = args.next();
        if (a == "-h" || a == "--help") return {Command::Kind::CommandHelp, kRenderHelp};
        else if (a == "-o" || a == "--output") r.output = args.value(a);
        else if (a == "--png") r.png = args.value(a);
        else if (a == "--pipeline") r.pipeline = parsePipeline(args.value(a));
        else if (a == "--pass") r.pass = parsePass(args.value(a));
        else if (a == "--backend") r.backend = parseBackend(args.value(a));
        else if (a == "--time") r.timeS = parseTime(args.value(a));
        else if (a == "--validation") r.validation = true;
        else if (a == "--stats") r.stats = true;
        else if (a == "--brick-update") {
            std::string v = args.value(a);
            if (v == "incremental") r.brickUpdate = BrickUpdate::Incremental;
            else if (v == "full") r.brickUpdate = BrickUpdate::Full;
            else throw UsageError("--brick-update: expected incremental or full, got '" + v + "'");
        } else if (a == "--scheme") {
            std::string v = args.value(a);
            if (v == "selective") r.scheme = HybridScheme::Selective;
            else if (v == "thesis") r.scheme = HybridScheme::Thesis;
            else throw UsageError("--scheme: expected selective or thesis, got '" + v + "'");
        } else if (a == "--size") {
            std::string v = args.value(a);
            size_t x = v.find('x');
            if (x == std::string::npos) throw UsageError("--size: expected WxH, got '" + v + "'");
            r.width = parseDimension(v.substr(0, x), v);
            r.height = parseDimension(v.substr(x + 1), v);
        } else if (!a.empty() && a[0] == '-') throw UsageError("render: unknown option '" + a + "'");
        else if (r.scene.empty()) r.scene = a;
        else throw UsageError("render: more than one scene file given ('" + r.scene.string() + "', '" + a + "')");
    }
    if (r.scene.empty()) throw UsageError("render: missing SCENE.json");
    if (r.output.empty()) throw UsageError("render: missing -o OUT.exr");
    return cmd;
}

} // namespace

BackendKind parseBackend(const std::string& v) {
    if (v == "auto") return BackendKind::Auto;
    if (v == "rt") return BackendKind::RayTracing;
    if (v == "compute") return BackendKind::Compute;
    throw UsageError("--backend: expected auto, rt or compute, got '" + v + "'");
}

PipelineKind parsePipeline(const std::string& v) {
    if (v == "triangle") return PipelineKind::Triangle;
    if (v == "sdf-only") return PipelineKind::SdfOnly;
    if (v == "hybrid-a") return PipelineKind::HybridA;
    if (v == "hybrid-b") return PipelineKind::HybridB;
    throw UsageError("--pipeline: expected triangle, sdf-only, hybrid-a or hybrid-b, got '" + v + "'");
}

uint32_t parseDimension(const std::string& s, const std::string& whole) {
    if (s.empty() || s.size() > 5 || s.find_first_not_of("0123456789") != std::string::npos)
        throw UsageError("--size: expected WxH with positive integers, got '" + whole + "'");
    unsigned long v = std::stoul(s);
    if (v == 0 || v > 16384) throw UsageError("--size: each dimension must be in 1..16384, got '" + whole + "'");
    return uint32_t(v);
}

Command parseCommandLine(int argc, char** argv) {
    if (argc < 2) return {};
    std::string c = argv[1];
    Args args(argc, argv, 2);
    if (c == "-h" || c == "--help" || c == "help") return {};
    if (c == "info") return parseInfo(args);
    if (c == "render") return parseRender(args);
    throw UsageError("unknown command '" + c + "'");
}

} // namespace meldrt
