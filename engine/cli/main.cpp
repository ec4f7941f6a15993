// meldrt command line: `info` reports the Vulkan device, `render` writes EXR (+ PNG) images.
// Exit codes: 0 success, 2 invalid input, 1 any other failure.
#include "cli/options.h"
#include "core/error.h"
#include "gpu/context.h"
#include "io/exr_io.h"
#include "io/png_io.h"
#include "render/renderer.h"

#include <cstdio>
#include <filesystem>
#include <iostream>

namespace meldrt {
namespace {

const char* kUsage =
    "usage: meldrt <command> [options]\n"
    "\n"
    "commands:\n"
    "  info      report the Vulkan device, driver and the backend that would be used\n"
    "  render    render a scene to an EXR file (and optionally a PNG preview)\n"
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

int runRender(const RenderOptions& opt) {
    Scene scene = loadScene(opt.scene);
    FrameDesc desc;
    desc.pipeline = opt.pipeline.value_or(scene.pipeline);
    desc.width = opt.width.value_or(scene.render.width);
    desc.height = opt.height.value_or(scene.render.height);
    desc.timeS = opt.timeS;
    // Fail before touching the GPU for what is not built yet.
    if (!isImplemented(desc.pipeline))
        throw NotImplementedError(std::string("pipeline '") + toString(desc.pipeline) + "'");
    if (opt.pass == PassKind::Sdf || opt.pass == PassKind::All)
        throw NotImplementedError(std::string("pass '") + toString(opt.pass) + "'");

    for (const auto& out : {opt.output, opt.png})
        if (!out.empty() && out.has_parent_path()) std::filesystem::create_directories(out.parent_path());

    Context ctx({opt.backend, opt.validation});
    Renderer renderer(ctx, scene);
    AovImage image = renderer.render(desc);
    checkValidation(ctx);
    writeExr(opt.output, image);
    if (!opt.png.empty()) writePng(opt.png, image);
    std::fprintf(stderr, "meldrt: wrote %s%s%s (%ux%u, pipeline %s, backend %s)\n", opt.output.string().c_str(),
                 opt.png.empty() ? "" : " and ", opt.png.string().c_str(), desc.width, desc.height,
                 toString(desc.pipeline), toString(ctx.backend()));
    return 0;
}

int run(int argc, char** argv) {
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
    try {
        return meldrt::run(argc, argv);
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
