#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, clang, ASan+UBSan, CPU-only) into build-fuzz/ and
# runs each for a fixed time from a scratch copy of the committed seed corpus (the repository's
# corpus is never written). Exits non-zero when any target finds a crash, leak, timeout or
# out-of-memory input, printing the reproducer's path; the last line is
#   fuzz: N passed, M failed
# See docs/fuzzing.md.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]     targets: scene gltf exr png (default: all)
#
# Environment:
#   MELDRT_FUZZ_SECONDS   seconds per target when SECONDS is not given (default 60)
#   MELDRT_FUZZ_RSS_MB    libFuzzer -rss_limit_mb (default 2048)
#   MELDRT_FUZZ_MALLOC_MB libFuzzer -malloc_limit_mb: one allocation above it is a finding
#                         (default 1024; no legitimate allocation for these small inputs comes near)
#   MELDRT_FUZZ_TIMEOUT   seconds one input may take (libFuzzer -timeout, default 10)
#   MELDRT_FUZZ_SEED      libFuzzer -seed (default: random). CI fixes it, so a CI run explores the
#                         same inputs each time (up to machine speed) and a finding reproduces
#   MELDRT_FUZZ_PARALLEL  targets run at the same time, one core each (default 1)
#   MELDRT_FUZZ_WORK      scratch folder (default build-fuzz/fuzz-run); it is wiped first unless
#   MELDRT_FUZZ_KEEP=1    which keeps (and grows) each target's scratch corpus between runs
#   MELDRT_FUZZ_JOBS      build parallelism (default 2)
#   MELDRT_FUZZ_BUILD     build folder (default build-fuzz)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

SECONDS_PER_TARGET=${1:-${MELDRT_FUZZ_SECONDS:-60}}
[ $# -gt 0 ] && shift
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(scene gltf exr png)
RSS_MB=${MELDRT_FUZZ_RSS_MB:-2048}
MALLOC_MB=${MELDRT_FUZZ_MALLOC_MB:-1024}
TIMEOUT=${MELDRT_FUZZ_TIMEOUT:-10}
SEED_ARGS=()
if [ -n "${MELDRT_FUZZ_SEED:-}" ]; then
  case "$MELDRT_FUZZ_SEED" in *[!0-9]*) echo "fuzz.sh: MELDRT_FUZZ_SEED must be a non-negative integer" >&2; exit 2 ;; esac
  SEED_ARGS=(-seed="$MELDRT_FUZZ_SEED")
fi
PARALLEL=${MELDRT_FUZZ_PARALLEL:-1}
BUILD=${MELDRT_FUZZ_BUILD:-$ROOT/build-fuzz}
WORK=${MELDRT_FUZZ_WORK:-$BUILD/fuzz-run}
case "$SECONDS_PER_TARGET" in ''|*[!0-9]*) echo "fuzz.sh: SECONDS must be a positive integer" >&2; exit 2 ;; esac

# Largest input per target: a little above the largest seed, so inputs stay quick to run.
max_len() { case $1 in scene) echo 16384 ;; gltf) echo 16384 ;; exr) echo 8192 ;; png) echo 4096 ;; esac; }

for t in "${TARGETS[@]}"; do
  case $t in scene|gltf|exr|png) ;; *) echo "fuzz.sh: unknown target '$t' (scene, gltf, exr, png)" >&2; exit 2 ;; esac
done

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (run scripts/setup.sh)" >&2; exit 1; }
if [ ! -f "$BUILD/build.ninja" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$BUILD" -G Ninja -DMELDRT_CPU_ONLY=ON -DMELDRT_FUZZ=ON \
    -DMELDRT_BUILD_TESTS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" >/dev/null
fi
cmake --build "$BUILD" --target fuzz_all -j "${MELDRT_FUZZ_JOBS:-2}"

[ "${MELDRT_FUZZ_KEEP:-0}" = 1 ] || rm -rf "$WORK"
mkdir -p "$WORK"

# Fills $WORK/<t>/corpus with the seeds and the fixed regression inputs (not the KNOWN_OPEN
# ones: they still crash), runs the fuzzer, and records the result in $WORK/<t>/result.
run_target() {
  local t=$1 dir=$WORK/$1
  mkdir -p "$dir/corpus" "$dir/artifacts"
  rm -f "$dir/artifacts"/* "$dir/result"
  cp "$ROOT/tests/fuzz/corpus/$t"/* "$dir/corpus/"
  local reg=$ROOT/tests/fuzz/regressions/$t
  if [ -d "$reg" ]; then
    for f in "$reg"/*; do
      [ -f "$f" ] || continue
      local name; name=$(basename "$f")
      case $name in KNOWN_OPEN|README*|*.expect) continue ;; esac
      if [ -f "$reg/KNOWN_OPEN" ] && grep -qx "$name" <(sed 's/#.*//; s/[[:space:]]*$//' "$reg/KNOWN_OPEN"); then continue; fi
      cp "$f" "$dir/corpus/regression-$name"
    done
  fi
  local rc=0 start end
  start=$(date +%s)
  # The outer timeout only guards against a wedged process; libFuzzer stops itself.
  ( cd "$dir" && timeout -k 10 $((SECONDS_PER_TARGET + TIMEOUT + 120)) "$BUILD/fuzz/fuzz_$t" \
      -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb="$RSS_MB" -malloc_limit_mb="$MALLOC_MB" \
      -timeout="$TIMEOUT" "${SEED_ARGS[@]}" -max_len="$(max_len "$t")" -dict="$ROOT/tests/fuzz/dict/$t.dict" \
      -artifact_prefix="$dir/artifacts/" -print_final_stats=1 corpus ) >"$dir/log" 2>&1 || rc=$?
  end=$(date +%s)
  local execs; execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/log" | tail -1)
  local status=pass
  if [ "$rc" -ne 0 ] || [ -n "$(find "$dir/artifacts" -type f)" ]; then status=fail; fi
  echo "$status $((end - start)) ${execs:-0} $rc" >"$dir/result"
}

pids=()
for t in "${TARGETS[@]}"; do
  echo "fuzz.sh: fuzz_$t for ${SECONDS_PER_TARGET}s (log: $WORK/$t/log)"
  run_target "$t" &
  pids+=($!)
  if [ ${#pids[@]} -ge "$PARALLEL" ]; then wait "${pids[0]}"; pids=("${pids[@]:1}"); fi
done
for p in "${pids[@]}"; do wait "$p"; done

passed=0 failed=0
for t in "${TARGETS[@]}"; do
  status=fail secs=0 execs=0 rc=harness
  [ -f "$WORK/$t/result" ] && read -r status secs execs rc <"$WORK/$t/result"
  if [ "$status" = pass ]; then
    passed=$((passed + 1))
    echo "fuzz.sh: fuzz_$t passed: $execs inputs in ${secs}s"
  else
    failed=$((failed + 1))
    echo "fuzz.sh: fuzz_$t FAILED after ${secs}s, $execs inputs (exit status $rc)"
    grep -E "^==[0-9]+==ERROR|^SUMMARY|runtime error|deadly signal|ERROR: libFuzzer" "$WORK/$t/log" | head -5 | sed 's/^/  /'
    while IFS= read -r a; do
      echo "  reproducer: $a"
      echo "  replay:     $BUILD/fuzz/fuzz_$t $a"
    done < <(find "$WORK/$t/artifacts" -type f | sort)
    echo "  log: $WORK/$t/log"
  fi
done
echo "fuzz: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
