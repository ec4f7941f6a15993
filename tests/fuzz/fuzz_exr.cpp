// libFuzzer target: readExr (the EXR reader the tests use).
// Built by tests/fuzz/CMakeLists.txt (MELDRT_FUZZ=ON); run with scripts/fuzz.sh.
#include "fuzz_inputs.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    (void)meldrt::fuzz::replayExr(data, size);
    return 0;
}
