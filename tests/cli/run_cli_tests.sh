#!/usr/bin/env bash
# CLI tests: exit codes and messages for bad input, and the outputs of a real render.
# usage: run_cli_tests.sh MELDRT SOURCE_DIR TMP_DIR
set -uo pipefail
meldrt=$1; src=$2; tmp=$3
rm -rf "$tmp"; mkdir -p "$tmp"
failures=0; passes=0

# expect CODE PATTERN CMD...: CMD exits with CODE and its stderr+stdout matches PATTERN (grep -E).
expect() {
  local code=$1 pattern=$2; shift 2
  local out rc
  out=$(timeout 120 "$@" 2>&1); rc=$?
  if [ "$rc" -ne "$code" ] || ! grep -qE -- "$pattern" <<<"$out"; then
    echo "FAIL: $* -> exit $rc (want $code), output:"; echo "$out" | head -n 5
    echo "      expected pattern: $pattern"
    failures=$((failures + 1))
  else
    passes=$((passes + 1))
  fi
}

# scene NAME JSON: writes a scene file into the temp dir.
scene() { printf '%s\n' "$2" > "$tmp/$1.json"; }

base='"camera": {"position": [0, 1, 3], "target": [0, 0, 0]},
  "objects": {"ball": {"type": "hybrid", "primitive": "sphere"}}'

# --- usage ---
expect 0 "usage: meldrt" "$meldrt" --help
expect 0 "usage: meldrt render" "$meldrt" render --help
expect 0 "usage: meldrt info" "$meldrt" info --help
expect 2 "unknown command" "$meldrt" frobnicate
expect 2 "missing -o" "$meldrt" render "$src/scenes/default.json"
expect 2 "missing SCENE" "$meldrt" render -o "$tmp/x.exr"
expect 2 "--size" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --size 12by3
expect 2 "--size" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --size 0x10
expect 2 "--backend" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --backend cuda
expect 2 "--pipeline" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --pipeline magic
expect 2 "--time" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --time nan
expect 2 "unknown option" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --frobnicate

# --- malformed scenes: exit 2, message names the file and the field ---
expect 2 "meldrt: error: .*nope.json.*cannot open" "$meldrt" render "$tmp/nope.json" -o "$tmp/x.exr"
scene syntax '{"camera": '
expect 2 "syntax.json.*JSON" "$meldrt" render "$tmp/syntax.json" -o "$tmp/x.exr"
scene nan "{ $base, \"instances\": [{\"object\": \"ball\", \"scale\": NaN}] }"
expect 2 "nan.json" "$meldrt" render "$tmp/nan.json" -o "$tmp/x.exr"
scene nonuniform "{ $base, \"instances\": [{\"object\": \"ball\", \"scale\": [1, 2, 1]}] }"
expect 2 "nonuniform.json: instances\[0\]\.scale" "$meldrt" render "$tmp/nonuniform.json" -o "$tmp/x.exr"
scene unknownobj "{ $base, \"instances\": [{\"object\": \"crate\"}] }"
expect 2 "unknownobj.json: instances\[0\]\.object" "$meldrt" render "$tmp/unknownobj.json" -o "$tmp/x.exr"
scene empty "{ $base, \"instances\": [] }"
expect 2 "empty.json: instances" "$meldrt" render "$tmp/empty.json" -o "$tmp/x.exr"
scene missingcam '{"objects": {"ball": {"type": "hybrid", "primitive": "sphere"}}, "instances": [{"object": "ball"}]}'
expect 2 "missingcam.json: camera" "$meldrt" render "$tmp/missingcam.json" -o "$tmp/x.exr"
scene wrongtype "{ $base, \"instances\": [{\"object\": \"ball\", \"position\": \"here\"}] }"
expect 2 "wrongtype.json: instances\[0\]\.position" "$meldrt" render "$tmp/wrongtype.json" -o "$tmp/x.exr"
scene unknownkey "{ $base, \"instances\": [{\"object\": \"ball\"}], \"colour\": 1 }"
expect 2 "unknownkey.json: colour" "$meldrt" render "$tmp/unknownkey.json" -o "$tmp/x.exr"
scene missingmodel '{"camera": {"position": [0, 1, 3], "target": [0, 0, 0]},
  "models": {"m": "no/such/model.glb"},
  "objects": {"o": {"type": "triangle", "mesh": "m"}}, "instances": [{"object": "o"}]}'
expect 2 "missingmodel.json: models\.m" "$meldrt" render "$tmp/missingmodel.json" -o "$tmp/x.exr"

# --- bad SDF and blend parameters ---
inst='"instances": [{"object": "ball"}]'
scene negradius "{ $base, $inst, \"blend\": {\"operator\": \"quadratic\", \"radius\": -0.1} }"
expect 2 "negradius.json: blend\.radius" "$meldrt" render "$tmp/negradius.json" -o "$tmp/x.exr"
scene nanradius "{ $base, $inst, \"blend\": {\"radius\": NaN} }"
expect 2 "nanradius.json.*JSON" "$meldrt" render "$tmp/nanradius.json" -o "$tmp/x.exr"
scene badop "{ $base, $inst, \"blend\": {\"operator\": \"quadratik\"} }"
expect 2 "badop.json: blend\.operator" "$meldrt" render "$tmp/badop.json" -o "$tmp/x.exr"
for res in 0 1000 64.5; do
  scene badres "{\"camera\": {\"position\": [0, 1, 3], \"target\": [0, 0, 0]},
    \"objects\": {\"m\": {\"type\": \"hybrid\", \"mesh\": \"builtin:sphere\", \"sdf\": {\"resolution\": $res}}}, $inst}"
  sed -i 's/"object": "ball"/"object": "m"/' "$tmp/badres.json"
  expect 2 "badres.json: objects\.m\.sdf\.resolution" "$meldrt" render "$tmp/badres.json" -o "$tmp/x.exr"
done
scene badsign "{\"camera\": {\"position\": [0, 1, 3], \"target\": [0, 0, 0]},
  \"objects\": {\"m\": {\"type\": \"hybrid\", \"mesh\": \"builtin:sphere\", \"sdf\": {\"sign\": \"parity\"}}}, $inst}"
sed -i 's/"object": "ball"/"object": "m"/' "$tmp/badsign.json"
expect 2 "badsign.json: objects\.m\.sdf\.sign: must be one of \"winding\", \"flood\"" "$meldrt" render "$tmp/badsign.json" -o "$tmp/x.exr"

# --- broken glTF files from assimp-testmodels, referenced by a scene ---
models=/usr/share/assimp/models/glTF2
for f in "$models/IndexOutOfRange/IndexOutOfRange.gltf" "$models/IndexOutOfRange/AllIndicesOutOfRange.gltf" \
         "$models/RecursiveNodes/RecursiveNodes.gltf" "$models/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb"; do
  if [ ! -f "$f" ]; then
    found=$(find "$(dirname "$f")" -name '*.gl*' 2>/dev/null | head -n 1)
    [ -n "$found" ] && f=$found
  fi
  [ -f "$f" ] || { echo "FAIL: test model $f missing (run scripts/setup.sh)"; failures=$((failures + 1)); continue; }
  scene broken "{\"camera\": {\"position\": [0, 1, 3], \"target\": [0, 0, 0]},
    \"models\": {\"m\": \"$f\"}, \"objects\": {\"o\": {\"type\": \"triangle\", \"mesh\": \"m\"}},
    \"instances\": [{\"object\": \"o\"}]}"
  expect 2 "meldrt: error: .*$(basename "$f")" "$meldrt" render "$tmp/broken.json" -o "$tmp/x.exr"
done
[ -e "$tmp/x.exr" ] && { echo "FAIL: a failed render left $tmp/x.exr"; failures=$((failures + 1)); }

# --- hybrid-b renders (and reports its bricks); passes a pipeline does not have: exit 2 ---
expect 0 "pipeline hybrid-b" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --pipeline hybrid-b --size 64x36
expect 0 "bricks updated [0-9]+ of [0-9]+" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --pipeline hybrid-b --brick-update full --size 64x36 --stats
expect 2 "--brick-update" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --pipeline hybrid-b --brick-update sometimes
expect 2 "no SDF pass" "$meldrt" render "$src/scenes/default.json" -o "$tmp/x.exr" --pipeline triangle --pass all

# --- --pass all: one EXR per pass and a contact sheet ---
expect 0 "wrote" "$meldrt" render "$src/scenes/default.json" -o "$tmp/all/d.exr" --pipeline hybrid-a --pass all \
  --size 96x54 --validation
for p in triangle sdf composite sdf-only; do
  [ -s "$tmp/all/d_$p.exr" ] || { echo "FAIL: --pass all did not write d_$p.exr"; failures=$((failures + 1)); }
done
[ -s "$tmp/all/d_sheet.png" ] || { echo "FAIL: --pass all did not write the contact sheet"; failures=$((failures + 1)); }

# --- a real render on each backend ---
expect 0 "backend:" "$meldrt" info
for backend in rt compute; do
  out="$tmp/out-$backend/default.exr"
  expect 0 "wrote" "$meldrt" render "$src/scenes/default.json" -o "$out" --png "$tmp/out-$backend/default.png" \
    --pipeline triangle --backend "$backend" --size 128x72 --validation
  if command -v exrheader >/dev/null; then
    expect 0 "R, 32-bit floating-point" exrheader "$out"
    hdr=$(exrheader "$out" 2>&1)
    for ch in R G B A Z N.X N.Y N.Z source; do
      grep -qE "^ +$ch, 32-bit floating-point" <<<"$hdr" || { echo "FAIL: channel $ch missing in $out"; failures=$((failures + 1)); }
    done
  fi
  command -v idiff >/dev/null && expect 0 "PASS" idiff "$out" "$out"
  [ -s "$tmp/out-$backend/default.png" ] || { echo "FAIL: no PNG for $backend"; failures=$((failures + 1)); }
  leftovers=$(find "$tmp/out-$backend" -name '*.tmp*' | wc -l)
  [ "$leftovers" -eq 0 ] || { echo "FAIL: temporary files left in $tmp/out-$backend"; failures=$((failures + 1)); }
done

echo "cli: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
