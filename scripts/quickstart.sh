#!/usr/bin/env bash
# Sets up the machine, builds MeldRT and renders the default scene to out/default.exr and a
# PNG preview out/default.png.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
cmake --preset default
cmake --build --preset default
./build/meldrt info
./build/meldrt render scenes/default.json -o out/default.exr --png out/default.png
