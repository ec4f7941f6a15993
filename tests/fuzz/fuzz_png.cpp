// libFuzzer target: readPngRgb8.
// Built by tests/fuzz/CMakeLists.txt (MELDRT_FUZZ=ON); run with scripts/fuzz.sh.
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    (void)meldrt::fuzz::replayPng(data, size);
    return 0;
}
