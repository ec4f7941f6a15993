// The benchmark's scene (the thesis's evaluation grid, section 3.5): N hybrid monkeys in a
// square-ish grid close enough for neighbours to blend, a triangle floor, and a camera that
// frames the whole grid slightly from above. Built in code so the sweep needs no scene files.
#pragma once

#include "scene/scene.h"

#include <filesystem>

namespace meldrt {

struct GridSceneOptions {
    std::filesystem::path model;    // glTF of the monkey (scenes/assets/suzanne.glb)
    uint32_t count = 16;            // instances, >= 1
    bool animated = true;           // neighbouring columns oscillate towards and away from each other
    uint32_t width = 512, height = 288; // image size the camera is framed for
    uint32_t sdfResolution = 64;    // the hybrid object's coarse grid
    float blendRadius = 0.18f;      // as in scenes/default.json
    // Surface gap between neighbours at rest, as a fraction of the blend radius (< 1: they blend).
    float restGapFraction = 0.5f;
    // Oscillation amplitude per instance, as a fraction of the blend radius; opposite phases in
    // neighbouring columns make the gap swing by 4x this.
    float amplitudeFraction = 0.35f;
    float periodS = 2.0f;
    float elevationDeg = 35.0f;     // camera above the grid plane
    float fovYDeg = 45.0f;
};

// Rows x columns of the grid: the divisor pair of count closest to square, columns >= rows.
struct GridShape {
    uint32_t rows = 1, cols = 1;
};
GridShape gridShape(uint32_t count);

// Centre-to-centre distances along X (columns) and Z (rows) for a mesh with these model-space
// bounds: its extent plus the rest gap.
glm::vec2 gridSpacing(const Aabb& meshBounds, const GridSceneOptions& options);

// Throws InputError if the model is missing or invalid, Error for count == 0 or a bad size.
Scene makeGridScene(const GridSceneOptions& options);

} // namespace meldrt
