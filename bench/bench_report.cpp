// The report folder's files: results.csv / results.json (one row per backend x variant x
// count x method, missing methods included), REPORT.md laid out like the thesis's appendix
// with its figures beside ours, and gnuplot plots like its Figures 16-22.
#include "bench.h"
#include "thesis_data.h"

#include "core/error.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace meldrt::bench {
namespace {

constexpr const char* kMissing = "missing";

double kb(uint64_t bytes) { return double(bytes) / 1000.0; } // the thesis's KB: 256^3 floats = 67100 KB

uint64_t mem(const RunResult& r, MemoryCategory c) { return r.memBytes[std::size_t(c)]; }

// The thesis's six memory columns, summed.
uint64_t thesisCategoriesBytes(const RunResult& r) {
    return mem(r, MemoryCategory::SdfInitial) + mem(r, MemoryCategory::SdfRecalculated) +
           mem(r, MemoryCategory::AccelStructures) + mem(r, MemoryCategory::ProximityBvh) +
           mem(r, MemoryCategory::VertexIndex) + mem(r, MemoryCategory::BrickData);
}

uint64_t allBytes(const RunResult& r) {
    uint64_t s = 0;
    for (uint64_t b : r.memBytes) s += b;
    return s;
}

uint64_t sdfDataBytes(const RunResult& r) {
    return mem(r, MemoryCategory::SdfInitial) + mem(r, MemoryCategory::SdfRecalculated) + mem(r, MemoryCategory::BrickData);
}

std::optional<thesis::ThesisMethod> thesisMethod(Method m) {
    switch (m) {
    case Method::SdfOnly: return thesis::ThesisMethod::SdfOnly;
    case Method::HybridA: return thesis::ThesisMethod::HybridA;
    case Method::HybridBFull: return thesis::ThesisMethod::HybridB; // the thesis updates every brick
    default: return std::nullopt;
    }
}

std::string fmt(double v, int prec = 2) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    if (std::isnan(v)) return "nan";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", prec, v);
    return buf;
}

// ", depth 5" or ", depth 4-5": the regions' octree depths (none: "").
std::string depthText(const RunResult& r) {
    if (r.regionDepthMax == 0) return "";
    return ", depth " + std::to_string(r.regionDepthMin) +
           (r.regionDepthMin == r.regionDepthMax ? "" : "-" + std::to_string(r.regionDepthMax));
}

class Results {
public:
    explicit Results(const BenchReport& r) : r_(r) {}
    const RunResult* find(const std::string& backend, Variant v, uint32_t count, Method m) const {
        for (const RunResult& x : r_.results)
            if (x.backend == backend && x.variant == v && x.count == count && x.method == m) return &x;
        return nullptr;
    }
    // Measured frame time of `m` over SDF-only's, same backend/variant/count.
    std::optional<double> ratioVsSdf(const RunResult& x) const {
        const RunResult* s = find(x.backend, x.variant, x.count, Method::SdfOnly);
        if (x.missing || !s || s->missing || s->frameMs.avg <= 0.0) return std::nullopt;
        return x.frameMs.avg / s->frameMs.avg;
    }
    // Memory comes from the animated variant where it ran (the same allocations either way).
    Variant memoryVariant() const {
        for (Variant v : r_.options.variants)
            if (v == Variant::Animated) return v;
        return r_.options.variants.front();
    }

private:
    const BenchReport& r_;
};

std::optional<double> thesisRatio(uint32_t count, Method m) {
    auto tm = thesisMethod(m);
    if (!tm) return std::nullopt;
    const thesis::FrameRow* a = thesis::findFrame(count, *tm);
    const thesis::FrameRow* s = thesis::findFrame(count, thesis::ThesisMethod::SdfOnly);
    if (!a || !s) return std::nullopt;
    return a->avgMs / s->avgMs;
}

std::string opt(const std::optional<double>& v, int prec = 3, const char* none = "n/a") {
    return v ? fmt(*v, prec) : none;
}

// ---- CSV ----

const char* kCsvHeader =
    "backend,variant,instances,method,status,width,height,warmup,frames,setup_s,warmup_s,gpu_timestamps,"
    "frame_ms_avg,frame_ms_min,frame_ms_max,frame_ms_median,fps,wall_ms_avg,wall_ms_min,wall_ms_max,"
    "tlas_build_gpu_ms,brick_update_gpu_ms,trace_gpu_ms,instance_bvh_cpu_ms,proximity_cpu_ms,"
    "bricks_updated_avg,bricks_total,"
    "mem_sdf_initial_kb,mem_sdf_recalculated_kb,mem_accel_structures_kb,mem_proximity_bvh_kb,"
    "mem_vertex_index_kb,mem_brick_data_kb,mem_images_kb,mem_other_kb,mem_thesis_categories_kb,mem_total_kb,"
    "outside_pixels,outside_mae,outside_psnr_db,outside_differing,inside_pixels,inside_mae,inside_psnr_db,"
    "inside_differing,ratio_vs_sdf_only,thesis_avg_ms,thesis_fps,thesis_ratio_vs_sdf_only,thesis_mem_total_kb,"
    "exact_pixels,exact_hit_mismatch,exact_other_surface,exact_z_mae,exact_normal_deg,exact_mae,exact_psnr_db,"
    "specks,speck_surface_pixels,bricks_slotted_avg,regions_avg,region_cpu_ms,region_pixel_share,region_depth_min,"
    "region_depth_max";

void writeCsv(const BenchReport& rep, const std::filesystem::path& file) {
    Results res(rep);
    std::ofstream f(file);
    f << kCsvHeader << "\n";
    const BenchOptions& o = rep.options;
    for (const RunResult& r : rep.results) {
        std::ostringstream row;
        row << r.backend << "," << toString(r.variant) << "," << r.count << "," << info(r.method).id << ","
            << (r.missing ? kMissing : "measured") << "," << o.width << "," << o.height << "," << o.warmup << ",";
        auto num = [&](const std::string& s) { row << (r.missing ? kMissing : s) << ","; };
        num(std::to_string(r.frames));
        num(fmt(r.setupSeconds, 3));
        num(fmt(r.warmupSeconds, 3));
        num(r.gpuTimestamps ? "1" : "0");
        for (double v : {r.frameMs.avg, r.frameMs.min, r.frameMs.max, r.frameMs.median, r.fps, r.wallMs.avg, r.wallMs.min, r.wallMs.max,
                         r.tlasGpuMs, r.brickUpdateGpuMs, r.traceGpuMs, r.instanceBvhCpuMs, r.proximityCpuMs})
            num(fmt(v, 4));
        num(fmt(r.bricksUpdatedAvg, 1));
        num(std::to_string(r.bricksTotal));
        for (std::size_t c = 0; c < std::size_t(MemoryCategory::Count); ++c) num(fmt(kb(r.memBytes[c]), 3));
        num(fmt(kb(thesisCategoriesBytes(r)), 3));
        num(fmt(kb(allBytes(r)), 3));
        for (const Quality* q : {&r.outside, &r.inside}) {
            bool have = !r.missing && r.hasQuality;
            row << (r.missing ? kMissing : have ? std::to_string(q->pixels) : "") << ",";
            for (double v : {q->mae, q->psnrDb, q->differing}) row << (r.missing ? kMissing : have ? fmt(v, 6) : "") << ",";
        }
        row << (r.missing ? kMissing : opt(res.ratioVsSdf(r), 4, "")) << ",";
        auto tm = thesisMethod(r.method);
        const thesis::FrameRow* tf = tm ? thesis::findFrame(r.count, *tm) : nullptr;
        const thesis::MemoryRow* tmem = tm ? thesis::findMemory(r.count, *tm) : nullptr;
        row << (tf ? fmt(tf->avgMs, 2) : "") << "," << (tf ? fmt(tf->fps, 2) : "") << ","
            << opt(thesisRatio(r.count, r.method), 4, "") << "," << (tmem ? fmt(thesis::total(*tmem), 3) : "");
        const ExactError& e = r.exact;
        const bool exact = !r.missing && r.hasExact;
        row << "," << (r.missing ? kMissing : exact ? std::to_string(e.pixels) : "");
        for (double v : {e.hitMismatch, e.otherSurface, e.zMae, e.normalDeg, e.color.mae, e.color.psnrDb})
            row << "," << (r.missing ? kMissing : exact ? fmt(v, 6) : "");
        const bool sp = !r.missing && r.hasSpecks;
        row << "," << (r.missing ? kMissing : sp ? std::to_string(r.specks) : "");
        row << "," << (r.missing ? kMissing : sp ? std::to_string(r.speckSurfacePixels) : "");
        for (double v : {r.bricksSlottedAvg, r.regionsAvg, r.regionCpuMs}) row << "," << (r.missing ? kMissing : fmt(v, 3));
        row << "," << (r.missing ? kMissing : r.hasRegionPixels ? fmt(r.regionPixelShare, 4) : "");
        for (uint32_t d : {r.regionDepthMin, r.regionDepthMax})
            row << "," << (r.missing ? kMissing : r.regionDepthMax > 0 ? std::to_string(d) : "");
        f << row.str() << "\n";
    }
    if (!f) throw Error("cannot write " + file.string());
}

// ---- JSON ----

nlohmann::json jnum(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void writeJson(const BenchReport& rep, const std::filesystem::path& file) {
    using nlohmann::json;
    Results res(rep);
    const BenchOptions& o = rep.options;
    json j;
    j["command"] = o.commandLine;
    j["started"] = rep.startedUtc;
    j["total_seconds"] = rep.totalSeconds;
    j["preset"] = o.preset;
    j["options"] = {{"counts", o.counts}, {"frames", o.frames}, {"warmup", o.warmup}, {"width", o.width},
                    {"height", o.height}, {"backend", o.backend}, {"time_step_s", o.timeStepS}};
    j["frame_time_definition"] = "sum of GPU pass times (TLAS build + brick update + trace, from timestamp queries; "
                                 "on rt the selective brick update includes the box pass and the brick BLAS builds) "
                                 "plus host instance-BVH and proximity-BVH builds and the blend-region search with its "
                                 "BLAS (rt); wall_ms is FrameStats::frameCpuMs";
    json devs = json::array();
    for (const DeviceLine& d : rep.devices)
        devs.push_back({{"backend", d.backend}, {"device", d.deviceName}, {"type", d.deviceType}, {"driver", d.driverName},
                        {"driver_info", d.driverInfo}});
    j["devices"] = devs;
    j["notes"] = rep.notes;
    j["load_average"] = {{"start", rep.loadAverageStart}, {"end", rep.loadAverageEnd}};
    j["host_cpu"] = rep.hostCpu;
    json rows = json::array();
    for (const RunResult& r : rep.results) {
        json x{{"backend", r.backend}, {"variant", toString(r.variant)}, {"instances", r.count},
               {"method", info(r.method).id}, {"status", r.missing ? kMissing : "measured"}};
        if (r.missing) {
            x["reason"] = r.missingReason;
            rows.push_back(x);
            continue;
        }
        x["frames"] = r.frames;
        x["setup_s"] = r.setupSeconds;
        x["warmup_s"] = r.warmupSeconds;
        x["gpu_timestamps"] = r.gpuTimestamps;
        x["frame_ms"] = {{"avg", r.frameMs.avg}, {"min", r.frameMs.min}, {"max", r.frameMs.max}, {"median", r.frameMs.median}};
        x["wall_ms"] = {{"avg", r.wallMs.avg}, {"min", r.wallMs.min}, {"max", r.wallMs.max}};
        x["fps"] = r.fps;
        x["passes_ms"] = {{"tlas_build_gpu", r.tlasGpuMs}, {"brick_update_gpu", r.brickUpdateGpuMs},
                          {"trace_gpu", r.traceGpuMs}, {"instance_bvh_cpu", r.instanceBvhCpuMs},
                          {"proximity_cpu", r.proximityCpuMs}};
        x["bricks"] = {{"updated_avg", r.bricksUpdatedAvg}, {"total", r.bricksTotal}, {"slotted_avg", r.bricksSlottedAvg}};
        x["blend_regions"] = {{"avg", r.regionsAvg}, {"cpu_ms", r.regionCpuMs}};
        if (r.hasRegionPixels) x["blend_regions"]["pixel_share"] = r.regionPixelShare;
        if (r.regionDepthMax > 0) x["blend_regions"]["depth"] = {{"min", r.regionDepthMin}, {"max", r.regionDepthMax}};
        json m;
        for (std::size_t c = 0; c < std::size_t(MemoryCategory::Count); ++c)
            m[toString(MemoryCategory(c))] = r.memBytes[c];
        x["memory_bytes"] = m;
        x["memory_thesis_categories_bytes"] = thesisCategoriesBytes(r);
        x["memory_total_bytes"] = allBytes(r);
        if (r.hasQuality) {
            auto q = [](const Quality& q) {
                return json{{"pixels", q.pixels}, {"mae", q.mae}, {"psnr_db", jnum(q.psnrDb)}, {"differing", q.differing}};
            };
            x["quality"] = {{"outside_vs_triangle", q(r.outside)}, {"inside_vs_sdf_only", q(r.inside)}};
            if (r.hasExact)
                x["quality"]["inside_vs_exact_distances"] = {
                    {"pixels", r.exact.pixels},           {"same_surface", r.exact.sameSurface},
                    {"hit_mismatch", r.exact.hitMismatch}, {"other_surface", r.exact.otherSurface},
                    {"z_mae", r.exact.zMae},               {"normal_deg", r.exact.normalDeg},
                    {"color", q(r.exact.color)}};
            if (r.hasSpecks) x["quality"]["specks"] = {{"count", r.specks}, {"surface_pixels", r.speckSurfacePixels}};
        }
        if (auto v = res.ratioVsSdf(r)) x["ratio_vs_sdf_only"] = *v;
        rows.push_back(x);
    }
    j["results"] = rows;
    json th = json::array();
    for (const thesis::FrameRow& t : thesis::kFrameTimes)
        th.push_back({{"instances", t.count}, {"method", t.method == thesis::ThesisMethod::SdfOnly ? "sdf-only"
                                                        : t.method == thesis::ThesisMethod::HybridA ? "hybrid-a" : "hybrid-b"},
                      {"avg_ms", t.avgMs}, {"min_ms", t.minMs}, {"max_ms", t.maxMs}, {"fps", t.fps}});
    j["thesis_frame_times"] = th;
    std::ofstream f(file);
    f << j.dump(2) << "\n";
    if (!f) throw Error("cannot write " + file.string());
}

// ---- targets ----

struct TargetLine {
    std::string backend, text, verdict;
};

std::vector<TargetLine> evaluateTargets(const BenchReport& rep) {
    Results res(rep);
    std::vector<TargetLine> out;
    auto hasVariant = [&](Variant v) {
        return std::find(rep.options.variants.begin(), rep.options.variants.end(), v) != rep.options.variants.end();
    };
    for (const DeviceLine& d : rep.devices) {
        auto ratioTarget = [&](const std::string& text, Variant v, uint32_t count, Method num, Method den, double limit) {
            TargetLine t{d.backend, text, ""};
            const RunResult* a = res.find(d.backend, v, count, num);
            const RunResult* b = res.find(d.backend, v, count, den);
            bool bMissing = num == Method::HybridB || num == Method::HybridBFull || num == Method::HybridBIncremental;
            if (!hasVariant(v)) t.verdict = std::string("not measurable: ") + toString(v) + " variant not run";
            else if (!a || !b) t.verdict = "not measurable: " + std::to_string(count) + " instances or a method not in this sweep";
            else if (a->missing || b->missing)
                t.verdict = std::string("not measurable: ") + (bMissing && a->missing ? "Hybrid-B missing" : "a method is missing");
            else {
                double ratio = a->frameMs.avg / b->frameMs.avg;
                double margin = (limit - ratio) / limit * 100.0;
                t.verdict = std::string(ratio <= limit ? "PASS" : "MISS") + " (measured " + fmt(ratio, 3) + " vs limit " +
                            fmt(limit, 2) + ", margin " + fmt(margin, 1) + " %: " + fmt(a->frameMs.avg, 2) + " ms / " +
                            fmt(b->frameMs.avg, 2) + " ms)";
            }
            out.push_back(t);
        };
        for (Method hb : {Method::HybridB, Method::HybridBFull, Method::HybridBIncremental}) {
            std::string n = info(hb).label;
            ratioTarget(n + " frame time <= 0.35 x SDF-only at 16 instances, animated", Variant::Animated, 16, hb,
                        Method::SdfOnly, 0.35);
            ratioTarget(n + " frame time <= 0.45 x SDF-only at 64 instances, animated", Variant::Animated, 64, hb,
                        Method::SdfOnly, 0.45);
        }
        ratioTarget("Hybrid-A frame time <= 0.45 x SDF-only at 16 instances, animated", Variant::Animated, 16,
                    Method::HybridA, Method::SdfOnly, 0.45);
        ratioTarget("Hybrid-A frame time <= 0.50 x SDF-only at 64 instances, animated", Variant::Animated, 64,
                    Method::HybridA, Method::SdfOnly, 0.50);
        ratioTarget("Hybrid-A frame time <= 2.5 x triangle-only at 64 instances, static", Variant::Static, 64,
                    Method::HybridA, Method::Triangle, 2.5);
        ratioTarget("Hybrid-B frame time <= 1.5 x triangle-only at 64 instances, static", Variant::Static, 64,
                    Method::HybridB, Method::Triangle, 1.5);
        for (Method hb : {Method::HybridB, Method::HybridBFull, Method::HybridBIncremental}) {
            TargetLine t{d.backend, std::string(info(hb).label) +
                                        " SDF data (initial + recalculated + brick buffers) <= 1/10 of SDF-only's at 64 instances", ""};
            Variant v = res.memoryVariant();
            const RunResult* a = res.find(d.backend, v, 64, hb);
            const RunResult* b = res.find(d.backend, v, 64, Method::SdfOnly);
            if (!a || !b) t.verdict = "not measurable: 64 instances or a method not in this sweep";
            else if (a->missing) t.verdict = "not measurable: Hybrid-B missing";
            else if (b->missing || sdfDataBytes(*b) == 0) t.verdict = "not measurable: SDF-only missing";
            else {
                double ratio = double(sdfDataBytes(*a)) / double(sdfDataBytes(*b));
                double limit = 1.0 / 10.0;
                // As a fraction when below SDF-only's, as a multiple when above.
                std::string measured = ratio < 1.0 ? "1/" + fmt(1.0 / ratio, 1) : fmt(ratio, 2) + "x";
                t.verdict = std::string(ratio <= limit ? "PASS" : "MISS") + " (measured " + measured + " = " + fmt(ratio, 4) +
                            " vs limit " + fmt(limit, 2) + ", margin " + fmt((limit - ratio) / limit * 100.0, 1) +
                            " %: " + fmt(kb(sdfDataBytes(*a)), 1) + " KB / " + fmt(kb(sdfDataBytes(*b)), 1) + " KB)";
            }
            out.push_back(t);
        }
    }
    return out;
}

// ---- plots ----

std::string gnuplotPath() {
    // Found on PATH by the shell; the report says so when it is missing instead of failing.
    return std::system("command -v gnuplot >/dev/null 2>&1") == 0 ? "gnuplot" : "";
}

struct PlotSet {
    std::vector<std::string> files; // PNGs made
    std::string problem;            // why plots are missing, if they are
};

PlotSet writePlots(const BenchReport& rep, const std::filesystem::path& dir) {
    PlotSet ps;
    Results res(rep);
    const BenchOptions& o = rep.options;
    std::string gp = gnuplotPath();
    if (gp.empty()) {
        ps.problem = "gnuplot not found on PATH (scripts/setup.sh installs gnuplot-nox): no plots were made";
        return ps;
    }
    std::filesystem::create_directories(dir / "plots");
    std::ostringstream script;
    script << "set terminal pngcairo size 900,560 noenhanced\nset grid\nset key outside right\n"
           << "set datafile missing 'NaN'\nset logscale x 2\nset xlabel 'instances'\n";
    std::vector<std::string> missingLabels;
    for (const MethodInfo& m : allMethods()) {
        bool any = false, allMissing = true;
        for (const RunResult& r : rep.results)
            if (r.method == m.method) any = true, allMissing &= r.missing;
        if (any && allMissing) missingLabels.push_back(m.label);
    }
    std::string missingNote;
    for (const std::string& l : missingLabels) missingNote += (missingNote.empty() ? "" : ", ") + l;
    // On a second title line: gnuplot expands \n in double-quoted strings.
    if (!missingNote.empty()) missingNote = "\\nmissing (not built, or over budget): " + missingNote;

    auto present = [&](const std::string& backend, Variant v, Method m) {
        for (uint32_t c : o.counts) {
            const RunResult* r = res.find(backend, v, c, m);
            if (r && !r->missing) return true;
        }
        return false;
    };
    for (const DeviceLine& d : rep.devices) {
        for (Variant v : o.variants) {
            std::string stem = d.backend + "_" + toString(v);
            std::string dat = "plots/frames_" + stem + ".dat";
            std::ofstream f(dir / dat);
            // Columns: count, then per method (table order) frame ms, FPS, % improvement over
            // SDF-only; then the thesis's % improvement of Hybrid-A and Hybrid-B.
            f << "# instances";
            for (const MethodInfo& m : allMethods()) f << " " << m.id << "_ms " << m.id << "_fps " << m.id << "_impr";
            f << " thesis_hybrid_a_impr thesis_hybrid_b_impr\n";
            for (uint32_t c : o.counts) {
                f << c;
                for (const MethodInfo& m : allMethods()) {
                    const RunResult* r = res.find(d.backend, v, c, m.method);
                    if (!r || r->missing) {
                        f << " NaN NaN NaN";
                        continue;
                    }
                    auto ratio = res.ratioVsSdf(*r);
                    f << " " << r->frameMs.avg << " " << r->fps << " " << (ratio ? fmt((1.0 - *ratio) * 100.0, 3) : "NaN");
                }
                for (Method m : {Method::HybridA, Method::HybridBFull}) {
                    auto t = thesisRatio(c, m);
                    f << " " << (t ? fmt((1.0 - *t) * 100.0, 3) : "NaN");
                }
                f << "\n";
            }
            auto plotLines = [&](int offset, bool skipSdfAndTri) {
                std::string s = "plot ";
                bool first = true;
                for (size_t i = 0; i < allMethods().size(); ++i) {
                    const MethodInfo& m = allMethods()[i];
                    if (!present(d.backend, v, m.method)) continue;
                    if (skipSdfAndTri && (m.method == Method::SdfOnly)) continue;
                    s += std::string(first ? "" : ", ") + "'" + dat + "' using 1:" + std::to_string(2 + 3 * i + offset) +
                         " with linespoints lw 2 title '" + m.label + "'";
                    first = false;
                }
                return first ? std::string() : s;
            };
            std::string title = d.backend + ", " + toString(v) + missingNote;
            std::string p16 = plotLines(0, false), p17 = plotLines(1, false), p18 = plotLines(2, true);
            if (!p16.empty()) {
                script << "set output 'plots/fig16_frame_time_" << stem << ".png'\nset ylabel 'frame time (ms)'\n"
                       << "set title \"Frame time vs instances (" << title << ")\"\n" << p16 << "\n";
                script << "set output 'plots/fig17_fps_" << stem << ".png'\nset ylabel 'FPS'\n"
                       << "set title \"FPS vs instances (" << title << ")\"\n" << p17 << "\n";
                ps.files.push_back("plots/fig16_frame_time_" + stem + ".png");
                ps.files.push_back("plots/fig17_fps_" + stem + ".png");
            }
            // Improvement over SDF-only, ours beside the thesis's (device-independent ratios).
            std::string thesisLines = "'" + dat + "' using 1:" + std::to_string(2 + 3 * int(allMethods().size())) +
                                      " with linespoints dt 2 lw 2 title 'thesis Hybrid-A', '" + dat + "' using 1:" +
                                      std::to_string(3 + 3 * int(allMethods().size())) +
                                      " with linespoints dt 2 lw 2 title 'thesis Hybrid-B'";
            script << "set output 'plots/fig18_improvement_" << stem << ".png'\nset ylabel '% frame time below SDF-only'\n"
                   << "set title \"Improvement over SDF-only (" << title << ")\"\n"
                   << (p18.empty() ? "plot " + thesisLines : p18 + ", " + thesisLines) << "\n";
            ps.files.push_back("plots/fig18_improvement_" + stem + ".png");
        }
        // Memory (thesis categories) totals and the breakdown at the largest count.
        Variant mv = res.memoryVariant();
        std::string mdat = "plots/memory_" + d.backend + ".dat";
        std::ofstream f(dir / mdat);
        f << "# instances";
        for (const MethodInfo& m : allMethods()) f << " " << m.id << "_kb";
        f << " thesis_sdf_only_kb thesis_hybrid_a_kb thesis_hybrid_b_kb\n";
        for (uint32_t c : o.counts) {
            f << c;
            for (const MethodInfo& m : allMethods()) {
                const RunResult* r = res.find(d.backend, mv, c, m.method);
                f << " " << ((!r || r->missing) ? std::string("NaN") : fmt(kb(thesisCategoriesBytes(*r)), 3));
            }
            for (auto tm : {thesis::ThesisMethod::SdfOnly, thesis::ThesisMethod::HybridA, thesis::ThesisMethod::HybridB}) {
                const thesis::MemoryRow* t = thesis::findMemory(c, tm);
                f << " " << (t ? fmt(thesis::total(*t), 3) : "NaN");
            }
            f << "\n";
        }
        auto isHybrid = [](Method m) { return m != Method::Triangle && m != Method::SdfOnly; };
        // Figure 19: every method (log axis); Figure 20: the hybrids alone (linear), as the thesis
        // separates them because SDF-only dwarfs them.
        auto memoryPlot = [&](bool hybridsOnly) {
            std::string s = "plot ";
            bool first = true;
            for (size_t i = 0; i < allMethods().size(); ++i) {
                if (!present(d.backend, mv, allMethods()[i].method)) continue;
                if (hybridsOnly && !isHybrid(allMethods()[i].method)) continue;
                s += std::string(first ? "" : ", ") + "'" + mdat + "' using 1:" + std::to_string(2 + i) +
                     " with linespoints lw 2 title '" + allMethods()[i].label + "'";
                first = false;
            }
            const char* tl[] = {"thesis SDF-only", "thesis Hybrid-A", "thesis Hybrid-B"};
            for (int k = hybridsOnly ? 1 : 0; k < 3; ++k) {
                s += std::string(first ? "" : ", ") + "'" + mdat + "' using 1:" +
                     std::to_string(2 + int(allMethods().size()) + k) + " with linespoints dt 2 title '" + tl[k] + "'";
                first = false;
            }
            return s;
        };
        script << "set output 'plots/fig19_memory_total_" << d.backend << ".png'\nset logscale y 10\n"
               << "set ylabel 'KB (thesis categories)'\nset title \"Total memory (" << d.backend << missingNote << ")\"\n"
               << memoryPlot(false) << "\nunset logscale y\n";
        ps.files.push_back("plots/fig19_memory_total_" + d.backend + ".png");
        script << "set output 'plots/fig20_memory_total_hybrids_" << d.backend << ".png'\n"
               << "set ylabel 'KB (thesis categories)'\nset title \"Total memory, hybrid pipelines (" << d.backend
               << missingNote << ")\"\n" << memoryPlot(true) << "\n";
        ps.files.push_back("plots/fig20_memory_total_hybrids_" + d.backend + ".png");

        uint32_t top = o.counts.back();
        std::string bdat = "plots/memory_breakdown_" + d.backend + ".dat";
        std::ofstream b(dir / bdat);
        b << "category";
        std::vector<const RunResult*> cols;
        for (const MethodInfo& m : allMethods()) {
            const RunResult* r = res.find(d.backend, mv, top, m.method);
            if (r && !r->missing) {
                cols.push_back(r);
                b << " \"" << m.label << "\"";
            }
        }
        b << "\n";
        const char* catNames[] = {"SDF_initial", "SDF_recalculated", "BLAS/TLAS", "Proximity_BVH", "Vertex/Index", "Brick_data"};
        MemoryCategory cats[] = {MemoryCategory::SdfInitial, MemoryCategory::SdfRecalculated, MemoryCategory::AccelStructures,
                                 MemoryCategory::ProximityBvh, MemoryCategory::VertexIndex, MemoryCategory::BrickData};
        for (int k = 0; k < 6; ++k) {
            b << catNames[k];
            // Log axis: an empty category is drawn at 0.001 KB (i.e. not visible), never as data.
            for (const RunResult* r : cols) b << " " << std::max(0.001, kb(mem(*r, cats[k])));
            b << "\n";
        }
        if (!cols.empty()) {
            script << "set output 'plots/fig21_memory_breakdown_" << d.backend << ".png'\nunset logscale x\n"
                   << "set logscale y 10\nset yrange [0.1:*]\nset style data histograms\nset style histogram clustered\n"
                   << "set style fill solid 0.8\nset xlabel 'category'\nset ylabel 'KB'\nset xtics rotate by -20\n"
                   << "set title \"Memory by category at " << top << " instances (" << d.backend << missingNote << ")\"\nplot ";
            for (size_t i = 0; i < cols.size(); ++i)
                script << (i ? ", " : "") << "'" << bdat << "' using " << (2 + i) << (i == 0 ? ":xtic(1)" : "")
                       << " title columnheader";
            script << "\n";
            ps.files.push_back("plots/fig21_memory_breakdown_" + d.backend + ".png");
            // Figure 22: the hybrids' breakdown alone.
            std::string p22;
            for (size_t i = 0; i < cols.size(); ++i)
                if (isHybrid(cols[i]->method))
                    p22 += std::string(p22.empty() ? "" : ", ") + "'" + bdat + "' using " + std::to_string(2 + i) +
                           (p22.empty() ? ":xtic(1)" : "") + " title columnheader";
            if (!p22.empty()) {
                script << "set output 'plots/fig22_memory_breakdown_hybrids_" << d.backend << ".png'\n"
                       << "set title \"Memory by category at " << top << " instances, hybrid pipelines (" << d.backend
                       << missingNote << ")\"\nplot " << p22 << "\n";
                ps.files.push_back("plots/fig22_memory_breakdown_hybrids_" + d.backend + ".png");
            }
            script << "unset logscale y\nset yrange [*:*]\nunset style\nset xtics norotate\nset xlabel 'instances'\n"
                   << "set logscale x 2\n";
        }
    }
    {
        std::ofstream g(dir / "plots/plots.gp");
        g << script.str();
    }
    std::string cmd = "cd '" + dir.string() + "' && " + gp + " plots/plots.gp > plots/gnuplot.log 2>&1";
    if (std::system(cmd.c_str()) != 0) ps.problem = "gnuplot failed (see plots/gnuplot.log); some plots may be missing";
    std::vector<std::string> made;
    for (const std::string& p : ps.files)
        if (std::filesystem::exists(dir / p)) made.push_back(p);
    ps.files = made;
    return ps;
}

// ---- REPORT.md ----

// Each method inside the blend mask against the exact-distance reference; nothing when the
// run skipped it (--no-exact-reference).
void writeExactTable(std::ostream& md, const Results& res, const BenchOptions& o, const std::string& backend, Variant v) {
    if (!o.exactReference) return;
    md << "### Blend region against exact distances (" << backend << ", " << toString(v) << ")\n\n"
       << "Reference: the blended field of exact mesh distances (closest points on each instance's triangle BVH, "
          "signed by the generalized winding number; no grid), sphere traced on the CPU for the blend mask's pixels "
          "(frame/exact_blend.h; images/<backend>_<variant>_<count>_exact_reference.png). Hit mismatch: pixels where "
          "exactly one of method and reference hits. Other surface: both hit, more than 2 coarse voxels (1/32) apart, "
          "i.e. one sees a bridge or thin part the other does not. Z: mean |Z - Z_ref| (world units; a coarse 64^3 "
          "voxel is 1/64 at the monkeys' scale 1) and normal: mean angle, over the remaining pixels, where both see "
          "the same surface. Colour as above, over the whole blend mask.\n\n"
       << "| Instance Count | Method | Blend px | Hit mismatch | Other surface | Z MAE | Normal (deg) | Colour MAE | PSNR |\n"
          "|---|---|---|---|---|---|---|---|---|\n";
    for (uint32_t c : o.counts)
        for (Method m : o.methods) {
            const RunResult* r = res.find(backend, v, c, m);
            if (!r) continue;
            md << "| " << c << " | " << info(m).label << " | ";
            if (r->missing || !r->hasExact) {
                for (int k = 0; k < 7; ++k) md << (r->missing ? "missing" : "n/a") << " | ";
                md << "\n";
                continue;
            }
            const ExactError& e = r->exact;
            md << e.pixels << " | " << fmt(e.hitMismatch * 100.0, 2) << " % | " << fmt(e.otherSurface * 100.0, 2)
               << " % | " << fmt(e.zMae, 5) << " | "
               << fmt(e.normalDeg, 2) << " | " << fmt(e.color.mae, 5) << " | " << fmt(e.color.psnrDb, 1) << " |\n";
        }
    md << "\n";
}

void writeMarkdown(const BenchReport& rep, const PlotSet& plots, const std::filesystem::path& file) {
    Results res(rep);
    const BenchOptions& o = rep.options;
    std::ostringstream md;
    md << "# MeldRT benchmark report\n\n";
    md << "Command: `" << o.commandLine << "` (preset " << o.preset << ")  \n";
    md << "Started: " << rep.startedUtc << "; total run time " << fmt(rep.totalSeconds, 1) << " s  \n";
    for (const DeviceLine& d : rep.devices)
        md << "Device (backend " << d.backend << "): " << d.deviceName << " (" << d.deviceType << "), driver "
           << d.driverName << " (" << d.driverInfo << ")  \n";
    if (!rep.hostCpu.empty())
        md << "Host CPU: " << rep.hostCpu
           << " (a CPU device such as lavapipe runs on it; its ratios change from one CPU to another)  \n";
    if (!rep.loadAverageStart.empty())
        md << "Host load average (1, 5, 15 min) at start: " << rep.loadAverageStart << "; at end: " << rep.loadAverageEnd
           << " (lavapipe runs on the CPU: other processes' load inflates and scatters the times)  \n";
    md << "\nAbsolute times hold only for the device above; the thesis measured an NVIDIA GeForce RTX 5080 "
          "Laptop GPU. Compare the ratios (method / SDF-only, same run), not the milliseconds.\n\n";
    md << "Settings: " << o.width << "x" << o.height << ", " << o.warmup << " warm-up + " << o.frames
       << " measured frames per method and count, animated frames " << fmt(o.timeStepS * 1000.0, 2)
       << " ms apart; counts";
    for (uint32_t c : o.counts) md << " " << c;
    md << ". Scene: the grid scene (engine/scene/grid_scene.h): hybrid Suzanne (64^3 coarse SDF, 256^3 for "
          "SDF-only), blend radius 0.18, neighbours 0.09 apart at rest, triangle floor; animated: neighbouring "
          "columns oscillate in opposite phase (amplitude 0.063, period 2 s).\n\n";
    md << "**Frame time** = GPU TLAS build + GPU brick update (on rt with the selective scheme including the box pass "
          "and the brick BLAS builds) + GPU trace (timestamp queries) + host instance-BVH build + host proximity-BVH "
          "build + host blend-region search and its BLAS (rt), per frame. **Wall** = FrameStats::frameCpuMs (whole renderFrame: "
          "host preparation, uploads, submissions and waits; readback excluded). FPS = 1000 / average frame time. "
          "Improvement = 1 - method / SDF-only.\n\n";
    for (const std::string& n : rep.notes) md << "Note: " << n << "\n\n";

    md << "## Targets\n\nRatios of average frame times measured side by side in this run. On a shared CPU "
          "(lavapipe) they scatter from run to run; the min/median columns below show how much.\n\n"
          "| backend | target | result |\n|---|---|---|\n";
    for (const TargetLine& t : evaluateTargets(rep)) md << "| " << t.backend << " | " << t.text << " | " << t.verdict << " |\n";
    md << "\n";

    for (const DeviceLine& d : rep.devices) {
        for (Variant v : o.variants) {
            md << "## Frame Times (" << d.backend << ", " << toString(v) << ")\n\n";
            md << "| Instance Count | Method | Avg. ms | Min ms | Max ms | FPS | Median ms | Wall avg ms | / SDF-only | "
                  "Thesis Avg. ms | Thesis FPS | Thesis / SDF-only |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
            for (uint32_t c : o.counts)
                for (Method m : o.methods) {
                    const RunResult* r = res.find(d.backend, v, c, m);
                    if (!r) continue;
                    auto tm = thesisMethod(m);
                    const thesis::FrameRow* tf = tm ? thesis::findFrame(c, *tm) : nullptr;
                    std::string th = (tf ? fmt(tf->avgMs, 2) : "n/a") + " | " + (tf ? fmt(tf->fps, 2) : "n/a") + " | " +
                                     opt(thesisRatio(c, m));
                    md << "| " << c << " | " << info(m).label << " | ";
                    if (r->missing) md << "missing | missing | missing | missing | missing | missing | missing | ";
                    else
                        md << fmt(r->frameMs.avg) << " | " << fmt(r->frameMs.min) << " | " << fmt(r->frameMs.max) << " | "
                           << fmt(r->fps, 1) << " | " << fmt(r->frameMs.median) << " | " << fmt(r->wallMs.avg) << " | "
                           << opt(res.ratioVsSdf(*r)) << " | ";
                    md << th << " |\n";
                }
            md << "\n### Per-pass breakdown (" << d.backend << ", " << toString(v) << "), average ms per frame\n\n";
            md << "| Instance Count | Method | TLAS build (GPU) | Brick update (GPU) | Trace (GPU) | Instance BVH (CPU) | "
                  "Proximity BVH (CPU) | Blend regions: count, search + BLAS (CPU), octree depth, pixels crossing one | Bricks updated / slotted / total "
                  "|\n|---|---|---|---|---|---|---|---|---|\n";
            for (uint32_t c : o.counts)
                for (Method m : o.methods) {
                    const RunResult* r = res.find(d.backend, v, c, m);
                    if (!r) continue;
                    md << "| " << c << " | " << info(m).label << " | ";
                    if (r->missing) md << "missing | missing | missing | missing | missing | missing | missing |\n";
                    else {
                        bool hb = m == Method::HybridB || m == Method::HybridBFull || m == Method::HybridBIncremental;
                        bool selective = info(m).scheme == HybridScheme::Selective &&
                                         (info(m).pipeline == PipelineKind::HybridA || info(m).pipeline == PipelineKind::HybridB);
                        md << fmt(r->tlasGpuMs, 3) << " | " << fmt(r->brickUpdateGpuMs, 3) << " | " << fmt(r->traceGpuMs, 3)
                           << " | " << fmt(r->instanceBvhCpuMs, 3) << " | " << fmt(r->proximityCpuMs, 3) << " | "
                           // Hybrid-B region-tests bricks (slotted in the last column): no region boxes.
                           << (!selective ? "-"
                               : hb       ? "bricks, " + fmt(r->regionCpuMs, 2) + " ms"
                                          : fmt(r->regionsAvg, 1) + ", " + fmt(r->regionCpuMs, 2) + " ms" +
                                                depthText(*r) +
                                                (r->hasRegionPixels ? ", " + fmt(100.0 * r->regionPixelShare, 1) + " % of pixels" : ""))
                           << " | "
                           << (hb ? fmt(r->bricksUpdatedAvg, 1) + " / " + fmt(r->bricksSlottedAvg, 1) + " / " +
                                        std::to_string(r->bricksTotal)
                                  : "-")
                           << " |\n";
                    }
                }
            md << "\n";
        }
        Variant mv = res.memoryVariant();
        md << "## Memory Consumption (" << d.backend << ", KB = 1000 bytes, live allocations after the measured frames, "
           << toString(mv) << " variant)\n\n";
        md << "Our categories map onto the thesis's columns: SdfInitial = SDF Textures (Initial: dense grids; 256^3 for "
              "SDF-only, 64^3 for the hybrids), SdfRecalculated = SDF Textures (Recalculated: Hybrid-B's per-instance "
              "brick values: slot headers and the brick pool of stored texel blocks), AccelStructures = BLAS/TLAS (plus scratch and instance buffers, and on the compute backend "
              "our own BVH nodes), ProximityBvh = Proximity BVH (nodes, indices, padded bounds), VertexIndex = "
              "Vertex/Index Buffers (positions, normals, triangles), BrickData = Brick Data Buffers. Images (the AOV "
              "output buffer) and Other (instance entries, object/mesh tables) have no thesis column and are not in "
              "the Total. Unlike the thesis's SDF-only, ours keeps the mesh buffers (and on rt the triangle BLASes) "
              "resident in every pipeline, since the floor and the triangle-only pipeline need them.\n\n";
        md << "| Instance Count | Method | SDF Textures (Initial) | SDF Textures (Recalculated) | BLAS/TLAS | Proximity "
              "BVH | Vertex/Index Buffers | Brick Data Buffers | Total | Thesis total | Images | Other |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        for (uint32_t c : o.counts)
            for (Method m : o.methods) {
                const RunResult* r = res.find(d.backend, mv, c, m);
                if (!r) continue;
                auto tm = thesisMethod(m);
                const thesis::MemoryRow* t = tm ? thesis::findMemory(c, *tm) : nullptr;
                md << "| " << c << " | " << info(m).label << " | ";
                if (r->missing) md << "missing | missing | missing | missing | missing | missing | missing | ";
                else {
                    for (MemoryCategory k : {MemoryCategory::SdfInitial, MemoryCategory::SdfRecalculated,
                                             MemoryCategory::AccelStructures, MemoryCategory::ProximityBvh,
                                             MemoryCategory::VertexIndex, MemoryCategory::BrickData})
                        md << fmt(kb(mem(*r, k)), 3) << " | ";
                    md << fmt(kb(thesisCategoriesBytes(*r)), 1) << " | ";
                }
                md << (t ? fmt(thesis::total(*t), 1) : "n/a") << " | ";
                if (r->missing) md << "missing | missing |\n";
                else md << fmt(kb(mem(*r, MemoryCategory::Images)), 1) << " | " << fmt(kb(mem(*r, MemoryCategory::Other)), 1) << " |\n";
            }
        md << "\n";
        for (Variant v : o.variants) {
            md << "## Quality (" << d.backend << ", " << toString(v) << ")\n\n";
            md << "Composite colour (linear, clamped to [0,1], R/G/B) of each method at t = "
               << (v == Variant::Animated ? "0.5 s (closest approach)" : "0 s")
               << " against references rendered in this run: the triangle-only image outside blend masks, the "
                  "SDF-only 256^3 image inside. Blend region = pixels where those two references disagree on hit/miss "
                  "or their depths differ by more than the composition's lower threshold (0.6 coarse voxels): where "
                  "blending moved the visible surface. Masks: masks/blend_<backend>_<variant>_<count>.png (white = "
                  "blend mask); images: images/. Differing = any channel off by more than 1/255. PSNR in dB, peak 1. "
                  "Specks: isolated dark dots of 1-3 pixels on continuous surfaces (neighbours' Z within 1 %, normals "
                  "within 20 degrees) that neither the triangle-only nor the SDF-only frame has (io/image_checks.h; "
                  "images/<stem>_<method>_specks.png marks them), of the continuous-surface pixels judged.\n\n";
            md << "| Instance Count | Method | Outside px | MAE vs triangle | PSNR | Differing | Inside px | MAE vs SDF-only "
                  "256^3 | PSNR | Differing | Specks |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
            for (uint32_t c : o.counts)
                for (Method m : o.methods) {
                    const RunResult* r = res.find(d.backend, v, c, m);
                    if (!r) continue;
                    md << "| " << c << " | " << info(m).label << " | ";
                    if (r->missing || !r->hasQuality) {
                        const char* s = r->missing ? "missing" : "n/a";
                        for (int k = 0; k < 9; ++k) md << s << " | ";
                        md << "\n";
                        continue;
                    }
                    for (const Quality* q : {&r->outside, &r->inside})
                        md << q->pixels << " | " << fmt(q->mae, 5) << " | " << fmt(q->psnrDb, 1) << " | "
                           << fmt(q->differing * 100.0, 2) << " % | ";
                    if (r->hasSpecks) md << r->specks << " of " << r->speckSurfacePixels << " |";
                    else md << "n/a (the baseline) |";
                    md << "\n";
                }
            md << "\n";
            writeExactTable(md, res, o, d.backend, v);
        }
    }
    md << "## Plots\n\n";
    if (!plots.problem.empty()) md << "**" << plots.problem << "**\n\n";
    for (const std::string& p : plots.files) md << "![" << p << "](" << p << ")\n\n";

    md << "## The thesis's figures (appendix 8.1, RTX 5080 Laptop GPU)\n\n";
    md << "| Instance Count | Method | Avg. ms | Min ms | Max ms | FPS |\n|---|---|---|---|---|---|\n";
    const char* names[] = {"SDF-Only", "Hybrid-A", "Hybrid-B"};
    for (const thesis::FrameRow& t : thesis::kFrameTimes)
        md << "| " << t.count << " | " << names[int(t.method)] << " | " << fmt(t.avgMs) << " | " << fmt(t.minMs) << " | "
           << fmt(t.maxMs) << " | " << fmt(t.fps) << " |\n";
    md << "\n| Instance Count | Method | SDF Textures (Initial) | SDF Textures (Recalculated) | BLAS/TLAS | Proximity BVH "
          "| Vertex/Index Buffers | Brick Data Buffers |\n|---|---|---|---|---|---|---|---|\n";
    for (const thesis::MemoryRow& t : thesis::kMemory)
        md << "| " << t.count << " | " << names[int(t.method)] << " | " << fmt(t.sdfInitial, 0) << " | "
           << fmt(t.sdfRecalculated, 1) << " | " << fmt(t.blasTlas) << " | " << fmt(t.proximityBvh, 3) << " | "
           << fmt(t.vertexIndex, 0) << " | " << fmt(t.brickData, 3) << " |\n";
    md << "\nThe thesis's text quotes 60.9 % (Hybrid-B) and 28.8 % (Hybrid-A) improvement at 16 instances; its "
          "table gives 1 - 1.39/3.16 = 56.0 % and 1 - 2.62/3.16 = 17.1 %. The ratios above use the table.\n";
    std::ofstream f(file);
    f << md.str();
    if (!f) throw Error("cannot write " + file.string());
}

} // namespace

void writeReportFiles(const BenchReport& report, const std::filesystem::path& dir) {
    writeCsv(report, dir / "results.csv");
    writeJson(report, dir / "results.json");
    PlotSet plots = writePlots(report, dir);
    if (!plots.problem.empty()) std::fprintf(stderr, "[bench] %s\n", plots.problem.c_str());
    writeMarkdown(report, plots, dir / "REPORT.md");
}

} // namespace meldrt::bench
