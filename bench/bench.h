// `meldrt bench`: the thesis's evaluation sweep (sections 3.5, 4.4, 4.5) over the grid scene,
// every method side by side in one run, written as a report folder (CSV, JSON, Markdown, plots).
#pragma once

#include "frame/frame_setup.h"
#include "gpu/memory.h"

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace meldrt::bench {

enum class Method { Triangle, SdfOnly, HybridA, HybridBFull, HybridBIncremental, HybridAThesis, HybridB };
enum class Variant { Animated, Static };

struct MethodInfo {
    Method method;
    const char* id;    // CSV / command-line name
    const char* label; // tables and plots
    PipelineKind pipeline;
    BrickUpdate brickUpdate;
    HybridScheme scheme;
};

const std::vector<MethodInfo>& allMethods();
const MethodInfo& info(Method m);
const char* toString(Variant v);

struct BenchOptions {
    std::vector<uint32_t> counts{2, 4, 8, 16, 32, 64};
    // Defaults sized for a full sweep in a few minutes on a 2-core machine with lavapipe.
    uint32_t frames = 16;
    uint32_t warmup = 2;
    uint32_t width = 960, height = 540;
    std::vector<Method> methods; // all when parsed without --methods
    std::vector<Variant> variants{Variant::Animated, Variant::Static};
    std::string backend = "auto"; // auto | rt | compute | all
    std::filesystem::path out = "bench/results/latest";
    std::filesystem::path model;  // default: the source tree's scenes/assets/suzanne.glb
    float timeStepS = 1.0f / 60.0f; // animated frames advance by this much
    bool quick = false, thesis = false, validation = false, help = false;
    bool exactReference = true; // --no-exact-reference turns the exact-distance quality columns off
    std::string preset = "default"; // default | quick | thesis
    std::string commandLine;        // as typed, for the report
    // --cold-start: only the cold-start table (see cold_start.h), into its own default folder.
    bool coldStart = false;
    std::filesystem::path coldStartBinary;   // default: this binary
    std::filesystem::path coldStartScene;    // default: the source tree's scenes/default.json
    std::filesystem::path coldStartBaseline; // default: the source tree's bench/cold_start_baseline.csv
    std::string coldStartLabel = "this build";
    std::vector<std::string> coldStartPipelines{"triangle", "sdf-only", "hybrid-a", "hybrid-b"};
    bool outGiven = false, backendGiven = false;
};

extern const char* kBenchHelp;

// Throws UsageError on bad values.
BenchOptions parseBenchOptions(int argc, char** argv);

struct Summary {
    double avg = 0.0, min = 0.0, max = 0.0;
    double median = 0.0; // robust against the stalls a shared CPU (lavapipe) adds
};

// Colour statistics of one method's image against a reference inside a mask.
struct Quality {
    uint64_t pixels = 0;     // pixels in the mask
    double mae = 0.0;        // mean |a - b| over R, G, B (linear, clamped to [0, 1])
    double psnrDb = 0.0;     // 10 log10(1 / MSE); +inf when identical
    double differing = 0.0;  // fraction of mask pixels with any channel differing by > 1/255
};

// One method's image against the exact-distance reference (frame/exact_blend.h) inside the
// blend region: the field from closest-point distances and the winding-number sign, no grid.
struct ExactError {
    uint64_t pixels = 0;       // blend-region pixels
    uint64_t sameSurface = 0;  // both hit, |Z - Z_ref| <= kExactSurfaceZ
    double hitMismatch = 0.0;  // fraction of pixels where exactly one of them hits
    double otherSurface = 0.0; // fraction where both hit but more than kExactSurfaceZ apart (a
                               // bridge seen by one only, the floor behind it seen by the other)
    double zMae = 0.0;         // mean |Z - Z_ref| over sameSurface, world units
    double normalDeg = 0.0;    // mean angle between the normals over sameSurface, degrees
    Quality color;             // colour over all blend-region pixels, as the other quality columns
};

// 2 coarse voxels of the bench's monkeys (scale 1, 64^3): farther apart, two hits are on
// different surfaces and averaging their depths would only measure which one each method saw.
inline constexpr double kExactSurfaceZ = 2.0 / 64.0;

struct RunResult {
    std::string backend;
    Variant variant = Variant::Animated;
    uint32_t count = 0;
    Method method = Method::Triangle;
    bool missing = false;
    std::string missingReason;
    uint32_t frames = 0;
    double setupSeconds = 0.0;  // Renderer construction (pipelines, static buffers, BLASes)
    double warmupSeconds = 0.0; // all warm-up frames (shader compilation, grid builds)
    bool gpuTimestamps = false;
    Summary frameMs; // GPU passes + CPU BVH builds (see docs/bench.md)
    Summary wallMs;  // FrameStats::frameCpuMs
    double fps = 0.0; // 1000 / frameMs.avg
    double tlasGpuMs = 0, brickUpdateGpuMs = 0, traceGpuMs = 0, instanceBvhCpuMs = 0, proximityCpuMs = 0; // averages
    double bricksUpdatedAvg = 0.0;
    uint32_t bricksTotal = 0;
    double bricksSlottedAvg = 0.0;  // Hybrid-B: bricks with a slot of their own (not base slots)
    double regionsAvg = 0.0;        // selective scheme: blend regions per frame
    double regionCpuMs = 0.0;       // ... and their search plus (rt) region BLAS build, per frame
    uint32_t regionDepthMin = 0, regionDepthMax = 0; // Hybrid-A: octree depths of the regions (0: none)
    bool hasRegionPixels = false;
    double regionPixelShare = 0.0;  // quality frame: pixels whose primary ray crosses a blend region
    std::array<uint64_t, std::size_t(MemoryCategory::Count)> memBytes{};
    bool hasQuality = false;
    Quality outside, inside; // vs triangle-only outside blend regions, vs SDF-only 256^3 inside
    bool hasExact = false;
    ExactError exact;        // vs the exact-distance reference inside blend regions
    bool hasSpecks = false;  // composites and SDF passes only (the triangle pass is the baseline)
    uint64_t specks = 0;     // dark specks neither the triangle nor the SDF-only frame has (io/image_checks.h)
    uint64_t speckSurfacePixels = 0; // continuous-surface pixels the check judged
};

struct DeviceLine {
    std::string backend, deviceName, deviceType, driverName, driverInfo;
};

struct BenchReport {
    BenchOptions options;
    std::vector<DeviceLine> devices;
    std::vector<RunResult> results;
    std::vector<std::string> notes;
    std::string hostCpu; // bench::hostCpu(): what lavapipe runs on
    std::string loadAverageStart, loadAverageEnd; // /proc/loadavg where readable: others' load skews lavapipe timings
    double totalSeconds = 0.0;
    std::string startedUtc;
};

// Writes results.csv, results.json, REPORT.md and the plots into `dir` (which exists).
void writeReportFiles(const BenchReport& report, const std::filesystem::path& dir);

} // namespace meldrt::bench
