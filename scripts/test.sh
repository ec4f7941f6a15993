#!/usr/bin/env bash
# Sets up the machine, builds MeldRT and runs the whole test suite: the GPU-side suite on the
# default build (lavapipe where there is no GPU), then the CPU code again under ASan/UBSan.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
cmake --preset default
cmake --build --preset default
ctest --preset default

cmake --preset asan
cmake --build --preset asan
ctest --preset asan

# Fuzzing (docs/fuzzing.md): each libFuzzer target for a short fixed time, two at a time, from
# the committed seeds, with a fixed libFuzzer seed; any crash, leak, hang or huge allocation fails the suite. Ends with the
# line "fuzz: N passed, M failed".
MELDRT_FUZZ_SEED=${MELDRT_FUZZ_SEED:-1} MELDRT_FUZZ_SECONDS=${MELDRT_FUZZ_SECONDS:-20} MELDRT_FUZZ_PARALLEL=${MELDRT_FUZZ_PARALLEL:-2} bash scripts/fuzz.sh
