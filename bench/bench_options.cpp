#include "bench.h"

#include "cli/options.h"
#include "gpu/context.h"

#include <algorithm>
#include <cstdlib>

#ifndef MELDRT_SOURCE_DIR
#define MELDRT_SOURCE_DIR "."
#endif

namespace meldrt::bench {

const char* kBenchHelp =
    "usage: meldrt bench [options]\n"
    "\n"
    "Runs the thesis's evaluation sweep on the grid scene (N hybrid monkeys blending with their\n"
    "neighbours, a triangle floor) for every method and writes a report folder: results.csv,\n"
    "results.json, REPORT.md, plots (gnuplot) and the blend-region masks. Progress goes to stderr.\n"
    "\n"
    "  --quick              one small sweep: counts 2,4, 2 warm-up + 3 frames, 64x36\n"
    "  --thesis             the thesis's protocol: 500 frames after warm-up, 1920x1080 (the thesis\n"
    "                       does not state its resolution; see docs/bench.md). Hours on lavapipe.\n"
    "  --counts N,N,...     instance counts (default 2,4,8,16,32,64)\n"
    "  --frames N           measured frames per method and count (default 16)\n"
    "  --warmup N           unmeasured frames first; lavapipe compiles shaders at the first\n"
    "                       dispatch (default 2, at least 1)\n"
    "  --size WxH           image size (default 960x540)\n"
    "  --methods LIST       comma-separated: triangle, sdf-only, hybrid-a and hybrid-b (the\n"
    "                       selective scheme: SDF work in blend regions only), hybrid-a-thesis,\n"
    "                       hybrid-b-full (the thesis's schemes), hybrid-b-incremental (every\n"
    "                       brick, refreshed when its inputs change) (default all)\n"
    "  --backend B          auto | rt | compute | all (all: both, one Vulkan context each)\n"
    "  --animated-only      only the animated variant\n"
    "  --static-only        only the static variant\n"
    "  --model PATH         glTF of the monkey (default: the source tree's scenes/assets/suzanne.glb)\n"
    "  --out DIR            report folder, replaced atomically (default bench/results/latest)\n"
    "  --validation         enable the Vulkan validation layer; any message fails the run\n"
    "  --no-exact-reference skip the exact-distance reference of the blend regions (CPU, seconds\n"
    "                       per count at the default size)\n"
    "\n"
    "Cold start (instead of the sweep):\n"
    "  --cold-start         for each backend x pipeline, time a child `meldrt render` of the default\n"
    "                       scene with an empty private MESA_SHADER_CACHE_DIR: its first frame (the\n"
    "                       --stats wall time, shader compilation included) and the rest (setup).\n"
    "                       Writes REPORT.md and cold_start.csv to --out (default\n"
    "                       bench/results/cold-start); --backend defaults to all\n"
    "  --pipelines LIST     with --cold-start: triangle, sdf-only, hybrid-a, hybrid-b (default all)\n"
    "  --cold-start-binary PATH   meldrt binary the children run (default: this one), e.g. an old build\n"
    "  --cold-start-label TEXT    names the measured build in the CSV (default 'this build')\n"
    "  --cold-start-scene PATH    scene (default: the source tree's scenes/default.json)\n"
    "  --baseline PATH      cold-start CSV shown as 'before' (default: the source tree's\n"
    "                       bench/cold_start_baseline.csv; a missing file shows no before column)\n";

const std::vector<MethodInfo>& allMethods() {
    static const std::vector<MethodInfo> m = {
        {Method::Triangle, "triangle", "Triangle-only", PipelineKind::Triangle, BrickUpdate::Incremental,
         HybridScheme::Selective},
        {Method::SdfOnly, "sdf-only", "SDF-only 256^3", PipelineKind::SdfOnly, BrickUpdate::Incremental,
         HybridScheme::Selective},
        {Method::HybridA, "hybrid-a", "Hybrid-A", PipelineKind::HybridA, BrickUpdate::Incremental,
         HybridScheme::Selective},
        {Method::HybridAThesis, "hybrid-a-thesis", "Hybrid-A thesis scheme", PipelineKind::HybridA,
         BrickUpdate::Incremental, HybridScheme::Thesis},
        {Method::HybridB, "hybrid-b", "Hybrid-B", PipelineKind::HybridB, BrickUpdate::Incremental,
         HybridScheme::Selective},
        {Method::HybridBFull, "hybrid-b-full", "Hybrid-B full", PipelineKind::HybridB, BrickUpdate::Full,
         HybridScheme::Thesis},
        {Method::HybridBIncremental, "hybrid-b-incremental", "Hybrid-B incremental", PipelineKind::HybridB,
         BrickUpdate::Incremental, HybridScheme::Thesis},
    };
    return m;
}

const MethodInfo& info(Method m) {
    for (const MethodInfo& i : allMethods())
        if (i.method == m) return i;
    return allMethods().front();
}

const char* toString(Variant v) { return v == Variant::Animated ? "animated" : "static"; }

namespace {

std::vector<std::string> splitList(const std::string& v) {
    std::vector<std::string> out;
    size_t start = 0;
    while (true) {
        size_t comma = v.find(',', start);
        out.push_back(v.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

uint32_t parseCount(const std::string& option, const std::string& s, uint32_t lo, uint32_t hi) {
    if (s.empty() || s.size() > 7 || s.find_first_not_of("0123456789") != std::string::npos)
        throw UsageError(option + ": expected an integer, got '" + s + "'");
    unsigned long v = std::stoul(s);
    if (v < lo || v > hi)
        throw UsageError(option + ": must be in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '" + s + "'");
    return uint32_t(v);
}

} // namespace

BenchOptions parseBenchOptions(int argc, char** argv) {
    BenchOptions o;
    o.validation = validationRequestedByEnvironment();
    o.model = std::filesystem::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb";
    o.coldStartScene = std::filesystem::path(MELDRT_SOURCE_DIR) / "scenes/default.json";
    o.coldStartBaseline = std::filesystem::path(MELDRT_SOURCE_DIR) / "bench/cold_start_baseline.csv";
    o.commandLine = "meldrt";
    for (int i = 0; i < argc; ++i) o.commandLine += std::string(" ") + argv[i];

    // Presets first, so explicit options given anywhere on the line override them.
    std::vector<std::string> args(argv + 1, argv + argc);
    bool quick = std::count(args.begin(), args.end(), "--quick") > 0;
    bool thesis = std::count(args.begin(), args.end(), "--thesis") > 0;
    if (quick && thesis) throw UsageError("bench: --quick and --thesis exclude each other");
    if (quick) {
        o.quick = true;
        o.preset = "quick";
        o.counts = {2, 4};
        o.warmup = 2;
        o.frames = 3;
        o.width = 64;
        o.height = 36;
    }
    if (thesis) {
        o.thesis = true;
        o.preset = "thesis";
        o.frames = 500;
        o.warmup = 10;
        o.width = 1920;
        o.height = 1080;
    }
    bool animatedOnly = false, staticOnly = false;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= args.size()) throw UsageError(a + ": missing value");
            return args[++i];
        };
        if (a == "-h" || a == "--help") o.help = true;
        else if (a == "--quick" || a == "--thesis") continue;
        else if (a == "--counts") {
            std::string v = value();
            o.counts.clear();
            for (const std::string& s : splitList(v)) {
                uint32_t c = parseCount("--counts", s, 1, 4096);
                if (std::find(o.counts.begin(), o.counts.end(), c) != o.counts.end())
                    throw UsageError("--counts: " + s + " given twice");
                o.counts.push_back(c);
            }
            std::sort(o.counts.begin(), o.counts.end());
        } else if (a == "--frames") o.frames = parseCount(a, value(), 1, 100000);
        else if (a == "--warmup") o.warmup = parseCount(a, value(), 1, 100000);
        else if (a == "--size") {
            std::string v = value();
            size_t x = v.find('x');
            if (x == std::string::npos) throw UsageError("--size: expected WxH, got '" + v + "'");
            o.width = parseCount("--size", v.substr(0, x), 1, 16384);
            o.height = parseCount("--size", v.substr(x + 1), 1, 16384);
        } else if (a == "--methods") {
            std::string v = value();
            o.methods.clear();
            for (const std::string& s : splitList(v)) {
                auto it = std::find_if(allMethods().begin(), allMethods().end(),
                                       [&](const MethodInfo& m) { return s == m.id; });
                if (it == allMethods().end())
                    throw UsageError("--methods: unknown method '" + s +
                                     "' (expected triangle, sdf-only, hybrid-a, hybrid-b-full, hybrid-b-incremental)");
                if (std::find(o.methods.begin(), o.methods.end(), it->method) != o.methods.end())
                    throw UsageError("--methods: '" + s + "' given twice");
                o.methods.push_back(it->method);
            }
        } else if (a == "--backend") {
            o.backend = value();
            o.backendGiven = true;
            if (o.backend != "auto" && o.backend != "rt" && o.backend != "compute" && o.backend != "all")
                throw UsageError("--backend: expected auto, rt, compute or all, got '" + o.backend + "'");
        } else if (a == "--animated-only") animatedOnly = true;
        else if (a == "--static-only") staticOnly = true;
        else if (a == "--model") o.model = value();
        else if (a == "--out") {
            o.out = value();
            o.outGiven = true;
            if (o.out.empty()) throw UsageError("--out: empty path");
        } else if (a == "--validation") o.validation = true;
        else if (a == "--no-exact-reference") o.exactReference = false;
        else if (a == "--cold-start") o.coldStart = true;
        else if (a == "--cold-start-binary") o.coldStartBinary = value();
        else if (a == "--cold-start-label") o.coldStartLabel = value();
        else if (a == "--cold-start-scene") o.coldStartScene = value();
        else if (a == "--baseline") o.coldStartBaseline = value();
        else if (a == "--pipelines") {
            std::string v = value();
            o.coldStartPipelines.clear();
            for (const std::string& s : splitList(v)) {
                if (s != "triangle" && s != "sdf-only" && s != "hybrid-a" && s != "hybrid-b")
                    throw UsageError("--pipelines: unknown pipeline '" + s +
                                     "' (expected triangle, sdf-only, hybrid-a, hybrid-b)");
                if (std::find(o.coldStartPipelines.begin(), o.coldStartPipelines.end(), s) != o.coldStartPipelines.end())
                    throw UsageError("--pipelines: '" + s + "' given twice");
                o.coldStartPipelines.push_back(s);
            }
        }
        else throw UsageError("bench: unknown option '" + a + "'");
    }
    if (o.coldStart) {
        if (quick || thesis) throw UsageError("bench: --cold-start excludes --quick and --thesis");
        if (!o.outGiven) o.out = "bench/results/cold-start";
        if (!o.backendGiven) o.backend = "all";
    }
    if (animatedOnly && staticOnly) throw UsageError("bench: --animated-only and --static-only exclude each other");
    if (animatedOnly) o.variants = {Variant::Animated};
    if (staticOnly) o.variants = {Variant::Static};
    if (o.methods.empty())
        for (const MethodInfo& m : allMethods()) o.methods.push_back(m.method);
    // Keep the table order whatever order --methods used.
    std::sort(o.methods.begin(), o.methods.end());
    return o;
}

} // namespace meldrt::bench
