// libFuzzer target: the scene loader (loadScene): JSON scene files naming builtins, primitives and the harness's model.glb / model.gltf.
// Built by tests/fuzz/CMakeLists.txt (MELDRT_FUZZ=ON); run with scripts/fuzz.sh.
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    (void)meldrt::fuzz::replayScene(data, size);
    return 0;
}
