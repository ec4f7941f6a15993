// Times one mesh SDF build (for docs/sdf-sign.md): sign_timing MODEL.glb RESOLUTION winding|flood.
// One build per process, so that the peak RSS (getrusage) belongs to that build alone. Prints
// wall and CPU time, peak RSS, and the inside voxel count (which differs between the methods
// only where they disagree).
#include "scene/gltf_import.h"
#include "sdf/mesh_sdf.h"

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

using namespace meldrt;

int main(int argc, char** argv) {
    if (argc != 4) {
        std::fprintf(stderr, "usage: %s MODEL.glb RESOLUTION winding|flood\n", argv[0]);
        return 2;
    }
    Mesh mesh = loadGltfMesh(argv[1]);
    normaliseToModelCube(mesh, argv[1]);
    const uint32_t n = uint32_t(std::atoi(argv[2]));
    const SdfSign sign = std::string(argv[3]) == "flood" ? SdfSign::Flood : SdfSign::Winding;
    const float band = 0.1f + 3.0f / float(n); // sdfGridBand(n), as the renderer builds them
    rusage before{};
    getrusage(RUSAGE_SELF, &before);
    const auto t0 = std::chrono::steady_clock::now();
    const DenseGrid grid = buildMeshSdf(mesh, n, band, sign);
    const auto t1 = std::chrono::steady_clock::now();
    rusage after{};
    getrusage(RUSAGE_SELF, &after);
    auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
    size_t inside = 0;
    for (float v : grid.values) inside += v < 0.0f ? 1 : 0;
    std::printf("%s n=%u sign=%s triangles=%zu wall_ms=%.0f cpu_s=%.2f peak_rss_mib=%.0f inside_voxels=%zu\n", argv[1],
                n, toString(sign), mesh.triangles.size(), std::chrono::duration<double, std::milli>(t1 - t0).count(),
                seconds(after.ru_utime) + seconds(after.ru_stime) - seconds(before.ru_utime) - seconds(before.ru_stime),
                double(after.ru_maxrss) / 1024.0, inside);
    return 0;
}
