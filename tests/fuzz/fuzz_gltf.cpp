// libFuzzer target: the glTF importer (loadGltfMesh + normaliseToModelCube): .glb when the input starts with "glTF", else .gltf JSON.
// Built by tests/fuzz/CMakeLists.txt (MELDRT_FUZZ=ON); run with scripts/fuzz.sh.
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    (void)meldrt::fuzz::replayGltf(data, size);
    return 0;
}
