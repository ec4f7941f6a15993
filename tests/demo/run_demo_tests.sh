#!/usr/bin/env bash
# Demo tests: argument errors, then under a private Xvfb display: the screenshot of an
# untouched demo equals a headless `meldrt render` of the same camera, size and time (both
# backends), a window resized while rendering, and Ctrl-C. MELDRT_VALIDATION=1 comes from ctest:
# the demo exits 1 on any validation message.
# usage: run_demo_tests.sh MELDRT COMPARE_PNG SOURCE_DIR TMP_DIR
set -uo pipefail
meldrt=$1; compare=$2; src=$3; tmp=$4
rm -rf "$tmp"; mkdir -p "$tmp"
failures=0; passes=0
scene="$src/scenes/default.json"
size=256x144
# Screenshot vs. render: per channel at most 2/255 apart on at least 99.5 % of the pixels. Both
# go through the same sRGB encoder (png_io.cpp), so in practice they are identical.
tolerance=(--max-diff 2 --min-fraction 0.995)

fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect CODE PATTERN CMD...: CMD exits with CODE and its stderr+stdout matches PATTERN (grep -E).
expect() {
  local code=$1 pattern=$2; shift 2
  local out rc
  out=$(timeout 300 "$@" 2>&1); rc=$?
  if [ "$rc" -ne "$code" ] || ! grep -qE -- "$pattern" <<<"$out"; then
    fail "$* -> exit $rc (want $code), output:"; echo "$out" | tail -n 8
    echo "      expected pattern: $pattern"
  else
    passes=$((passes + 1))
  fi
  last_output=$out
}

# --- arguments and scene errors: exit 2 before any window opens ---
expect 0 "usage: meldrt demo" "$meldrt" demo --help
expect 2 "missing SCENE" "$meldrt" demo
expect 2 "--size" "$meldrt" demo "$scene" --size 12by3
expect 2 "--size" "$meldrt" demo "$scene" --size 0x10
expect 2 "--backend" "$meldrt" demo "$scene" --backend cuda
expect 2 "--pipeline" "$meldrt" demo "$scene" --pipeline magic
expect 2 "--pass" "$meldrt" demo "$scene" --pass everything
expect 2 "--time" "$meldrt" demo "$scene" --time soon
expect 2 "--step" "$meldrt" demo "$scene" --step -1
expect 2 "--frames" "$meldrt" demo "$scene" --frames 0
expect 2 "--frames: missing value" "$meldrt" demo "$scene" --frames
expect 2 "--screenshot: needs --frames" "$meldrt" demo "$scene" --screenshot "$tmp/x.png"
expect 2 "unknown option '--frobnicate'" "$meldrt" demo "$scene" --frobnicate
expect 2 "more than one scene" "$meldrt" demo "$scene" "$scene"
expect 2 "nope.json.*cannot open" "$meldrt" demo "$tmp/nope.json"
printf '{"camera": ' > "$tmp/syntax.json"
expect 2 "syntax.json.*JSON" "$meldrt" demo "$tmp/syntax.json"
printf '{"camera": {"position": [0, 1, 3], "target": [0, 0, 0]}, "objects": {"ball": {"type": "hybrid", "primitive": "sphere"}}, "instances": [{"object": "ball", "scale": [1, 2, 1]}]}\n' > "$tmp/nonuniform.json"
expect 2 "nonuniform.json: instances\[0\]\.scale" "$meldrt" demo "$tmp/nonuniform.json"

# --- a private X server: -displayfd picks a free display number, so parallel runs never clash ---
if ! command -v Xvfb >/dev/null; then
  echo "FAIL: Xvfb not installed (scripts/setup.sh installs xvfb)"; exit 1
fi
exec 3> "$tmp/display"
Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp >"$tmp/xvfb.log" 2>&1 &
xvfb_pid=$!
exec 3>&-
trap 'kill "$xvfb_pid" 2>/dev/null; wait "$xvfb_pid" 2>/dev/null' EXIT
for _ in $(seq 100); do [ -s "$tmp/display" ] && break; sleep 0.1; done
if ! [ -s "$tmp/display" ]; then echo "FAIL: Xvfb did not start:"; cat "$tmp/xvfb.log"; exit 1; fi
export DISPLAY=":$(head -n1 "$tmp/display")"
echo "Xvfb on $DISPLAY"

# --- screenshot of an untouched demo == headless render, both backends ---
for backend in rt compute; do
  shot="$tmp/demo_$backend.png"; ref="$tmp/render_$backend.png"
  expect 0 "wrote .*demo_$backend.png \(256x144, pipeline triangle" \
    "$meldrt" demo "$scene" --pipeline triangle --backend "$backend" --frames 30 --screenshot "$shot" --no-overlay --size $size --time 1.5
  echo "$backend demo: $(grep -E 'mean frame time' <<<"$last_output")"
  expect 0 "wrote" "$meldrt" render "$scene" --pipeline triangle --backend "$backend" -o "$tmp/render_$backend.exr" --png "$ref" --size $size --time 1.5
  if out=$("$compare" "$shot" "$ref" "${tolerance[@]}" --diff "$tmp/diff_$backend.png"); then
    passes=$((passes + 1)); echo "$backend screenshot vs render: $out"
  else
    fail "$backend screenshot vs render: $out"
  fi
done

# The Hybrid-A pipeline and the source mask view through the window (few frames: SDF grids).
expect 0 "wrote .*pipeline hybrid-a, pass composite" "$meldrt" demo "$scene" --pipeline hybrid-a --frames 3 \
  --screenshot "$tmp/demo_hybrid.png" --no-overlay --size $size --time 1.5
expect 0 "wrote" "$meldrt" render "$scene" --pipeline hybrid-a -o "$tmp/render_hybrid.exr" --png "$tmp/render_hybrid.png" \
  --size $size --time 1.5
if out=$("$compare" "$tmp/demo_hybrid.png" "$tmp/render_hybrid.png" "${tolerance[@]}" --diff "$tmp/diff_hybrid.png"); then
  passes=$((passes + 1)); echo "hybrid-a screenshot vs render: $out"
else
  fail "hybrid-a screenshot vs render: $out"
fi
expect 0 "pass source" "$meldrt" demo "$scene" --pipeline hybrid-a --pass source --frames 2 --screenshot "$tmp/source.png" \
  --no-overlay --size $size
# The blend-region view: the composite with the regions tinted, so it differs from the composite.
expect 0 "pass regions" "$meldrt" demo "$scene" --pipeline hybrid-a --pass regions --frames 2 --screenshot "$tmp/regions.png" \
  --no-overlay --size $size --time 1.5
if "$compare" "$tmp/regions.png" "$tmp/demo_hybrid.png" "${tolerance[@]}" >/dev/null; then
  fail "pass regions: the screenshot equals the plain composite (no region tinted)"
else
  passes=$((passes + 1)); echo "pass regions: tinted"
fi

# --- resized while rendering (and the surface-lost path once), overlay on, vsync off: clean exit,
# final image at the final size ---
expect 0 "wrote .*resize.png \(256x144" "$meldrt" demo "$scene" --pipeline triangle --test-resize --frames 24 --no-vsync --size $size \
  --screenshot "$tmp/resize.png"
if grep -q "validation" <<<"$last_output"; then fail "resize run printed validation messages"; fi
grep -q "surface recreated" <<<"$last_output" || fail "resize run did not recreate the surface"
for extent in 320x176 128x72 64x48; do
  grep -q "swapchain $extent" <<<"$last_output" || fail "resize run never presented at $extent"
done

# --- every switch key (pipeline, pass, blend, instances, bricks, vsync, both
# backends, animation, overlay) and camera moves, overlay on: clean exit, no validation message ---
expect 0 "backend: compute" "$meldrt" demo "$scene" --pipeline triangle --test-switches --frames 75 --size $size
for status in "pass view: source" "pipeline: hybrid-b" "blend radius 0.225" \
              "instance added" "instance removed" "backend: rt" "pipeline: sdf-only" "vsync off" "camera orbit"; do
  grep -qE "$status" <<<"$last_output" || fail "switch run: no '$status'"
done

# --- a pipeline over the device budget falls back to triangles instead of ending the demo ---
# 64 monkeys 0.8 apart, all blending: at 8 MiB the triangle pipeline fits (it needs 7), Hybrid-B
# with its bricks does not (it needs 10). The default scene's Hybrid-B fits within 0.6 MiB of its
# triangles.
python3 - "$src/scenes/default.json" "$src/scenes/assets/suzanne.glb" "$tmp/crowd.json" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
scene["models"]["suzanne"] = sys.argv[2]
scene["instances"] = [{"object": "monkey", "position": [0.8 * (i % 8) - 2.8, -0.09, 0.8 * (i // 8) - 2.8]} for i in range(64)]
scene["instances"].append({"object": "floor", "position": [0, -0.4, 0], "scale": 8})
json.dump(scene, open(sys.argv[3], "w"))
PY
expect 0 "over budget; back to triangle" env MELDRT_DEVICE_MEMORY_LIMIT_MB=8 "$meldrt" demo "$tmp/crowd.json" --pipeline hybrid-b \
  --frames 5 --size $size --screenshot "$tmp/budget.png"
grep -qE "brick slots|more than the device-memory budget" <<<"$last_output" || fail "budget fallback: no budget message"
[ -s "$tmp/budget.png" ] || fail "budget fallback: no screenshot"

# --- Ctrl-C: SIGINT ends the loop cleanly ---
timeout 120 "$meldrt" demo "$scene" --pipeline triangle --size $size > "$tmp/sigint.log" 2>&1 &
demo_pid=$!
sleep 4 # past start-up: the handler is installed before the window opens
kill -INT "$demo_pid" 2>/dev/null
wait "$demo_pid"; rc=$?
if [ "$rc" -eq 0 ] && grep -q "interrupted" "$tmp/sigint.log"; then passes=$((passes + 1)); else fail "SIGINT -> exit $rc: $(tail -n 5 "$tmp/sigint.log")"; fi

# --- SIGTERM before the last frame: a clean exit, and no screenshot (never a partial one) ---
timeout 120 "$meldrt" demo "$scene" --pipeline triangle --size $size --frames 100000 --screenshot "$tmp/term/shot.png" > "$tmp/sigterm.log" 2>&1 &
demo_pid=$!
sleep 4
kill -TERM "$demo_pid" 2>/dev/null
wait "$demo_pid"; rc=$?
left=$(ls -A "$tmp/term" 2>/dev/null)
if [ "$rc" -eq 0 ] && grep -q "interrupted" "$tmp/sigterm.log" && [ -z "$left" ]; then passes=$((passes + 1))
else fail "SIGTERM -> exit $rc, left in the output folder: '$left': $(tail -n 5 "$tmp/sigterm.log")"; fi

echo "demo tests: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
