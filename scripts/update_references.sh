#!/usr/bin/env bash
# Regenerates the reference images of the image regression tests from the current build.
# Review the PNGs it writes next to them before committing new references.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --build --preset default
for scene in tests/image/scenes/*.json; do
  name=$(basename "$scene" .json)
  ./build/meldrt render "$scene" -o "tests/image/references/$name.exr" --png "tests/image/references/$name.png" \
    --backend compute --validation
done
