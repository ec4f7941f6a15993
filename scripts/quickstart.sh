#!/usr/bin/env bash
# Sets up the machine, builds MeldRT and renders the default scene with its hybrid pipeline
# (Hybrid-A): out/default.exr with a PNG preview out/default.png, and the pass contact sheet
# out/default_sheet.png (triangle pass, SDF pass, composite, and the source mask showing where
# the blended SDF surface is shown).
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
cmake --preset default
cmake --build --preset default
./build/meldrt info
./build/meldrt render scenes/default.json -o out/default.exr --png out/default.png
./build/meldrt render scenes/default.json --pass all -o out/default.exr --png out/default_sheet.png
