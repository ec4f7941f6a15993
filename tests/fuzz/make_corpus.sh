#!/usr/bin/env bash
# Regenerates the committed seed corpora in tests/fuzz/corpus/<target>/ (small, all generated):
#   scene: the repository's scenes with their model replaced by the harness's model.glb, plus
#          generated scenes that use every section and key of docs/scene-format.md;
#   gltf:  hand-built one-triangle .gltf/.glb files exercising every feature the importer reads;
#   exr:   tiny nine-channel EXRs (oiiotool) in every compression, scanline and tiled, HALF/FLOAT,
#          with an offset data window;
#   png:   tiny PNGs written by hand (every colour type and bit depth, palette + tRNS, Adam7).
# Run from anywhere; needs python3 and oiiotool (openimageio-tools).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
CORPUS="$ROOT/tests/fuzz/corpus"
rm -rf "$CORPUS"
mkdir -p "$CORPUS"/{scene,gltf,exr,png}

python3 "$ROOT/tests/fuzz/make_corpus.py" "$ROOT" "$CORPUS"

# EXR: the reader needs R,G,B,A,Z,N.X,N.Y,N.Z,source; a few seeds lack some to reach those errors.
ch9=R,G,B,A,Z,N.X,N.Y,N.Z,source
exr() { # name, channels, nchannels, extra oiiotool output options...
  local name=$1 chans=$2 n=$3; shift 3
  oiiotool --nosoftwareattrib --pattern noise:type=uniform:min=0:max=1 4x3 "$n" --chnames "$chans" \
    --eraseattrib "Exif:ImageHistory" "$@" -o "$CORPUS/exr/$name.exr"
}
for c in none rle zips zip piz pxr24 b44 b44a dwaa dwab; do
  exr "scan_$c" $ch9 9 -d float --compression $c
done
exr scan_half_zip $ch9 9 -d half --compression zip
exr tiled_zip $ch9 9 -d float --compression zip --tile 2 2
exr tiled_piz_half $ch9 9 -d half --compression piz --tile 4 4
exr origin_zip $ch9 9 -d float --compression zip --origin +5-3 --fullsize 8x8
exr reject_missing_source R,G,B,A,Z,N.X,N.Y,N.Z 8 -d float --compression none
exr extra_channel $ch9,extra 10 -d float --compression rle
ls -la "$CORPUS"/* | head -80
du -sh "$CORPUS"
