#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/, clang, ASan + UBSan, only the libraries they need) in
# build/fuzz and runs each one for a bounded time from its committed seed corpus
# (fuzz/corpus/<harness>/), two at a time. Fails when any harness reports a finding: a crash, an
# exception other than tptio::InputError, a sanitizer report, a leak, a timeout or out-of-memory.
#
# Usage: scripts/fuzz.sh [SECONDS_PER_HARNESS] [HARNESS...]   (default 25 s, every harness)
#   TPTIO_FUZZ_BUILD_DIR  build folder (default build/fuzz)
#   TPTIO_FUZZ_JOBS       harnesses run at once (default 2)
# Inputs the fuzzer finds go to BUILD/fuzz-out/<harness>/corpus (never into the repository);
# a finding is saved as BUILD/fuzz-out/<harness>/crash-*|leak-*|timeout-*|oom-*, and
# `BUILD/fuzz/<harness> FILE` replays it (DEVELOPERS.md, "Sanitizers and fuzzing").
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-25}
[ $# -gt 0 ] && shift
build=${TPTIO_FUZZ_BUILD_DIR:-build/fuzz}
jobs=${TPTIO_FUZZ_JOBS:-2}
all=(fuzz_euroc_csv fuzz_trajectory fuzz_calibration_yaml fuzz_image fuzz_rosbag)
if [ $# -gt 0 ]; then harnesses=("$@"); else harnesses=("${all[@]}"); fi

if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: clang++ not found (Debian: apt-get install clang libclang-rt-dev)" >&2
  exit 2
fi

start=$(date +%s)
cmake -S . -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" -DTPTIO_FUZZ=ON -DTPTIO_BUILD_TESTS=OFF -DTPTIO_BUILD_BENCH=OFF -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
cmake --build "$build" --target tptio_fuzzers -j2
echo "fuzz.sh: built in $(($(date +%s) - start)) s; ${#harnesses[@]} harnesses x ${seconds} s, $jobs at a time"

root=$(pwd)
# Findings stop the process (halt_on_error, UBSan fatal); leaks are reported at exit; only
# third-party leaks are suppressed (scripts/sanitizers/lsan.supp, each entry with its reason).
export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_init_order=1:symbolize=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$root/scripts/sanitizers/lsan.supp:print_suppressions=0"
# OpenCV logs every undecodable image at ERROR level; the harness checks the outcome itself.
export OPENCV_LOG_LEVEL=SILENT

run_one() {
  local h=$1 out="$root/$build/fuzz-out/$1"
  mkdir -p "$out/corpus"
  if [ ! -d "fuzz/corpus/$h" ]; then echo "fuzz.sh: no corpus fuzz/corpus/$h" >&2; return 2; fi
  # First corpus folder: where new inputs are written; the committed one is only read.
  if "$root/$build/fuzz/$h" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix="$out/" -print_final_stats=1 "$out/corpus" "fuzz/corpus/$h" >"$out/log.txt" 2>&1; then
    echo "fuzz.sh: $h: ok ($(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$out/log.txt" | grep -o '[0-9]*$') runs," \
         "$(grep -c . < <(ls "$out/corpus")) new inputs in $build/fuzz-out/$h/corpus)"
  else
    echo "fuzz.sh: $h: FINDING (log: $out/log.txt)" >&2
    grep -E "FINDING|ERROR: |SUMMARY: |runtime error|Test unit written to" "$out/log.txt" | head -20 >&2 || true
    tail -40 "$out/log.txt" >&2
    return 1
  fi
}
export -f run_one
export root build seconds

status=0
printf '%s\n' "${harnesses[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one "$@"' _ {} || status=1
echo "fuzz.sh: finished in $(($(date +%s) - start)) s"
if [ $status -ne 0 ]; then
  echo "fuzz.sh: findings above; replay one with: $build/fuzz/<harness> $build/fuzz-out/<harness>/crash-..." >&2
fi
exit $status
