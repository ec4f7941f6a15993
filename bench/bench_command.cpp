// `meldrt bench`: runs the sweep (backends x variants x counts x methods), one Renderer per
// method and count so memory and timings are that method's alone, and writes the report
// folder through a temporary sibling that is renamed into place at the end.
#include "bench.h"
#include "cold_start.h"

#include "cli/commands.h"
#include "cli/options.h"
#include "core/error.h"
#include "core/platform.h"
#include "frame/blend_regions.h"
#include "frame/exact_blend.h"
#include "gpu/context.h"
#include "io/image_checks.h"
#include "io/png_io.h"
#include "render/renderer.h"
#include "scene/grid_scene.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <memory>

namespace meldrt {

namespace bench {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

Summary summarise(const std::vector<double>& v) {
    Summary s;
    if (v.empty()) return s;
    s.min = s.max = v[0];
    double sum = 0.0;
    for (double x : v) {
        sum += x;
        s.min = std::min(s.min, x);
        s.max = std::max(s.max, x);
    }
    s.avg = sum / double(v.size());
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    size_t n = sorted.size();
    s.median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    return s;
}

// The frame time the report ranks methods by: what the thesis's Nsight figures cover (ray
// tracing and intersection, Hybrid-B's brick update) plus the host work every frame needs: the
// BVH builds, and in the selective scheme the blend regions and their BLAS. Without timestamps
// only the wall clock is left.
double frameTimeMs(const FrameStats& s) {
    if (!s.gpuTimestamps) return s.frameCpuMs;
    return s.tlasBuildGpuMs + s.brickUpdateGpuMs + s.traceGpuMs + s.instanceBvhCpuMs + s.proximityCpuMs +
           s.regions.cpuMs + s.regionBlasMs;
}

// Animated frames advance by a fixed step; warm-up frames run just before t = 0 so the
// measured sequence continues the warm-up's (incremental brick updates see real motion).
float frameTime(const BenchOptions& o, Variant v, int frameIndex) {
    return v == Variant::Animated ? float(frameIndex) * o.timeStepS : 0.0f;
}

// The instant the quality images are taken: closest approach of neighbouring columns for the
// animated grid (a quarter period), t = 0 for the static one.
float qualityTime(Variant v, const GridSceneOptions& g) { return v == Variant::Animated ? 0.25f * g.periodS : 0.0f; }

FrameDesc makeDesc(const MethodInfo& m, const BenchOptions& o, float t) {
    FrameDesc d;
    d.width = o.width;
    d.height = o.height;
    d.timeS = t;
    d.pipeline = m.pipeline;
    d.fineGrids = true; // only read by SdfOnly: the 256^3 baseline
    d.brickUpdate = m.brickUpdate;
    d.scheme = m.scheme;
    return d;
}

// Blend region: pixels where blending moved the visible surface, judged from the two
// references alone: SDF-only 256^3 and triangle-only disagree on hit/miss, or their depths
// differ by more than the composition's lower threshold (0.6 coarse voxels). Outside blend
// regions the 256^3 field follows the mesh to about one fine voxel, well below that.
std::vector<uint8_t> blendMask(const AovImage& tri, const AovImage& sdf, float tau) {
    std::vector<uint8_t> mask(tri.pixels.size(), 0);
    for (size_t i = 0; i < mask.size(); ++i) {
        float a = tri.pixels[i].depth, b = sdf.pixels[i].depth;
        bool ha = std::isfinite(a), hb = std::isfinite(b);
        mask[i] = (ha != hb) || (ha && hb && std::abs(a - b) > tau);
    }
    return mask;
}

Quality compare(const AovImage& img, const AovImage& ref, const std::vector<uint8_t>& mask, uint8_t want) {
    Quality q;
    double sumAbs = 0.0, sumSq = 0.0;
    uint64_t differing = 0;
    for (size_t i = 0; i < mask.size(); ++i) {
        if (mask[i] != want) continue;
        ++q.pixels;
        bool diff = false;
        for (int c = 0; c < 3; ++c) {
            double a = std::clamp(double(img.pixels[i].color[c]), 0.0, 1.0);
            double b = std::clamp(double(ref.pixels[i].color[c]), 0.0, 1.0);
            double d = std::abs(a - b);
            sumAbs += d;
            sumSq += d * d;
            diff |= d > 1.0 / 255.0;
        }
        differing += diff;
    }
    if (q.pixels == 0) return q;
    double n = 3.0 * double(q.pixels);
    q.mae = sumAbs / n;
    double mse = sumSq / n;
    q.psnrDb = mse > 0.0 ? 10.0 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
    q.differing = double(differing) / double(q.pixels);
    return q;
}

// Angle between two normals in degrees (0 for a zero vector, which a hit never has).
double angleDeg(const glm::vec3& a, const glm::vec3& b) {
    const double la = glm::length(a), lb = glm::length(b);
    if (!(la > 0.0) || !(lb > 0.0)) return 0.0;
    return glm::degrees(std::acos(std::clamp(double(glm::dot(a, b)) / (la * lb), -1.0, 1.0)));
}

ExactError compareExact(const AovImage& img, const AovImage& ref, const std::vector<uint8_t>& mask) {
    ExactError e;
    e.color = compare(img, ref, mask, 1);
    uint64_t mismatch = 0, other = 0;
    double sumZ = 0.0, sumAngle = 0.0;
    for (size_t i = 0; i < mask.size(); ++i) {
        if (!mask[i]) continue;
        ++e.pixels;
        const gpu::PixelAov &a = img.pixels[i], &b = ref.pixels[i];
        const bool ha = std::isfinite(a.depth), hb = std::isfinite(b.depth);
        if (ha != hb) ++mismatch;
        if (!ha || !hb) continue;
        const double dz = std::abs(double(a.depth) - double(b.depth));
        if (dz > kExactSurfaceZ) {
            ++other;
            continue;
        }
        ++e.sameSurface;
        sumZ += dz;
        sumAngle += angleDeg(a.normal, b.normal);
    }
    if (e.pixels) {
        e.hitMismatch = double(mismatch) / double(e.pixels);
        e.otherSurface = double(other) / double(e.pixels);
    }
    if (e.sameSurface) {
        e.zMae = sumZ / double(e.sameSurface);
        e.normalDeg = sumAngle / double(e.sameSurface);
    }
    return e;
}

void writeMaskPng(const std::filesystem::path& file, const std::vector<uint8_t>& mask, uint32_t w, uint32_t h) {
    std::vector<uint8_t> rgb(mask.size() * 3);
    for (size_t i = 0; i < mask.size(); ++i) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = mask[i] ? 255 : 0;
    writePngRgb8(file, w, h, rgb);
}

class Sweep {
public:
    Sweep(const BenchOptions& o, const std::filesystem::path& dir) : o_(o), dir_(dir) {}

    void runBackend(BackendKind kind, BenchReport& report) {
        Context ctx({kind, o_.validation});
        const DeviceReport& d = ctx.report();
        std::string backend = meldrt::toString(d.backend);
        report.devices.push_back({backend, d.deviceName, d.deviceType, d.driverName, d.driverInfo});
        std::fprintf(stderr, "[bench] backend %s: %s (%s), driver %s (%s)\n", backend.c_str(), d.deviceName.c_str(),
                     d.deviceType.c_str(), d.driverName.c_str(), d.driverInfo.c_str());
        for (Variant v : o_.variants)
            for (uint32_t count : o_.counts) runCase(ctx, backend, v, count, report);
        if (ctx.validationMessageCount() > 0)
            throw Error(std::to_string(ctx.validationMessageCount()) + " Vulkan validation message(s) reported");
    }

private:
    GridSceneOptions gridOptions(Variant v, uint32_t count) const {
        GridSceneOptions g;
        g.model = o_.model;
        g.count = count;
        g.animated = v == Variant::Animated;
        g.width = o_.width;
        g.height = o_.height;
        return g;
    }

    // Times one method; leaves the renderer alive for the quality frame.
    RunResult timeMethod(Context& ctx, const Scene& scene, const MethodInfo& m, Variant v, Renderer& r,
                         const MemoryStats& before) {
        RunResult res;
        auto warm = Clock::now();
        for (int i = -int(o_.warmup); i < 0; ++i) {
            throwIfInterrupted(); // ^C stops at a frame boundary; the caller removes the folder
            r.renderFrame(makeDesc(m, o_, frameTime(o_, v, i)));
        }
        res.warmupSeconds = secondsSince(warm);
        std::vector<double> ft, wall, tlas, bricks, trace, ibvh, prox, upd, slotted, regions, regionMs;
        for (uint32_t i = 0; i < o_.frames; ++i) {
            throwIfInterrupted();
            r.renderFrame(makeDesc(m, o_, frameTime(o_, v, int(i))));
            const FrameStats& s = r.lastStats();
            res.gpuTimestamps = s.gpuTimestamps;
            ft.push_back(frameTimeMs(s));
            wall.push_back(s.frameCpuMs);
            tlas.push_back(s.tlasBuildGpuMs);
            bricks.push_back(s.brickUpdateGpuMs);
            trace.push_back(s.traceGpuMs);
            ibvh.push_back(s.instanceBvhCpuMs);
            prox.push_back(s.proximityCpuMs);
            upd.push_back(double(s.bricksUpdated));
            slotted.push_back(double(s.bricksSlotted));
            regions.push_back(double(s.regions.regions));
            regionMs.push_back(s.regions.cpuMs + s.regionBlasMs);
            // Hybrid-B's brick test has no octree depth: its range stays empty.
            BlendRegionStats::widenDepths(res.regionDepthMin, res.regionDepthMax, s.regions.depthMin, s.regions.depthMax);
            res.bricksTotal = s.bricksTotal;
        }
        res.frames = o_.frames;
        res.frameMs = summarise(ft);
        res.wallMs = summarise(wall);
        res.fps = res.frameMs.avg > 0.0 ? 1000.0 / res.frameMs.avg : 0.0;
        res.tlasGpuMs = summarise(tlas).avg;
        res.brickUpdateGpuMs = summarise(bricks).avg;
        res.traceGpuMs = summarise(trace).avg;
        res.instanceBvhCpuMs = summarise(ibvh).avg;
        res.proximityCpuMs = summarise(prox).avg;
        res.bricksUpdatedAvg = summarise(upd).avg;
        res.bricksSlottedAvg = summarise(slotted).avg;
        res.regionsAvg = summarise(regions).avg;
        res.regionCpuMs = summarise(regionMs).avg;
        // This renderer's allocations only: whatever the context held before it was created
        // (nothing, normally) is subtracted.
        const MemoryStats& now = r.memory();
        for (std::size_t c = 0; c < now.bytes.size(); ++c)
            res.memBytes[c] = now.bytes[c] - std::min(now.bytes[c], before.bytes[c]);
        (void)ctx;
        (void)scene;
        return res;
    }

    void runCase(Context& ctx, const std::string& backend, Variant v, uint32_t count, BenchReport& report) {
        GridSceneOptions g = gridOptions(v, count);
        Scene scene = makeGridScene(g);
        float tq = qualityTime(v, g);
        std::map<Method, AovImage> images;
        std::vector<RunResult> rows;
        for (Method mm : o_.methods) {
            const MethodInfo& m = info(mm);
            RunResult res;
            std::fprintf(stderr, "[bench] %s %s %3u instances %-21s ", backend.c_str(), toString(v), count, m.id);
            auto start = Clock::now();
            try {
                MemoryStats before = ctx.memoryStats();
                checkRenderResources(ctx, scene, {makeDesc(m, o_, tq)});
                Renderer r(ctx, scene);
                double ctorSeconds = secondsSince(start);
                res = timeMethod(ctx, scene, m, v, r, before);
                res.setupSeconds = ctorSeconds;
                FrameDesc qd = makeDesc(m, o_, tq);
                images[mm] = r.render(qd);
                // Hybrid-A's regions are its traced boxes (Hybrid-B's pick bricks instead).
                if (m.scheme == HybridScheme::Selective && m.pipeline == PipelineKind::HybridA && usesBlendRegions(qd)) {
                    // Where this frame did SDF work: pixels whose primary ray crosses a region.
                    res.hasRegionPixels = true;
                    res.regionPixelShare = meldrt::regionPixelShare(images[mm], makeFrameConstants(scene, qd), r.lastRegions(),
                                                                      r.lastRegionCells());
                }
                std::fprintf(stderr, "frame %.2f ms (min %.2f, max %.2f), wall %.2f ms  [%.1f s: setup %.1f, warm-up %.1f]\n",
                             res.frameMs.avg, res.frameMs.min, res.frameMs.max, res.wallMs.avg, secondsSince(start),
                             res.setupSeconds, res.warmupSeconds);
            } catch (const NotImplementedError& e) {
                // The renderer refused what it does not build: reported missing, never faked.
                res = RunResult{};
                res.missing = true;
                res.missingReason = e.what();
                std::fprintf(stderr, "missing (%s)\n", e.what());
            } catch (const ResourceError& e) {
                // Over this machine's budget: reported as missing with the reason, and the
                // sweep goes on (a larger count must not take the whole report down).
                res = RunResult{};
                res.missing = true;
                res.missingReason = std::string("over budget: ") + e.message();
                std::fprintf(stderr, "missing (%s)\n", res.missingReason.c_str());
            }
            res.backend = backend;
            res.variant = v;
            res.count = count;
            res.method = mm;
            rows.push_back(res);
        }
        addQuality(ctx, scene, backend, v, count, tq, images, rows);
        for (RunResult& r : rows) report.results.push_back(r);
    }

    // References for the quality columns come from this run: the selected methods' own images
    // where available, else a reference-only renderer.
    const AovImage& reference(Context& ctx, const Scene& scene, Method m, float tq, std::map<Method, AovImage>& images) {
        auto it = images.find(m);
        if (it != images.end()) return it->second;
        Renderer r(ctx, scene);
        images[m] = r.render(makeDesc(info(m), o_, tq));
        return images[m];
    }

    void addQuality(Context& ctx, const Scene& scene, const std::string& backend, Variant v, uint32_t count, float tq,
                    std::map<Method, AovImage>& images, std::vector<RunResult>& rows) {
        if (images.empty()) return;
        const AovImage& tri = reference(ctx, scene, Method::Triangle, tq, images);
        const AovImage& sdf = reference(ctx, scene, Method::SdfOnly, tq, images);
        std::vector<uint8_t> mask = blendMask(tri, sdf, compositionLower(scene));
        std::string stem = backend + "_" + toString(v) + "_" + std::to_string(count);
        std::filesystem::create_directories(dir_ / "masks");
        std::filesystem::create_directories(dir_ / "images");
        writeMaskPng(dir_ / "masks" / ("blend_" + stem + ".png"), mask, tri.width, tri.height);
        for (auto& [m, img] : images) writePng(dir_ / "images" / (stem + "_" + info(m).id + ".png"), img);
        for (RunResult& r : rows) {
            auto it = images.find(r.method);
            if (r.missing || it == images.end()) continue;
            r.hasQuality = true;
            r.outside = compare(it->second, tri, mask, 0);
            r.inside = compare(it->second, sdf, mask, 1);
            if (r.method != Method::Triangle) {
                // Specks that neither composed surface has (for SDF-only, the triangles alone).
                std::vector<const AovImage*> baselines{&tri};
                if (r.method != Method::SdfOnly) baselines.push_back(&sdf);
                SpeckReport sp = findSpecks(it->second, baselines);
                r.hasSpecks = true;
                r.specks = sp.specks;
                r.speckSurfacePixels = sp.surfacePixels;
                if (sp.specks > 0)
                    writeSpeckPng(dir_ / "images" / (stem + "_" + info(r.method).id + "_specks.png"), it->second, sp);
            }
        }
        if (o_.exactReference) addExact(scene, stem, tq, mask, images, rows);
    }

    // The exact-distance reference, traced on the CPU for the blend mask's pixels only.
    void addExact(const Scene& scene, const std::string& stem, float tq, const std::vector<uint8_t>& mask,
                  const std::map<Method, AovImage>& images, std::vector<RunResult>& rows) {
        throwIfInterrupted();
        auto start = Clock::now();
        ExactBlendStats stats;
        const AovImage exact = renderExactBlend(scene, makeDesc(info(Method::SdfOnly), o_, tq), mask, &stats);
        std::fprintf(stderr, "[bench] %s exact-distance reference: %llu blend-region pixels in %.1f s (%llu unconverged)\n",
                     stem.c_str(), static_cast<unsigned long long>(stats.pixels), secondsSince(start),
                     static_cast<unsigned long long>(stats.unconverged));
        writePng(dir_ / "images" / (stem + "_exact_reference.png"), exact);
        for (RunResult& r : rows) {
            auto it = images.find(r.method);
            if (r.missing || it == images.end()) continue;
            r.hasExact = true;
            r.exact = compareExact(it->second, exact, mask);
        }
    }

    const BenchOptions& o_;
    std::filesystem::path dir_;
};

// Replaces `out` by `tmp` with renames only, so `out` is never half written.
void publish(const std::filesystem::path& tmp, const std::filesystem::path& out) {
    std::filesystem::path old = out;
    old += ".old-" + std::to_string(currentProcessId());
    bool had = std::filesystem::exists(out);
    if (had) std::filesystem::rename(out, old);
    std::filesystem::rename(tmp, out);
    if (had) std::filesystem::remove_all(old);
}

} // namespace
} // namespace bench

int runBenchCommand(int argc, char** argv) {
    using namespace bench;
    BenchOptions o = parseBenchOptions(argc, argv);
    if (o.help) {
        std::fputs(kBenchHelp, stdout);
        return 0;
    }
    if (!std::filesystem::is_regular_file(o.model))
        throw InputError(o.model.string(), "--model", "model file not found (pass --model PATH to scenes/assets/suzanne.glb)");

    std::filesystem::path out = std::filesystem::absolute(o.out).lexically_normal();
    if (out.filename().empty()) out = out.parent_path();
    std::filesystem::create_directories(out.parent_path());
    std::filesystem::path tmp = out;
    tmp += ".tmp-" + std::to_string(currentProcessId());
    std::filesystem::remove_all(tmp);
    std::filesystem::create_directories(tmp);
    // SIGINT/SIGTERM/SIGHUP only set a flag from here on: the sweep stops at the next frame and
    // the catch blocks below remove the temporary folder; the output folder is never touched.
    DeferredInterrupts deferInterrupts;

    if (o.coldStart) {
        auto started = std::chrono::steady_clock::now();
        try {
            std::vector<ColdStartRow> rows = runColdStart(o, tmp, "meldrt");
            std::vector<ColdStartRow> baseline = readColdStartCsv(o.coldStartBaseline);
            writeColdStartCsv(rows, tmp / "cold_start.csv");
            std::ofstream md(tmp / "REPORT.md");
            md << "# MeldRT cold start\n\nCommand: `" << o.commandLine << "`. Started " << utcNow() << ".\n\n"
               << coldStartMarkdown(rows, baseline, o.coldStartBaseline.filename().string());
            if (!md) throw Error("cannot write REPORT.md");
            md.close();
            publish(tmp, out);
        } catch (...) {
            std::error_code ec;
            std::filesystem::remove_all(tmp, ec);
            throw;
        }
        std::fprintf(stderr, "[bench] wrote %s (%.1f s)\n", out.string().c_str(),
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
        return 0;
    }

    BenchReport report;
    report.options = o;
    report.startedUtc = utcNow();
    report.loadAverageStart = loadAverage();
    report.hostCpu = hostCpu();
    auto start = std::chrono::steady_clock::now();
    try {
        Sweep sweep(o, tmp);
        std::vector<BackendKind> kinds;
        if (o.backend == "all") kinds = {BackendKind::RayTracing, BackendKind::Compute};
        else if (o.backend == "rt") kinds = {BackendKind::RayTracing};
        else if (o.backend == "compute") kinds = {BackendKind::Compute};
        else kinds = {BackendKind::Auto};
        for (BackendKind k : kinds) sweep.runBackend(k, report);
        report.totalSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        report.loadAverageEnd = loadAverage();
        writeReportFiles(report, tmp);
        publish(tmp, out);
    } catch (...) {
        std::error_code ec;
        std::filesystem::remove_all(tmp, ec);
        throw;
    }
    std::fprintf(stderr, "[bench] wrote %s (%.1f s)\n", out.string().c_str(), report.totalSeconds);
    return 0;
}

} // namespace meldrt
