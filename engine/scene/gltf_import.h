// glTF 2.0 (.gltf/.glb) import with our own validation on top of tinygltf, which accepts many
// broken files silently. Every problem becomes an InputError naming the file and the field.
#pragma once

#include "scene/mesh.h"

#include <filesystem>

namespace meldrt {

// All triangle primitives of the file's default scene (scene 0 when `scene` is absent), node
// transforms applied, merged into one mesh in model space (not yet normalised).
Mesh loadGltfMesh(const std::filesystem::path& file);

// Centres the mesh's bounding box at the origin and scales it so the longest side is 0.8,
// i.e. into [-0.4, 0.4]^3. Throws InputError(file, "mesh", ...) for an empty or flat-to-a-point mesh.
void normaliseToModelCube(Mesh& mesh, const std::string& file);

} // namespace meldrt
