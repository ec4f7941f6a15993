// compare_png A.png B.png [--max-diff N] [--min-fraction F] [--diff OUT.png]
// Compares two 8-bit sRGB PNGs of the same size: a pixel passes when none of its channels
// differs by more than N/255; the images match when at least F of the pixels pass. Prints the
// statistics; on a mismatch writes OUT.png (A | B | red where failing, grey = difference x16).
// Exit 0 match, 1 mismatch, 2 bad arguments or unreadable files.
#include "core/error.h"
#include "io/png_io.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

int main(int argc, char** argv) {
    using namespace meldrt;
    std::vector<std::string> files;
    int maxDiff = 2;
    double minFraction = 0.995;
    std::string diffPath;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--max-diff" && i + 1 < argc) maxDiff = std::atoi(argv[++i]);
        else if (a == "--min-fraction" && i + 1 < argc) minFraction = std::atof(argv[++i]);
        else if (a == "--diff" && i + 1 < argc) diffPath = argv[++i];
        else files.push_back(a);
    }
    if (files.size() != 2) {
        std::fprintf(stderr, "usage: compare_png A.png B.png [--max-diff N] [--min-fraction F] [--diff OUT.png]\n");
        return 2;
    }
    try {
        uint32_t wa = 0, ha = 0, wb = 0, hb = 0;
        std::vector<uint8_t> a = readPngRgb8(files[0], wa, ha);
        std::vector<uint8_t> b = readPngRgb8(files[1], wb, hb);
        if (wa != wb || ha != hb) {
            std::printf("size mismatch: %ux%u vs %ux%u\n", wa, ha, wb, hb);
            return 1;
        }
        size_t pixels = size_t(wa) * ha, failing = 0;
        int worst = 0;
        double sum = 0.0;
        std::vector<uint8_t> heat(pixels * 3);
        for (size_t p = 0; p < pixels; ++p) {
            int d = 0;
            for (int c = 0; c < 3; ++c) {
                int e = std::abs(int(a[3 * p + c]) - int(b[3 * p + c]));
                d = std::max(d, e);
                sum += e;
            }
            worst = std::max(worst, d);
            bool fail = d > maxDiff;
            failing += fail;
            uint8_t g = uint8_t(std::min(255, d * 16));
            heat[3 * p] = fail ? 255 : g, heat[3 * p + 1] = fail ? 0 : g, heat[3 * p + 2] = fail ? 0 : g;
        }
        double passing = 1.0 - double(failing) / double(pixels);
        bool ok = passing >= minFraction;
        std::printf("%ux%u: max channel difference %d/255, mean %.4f/255, %.4f%% of pixels within %d/255 (need %.2f%%): %s\n",
                    wa, ha, worst, sum / double(pixels * 3), passing * 100.0, maxDiff, minFraction * 100.0,
                    ok ? "match" : "MISMATCH");
        if (!ok && !diffPath.empty()) {
            std::vector<uint8_t> sheet(size_t(wa) * 3 * ha * 3);
            for (uint32_t y = 0; y < ha; ++y)
                for (uint32_t x = 0; x < wa; ++x)
                    for (int c = 0; c < 3; ++c) {
                        size_t src = (size_t(y) * wa + x) * 3 + c, row = size_t(y) * wa * 3;
                        sheet[(row + x) * 3 + c] = a[src];
                        sheet[(row + wa + x) * 3 + c] = b[src];
                        sheet[(row + 2 * wa + x) * 3 + c] = heat[src];
                    }
            writePngRgb8(diffPath, wa * 3, ha, sheet);
            std::printf("diff image: %s\n", diffPath.c_str());
        }
        return ok ? 0 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "compare_png: %s\n", e.what());
        return 2;
    }
}
