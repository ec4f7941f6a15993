// meldrt command line: `info` reports the Vulkan device, `render` writes EXR (+ PNG) images.
// Exit codes: 0 success, 2 invalid input, 1 any other failure.
#include "cli/commands.h"
#include "cli/options.h"
#include "core/error.h"
#include "core/platform.h"
#include "gpu/context.h"
#include "io/contact_sheet.h"
#include "io/exr_io.h"
#include "io/png_io.h"
#include "render/renderer.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <vector>

namespace meldrt {
namespace {

const char* kUsage =
    "usage: meldrt <command> [options]\n"
    "\n"
    "commands:\n"
    "  info      report the Vulkan device, driver and the backend that would be used\n"
    "  render    render a scene to an EXR file (and optionally a PNG preview)\n"
    "  bench     run the benchmark sweep and write a report folder\n"
    "  demo      open a window and explore a scene live\n"
    "\n"
    "Run 'meldrt <command> --help' for the options of a command.\n"
    "Exit codes: 0 success, 2 invalid input, 1 any other failure.\n";

// Fails the run when the validation layer reported anything.
void checkValidation(const Context& ctx) {
    if (ctx.validationMessageCount() > 0)
        throw Error(std::to_string(ctx.validationMessageCount()) + " Vulkan validation message(s) reported");
}

int runInfo(const InfoOptions& opt) {
    Context ctx({opt.backend, opt.validation});
    const DeviceReport& r = ctx.report();
    std::printf("device:               %s (%s)\n", r.deviceName.c_str(), r.deviceType.c_str());
    std::printf("driver:               %s (%s)\n", r.driverName.c_str(), r.driverInfo.c_str());
    std::printf("api version:          %u.%u.%u\n", VK_API_VERSION_MAJOR(r.apiVersion), VK_API_VERSION_MINOR(r.apiVersion),
                VK_API_VERSION_PATCH(r.apiVersion));
    std::printf("ray tracing pipeline: %s\n", r.rayTracingPipeline ? "yes" : "no");
    std::printf("ray query:            %s\n", r.rayQuery ? "yes" : "no");
    std::printf("backend:              %s\n", toString(r.backend));
    checkValidation(ctx);
    return 0;
}

// One image of a --pass: its file-name suffix, caption and frame.
struct PassImage {
    std::string name;
    std::string caption;
    FrameDesc desc;
};

// The frames a pipeline/pass pair renders (--pass all: every stage; for Hybrid-B the six
// images of the thesis's Figure 14, in its order).
std::vector<PassImage> passImages(const FrameDesc& base, PassKind pass) {
    // The stages themselves are passFrame's (shared with the demo's pass views).
    FrameDesc hybridA = base, fine = base;
    hybridA.pipeline = PipelineKind::HybridA;
    fine.pipeline = PipelineKind::SdfOnly; // the SDF-only 256^3 baseline
    fine.fineGrids = true;
    FrameDesc tri = passFrame(base, PassKind::Triangle);
    FrameDesc sdf = passFrame(base, PassKind::Sdf);
    FrameDesc coarse = passFrame(hybridA, PassKind::Sdf);
    bool hybrid = base.pipeline == PipelineKind::HybridA;
    bool hybridB = base.pipeline == PipelineKind::HybridB;
    if (base.pipeline == PipelineKind::Triangle && (pass == PassKind::Sdf || pass == PassKind::All))
        throw UsageError(std::string("--pass ") + toString(pass) + ": the triangle pipeline has no SDF pass");
    switch (pass) {
    case PassKind::Composite: return {{"composite", "composite", base}};
    case PassKind::Triangle: return {{"triangle", "triangle-only", tri}};
    case PassKind::Sdf:
        return {{"sdf", hybridB ? "Hybrid-B SDF (bricks)" : hybrid ? "Hybrid-A SDF (coarse)" : "SDF-only",
                 sdf}};
    case PassKind::All: break;
    }
    if (hybridB)
        return {{"triangle", "triangle-only", tri},
                {"sdf-a", "Hybrid-A SDF (coarse)", coarse},
                {"sdf", "Hybrid-B SDF (bricks)", sdf},
                {"sdf-only", "SDF-only 256^3", fine},
                {"composite-a", "Hybrid-A composite", hybridA},
                {"composite", "Hybrid-B composite", base}};
    if (!hybrid) return {{"triangle", "triangle-only", tri}, {"sdf", "SDF-only 256^3", fine}};
    return {{"triangle", "triangle-only", tri}, {"sdf", "Hybrid-A SDF (coarse)", coarse},
            {"composite", "Hybrid-A composite", base}, {"sdf-only", "SDF-only 256^3", fine}};
}

// False-colour view of the `source` channel for the contact sheet: blue triangle, orange SDF,
// in between where the composition interpolates; black where the ray missed.
AovImage sourceMask(const AovImage& image) {
    AovImage out = image;
    for (gpu::PixelAov& px : out.pixels) {
        glm::vec3 c = std::isfinite(px.depth) ? glm::mix(glm::vec3(0.05f, 0.1f, 0.35f), glm::vec3(1.0f, 0.35f, 0.0f), px.source)
                                               : glm::vec3(0.0f);
        px.color = glm::vec4(c, 1.0f);
    }
    return out;
}

void printStats(const std::string& name, const FrameStats& s) {
    // Hybrid-B's region test runs on bricks (kept = bricks given a slot by it), Hybrid-A's on
    // the octree cells of the padded boxes, grouped into regions.
    char regions[256];
    if (s.bricksTotal > 0)
        std::snprintf(regions, sizeof regions, "region test: %llu bricks kept, %llu boxes tested, for %u entries blending, %.3f ms CPU",
                      (unsigned long long)s.regions.cellsKept, (unsigned long long)s.regions.cellsTested,
                      s.regions.entriesBlending, s.regions.cpuMs);
    else
        std::snprintf(regions, sizeof regions,
                      "blend regions %u, %llu cells kept, for %u entries blending (octree depth %u-%u, %llu cells tested, %.3f ms CPU)",
                      s.regions.regions, (unsigned long long)s.regions.cellsKept, s.regions.entriesBlending,
                      s.regions.depthMin, s.regions.depthMax, (unsigned long long)s.regions.cellsTested, s.regions.cpuMs);
    std::fprintf(stderr,
                 "meldrt: %s: frame %.2f ms wall; GPU tlas %.2f, bricks %.2f, trace %.2f ms%s; CPU instance BVH %.3f, "
                 "proximity BVH %.3f ms; bricks updated %u of %u (%u slotted, %.1f KB of stored texel blocks%s); %s\n",
                 name.c_str(), s.frameCpuMs, s.tlasBuildGpuMs, s.brickUpdateGpuMs, s.traceGpuMs,
                 s.gpuTimestamps ? "" : " (no timestamps)", s.instanceBvhCpuMs, s.proximityCpuMs, s.bricksUpdated,
                 s.bricksTotal, s.bricksSlotted, s.brickPoolWords * 4.0 / 1000.0,
                 s.brickPoolRedos > 0 ? ", redone: the brick pool overflowed" : "", regions);
}

std::filesystem::path withSuffix(const std::filesystem::path& file, const std::string& suffix, const std::string& ext) {
    return file.parent_path() / (file.stem().string() + "_" + suffix + ext);
}

int runRender(const RenderOptions& opt) {
    Scene scene = loadScene(opt.scene);
    FrameDesc desc;
    desc.pipeline = opt.pipeline.value_or(scene.pipeline);
    desc.width = opt.width.value_or(scene.render.width);
    desc.height = opt.height.value_or(scene.render.height);
    desc.timeS = opt.timeS;
    desc.brickUpdate = opt.brickUpdate;
    desc.scheme = opt.scheme;
    std::vector<PassImage> images = passImages(desc, opt.pass);

    for (const auto& out : {opt.output, opt.png})
        if (!out.empty() && out.has_parent_path()) std::filesystem::create_directories(out.parent_path());

    Context ctx({opt.backend, opt.validation});
    std::vector<FrameDesc> descs;
    for (const PassImage& p : images) descs.push_back(p.desc);
    checkRenderResources(ctx, scene, descs);
    Renderer renderer(ctx, scene);
    std::vector<AovImage> frames;
    for (const PassImage& p : images) {
        frames.push_back(renderer.render(p.desc));
        if (opt.stats) printStats(p.name, renderer.lastStats());
    }
    checkValidation(ctx);
    if (opt.pass != PassKind::All) {
        writeExr(opt.output, frames[0]);
        if (!opt.png.empty()) writePng(opt.png, frames[0]);
    } else {
        std::vector<SheetTile> tiles;
        for (size_t i = 0; i < images.size(); ++i) {
            writeExr(withSuffix(opt.output, images[i].name, ".exr"), frames[i]);
            tiles.push_back({images[i].caption, &frames[i]});
        }
        AovImage mask;
        if (desc.pipeline == PipelineKind::HybridA || desc.pipeline == PipelineKind::HybridB) {
            mask = sourceMask(frames[desc.pipeline == PipelineKind::HybridA ? 2 : 5]);
            tiles.push_back({"composite source: blue tri, orange SDF", &mask});
        }
        writeContactSheet(opt.png.empty() ? withSuffix(opt.output, "sheet", ".png") : opt.png, tiles,
                          uint32_t(std::min<size_t>(3, tiles.size())));
    }
    std::string written = opt.pass == PassKind::All ? withSuffix(opt.output, "*", ".exr").string() : opt.output.string();
    if (opt.pass == PassKind::All) written += " and " + (opt.png.empty() ? withSuffix(opt.output, "sheet", ".png") : opt.png).string();
    else if (!opt.png.empty()) written += " and " + opt.png.string();
    std::fprintf(stderr, "meldrt: wrote %s (%ux%u, pipeline %s, pass %s, backend %s)\n", written.c_str(), desc.width,
                 desc.height, toString(desc.pipeline), toString(opt.pass), toString(ctx.backend()));
    return 0;
}

int run(int argc, char** argv) {
    if (argc >= 2 && std::string(argv[1]) == "bench") return runBenchCommand(argc - 1, argv + 1);
    if (argc >= 2 && std::string(argv[1]) == "demo") return runDemoCommand(argc - 1, argv + 1);
    Command cmd = parseCommandLine(argc, argv);
    switch (cmd.kind) {
    case Command::Kind::Help: std::fputs(kUsage, stdout); return 0;
    case Command::Kind::CommandHelp: std::fputs(cmd.helpText.c_str(), stdout); return 0;
    case Command::Kind::Info: return runInfo(cmd.info);
    case Command::Kind::Render: return runRender(cmd.render);
    }
    return 1;
}

} // namespace
} // namespace meldrt

int main(int argc, char** argv) {
    meldrt::installInterruptCleanup();
    try {
        return meldrt::run(argc, argv);
    } catch (const meldrt::Interrupted& e) {
        std::fprintf(stderr, "meldrt: %s; nothing was written\n", e.what());
        return 128 + e.signal();
    } catch (const meldrt::UsageError& e) {
        std::fprintf(stderr, "meldrt: error: %s\n%s", e.what(), "Run 'meldrt --help' for usage.\n");
        return 2;
    } catch (const meldrt::InputError& e) {
        std::fprintf(stderr, "meldrt: error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "meldrt: error: %s\n", e.what());
        return 1;
    }
}
