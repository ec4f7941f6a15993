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
