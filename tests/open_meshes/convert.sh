#!/usr/bin/env bash
# Converts the open (non-watertight) test meshes (and one closed one) from Debian's assimp-testmodels to GLB, which
# is all our loader reads: convert.sh OUT_DIR. Run by the build (tests/CMakeLists.txt); the
# package's files are converted where they are installed, never copied into the repository.
# Each model has boundary edges (holes or open shells), which the SDF sign tests rely on.
set -euo pipefail
out=$1
models=/usr/share/assimp/models
if ! command -v assimp >/dev/null || [ ! -d "$models" ]; then
  echo "convert.sh: needs assimp-utils and assimp-testmodels: run scripts/setup.sh" >&2
  exit 1
fi
mkdir -p "$out"
# name:source; tests/unit/test_winding_sign.cpp checks that each has boundary edges, except the
# duck, a closed mesh (no boundary edges) for the tests that closed meshes keep their grids.
for entry in teapots:Collada/teapots.DAE spider:OBJ/spider.obj jeep1:MS3D/jeep1.ms3d wuson:OBJ/WusonOBJ.obj \
             duck:Collada/duck.dae; do
  name=${entry%%:*}
  src=$models/${entry#*:}
  # Export to a temporary name first so an interrupted run never leaves a half file behind.
  assimp export "$src" "$out/$name.tmp.glb" -fglb2 >/dev/null
  mv "$out/$name.tmp.glb" "$out/$name.glb"
done
