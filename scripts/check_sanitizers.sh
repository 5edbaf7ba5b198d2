#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer check (CI runs it after the release tests).
# Configures and builds the `asan` preset (build/asan: RelWithDebInfo, -fsanitize=address,undefined,
# -fno-omit-frame-pointer, UBSan findings fatal via -fno-sanitize-recover) and runs the test suite
# under it with `ctest --preset asan`. The sanitizer options (halt on the first report, leak
# check at exit, third-party leak suppressions in scripts/sanitizers/lsan.supp) are set by that
# test preset, so a plain `ctest --preset asan` behaves the same.
#
# Usage: scripts/check_sanitizers.sh [--build-dir DIR]   (DIR instead of build/asan)
#
# Tests left out under the sanitizers (they still run in the release suite): see EXCLUDE below,
# each with its reason.
set -euo pipefail
cd "$(dirname "$0")/.."

build=""
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build="$2"; shift ;;
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    *) echo "check_sanitizers.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

# ctest -E regex of the tests not run under the sanitizers, and why:
#  * Odometry.{DemoSequenceReachesAccuracy,MovingStartInitializesDynamically,
#    NucFreezesBreakNeitherTrackingNorEstimation}, OdometryFaults.InjectedFaultsKeepTheErrorBounded:
#    20-s simulated sequences through the whole pipeline, ~12 s each in Release but 2-3 min each
#    under ASan (together ~85 % of the sanitizer test time). The same code paths run under the
#    sanitizers in the short integration tests: Estimator.* (backend on synthetic data) and the
#    tests/app suites (Cli, BadInput, RunOutputs: `tptio run` on small sequences, instrumented).
#  * training.python: the Python training package (no C++ to instrument), run by the release suite.
#  * RunOutputs.RealtimeModeVideoAndPngFramesWithoutFfmpeg: real-time mode drops frames when the
#    pipeline is slower than the recorded rate, which it is under ASan (asserts a frame count).
EXCLUDE='^(Odometry\.(DemoSequenceReachesAccuracy|MovingStartInitializesDynamically|NucFreezesBreakNeitherTrackingNorEstimation)'
EXCLUDE+='|OdometryFaults\.InjectedFaultsKeepTheErrorBounded|RunOutputs\.RealtimeModeVideoAndPngFramesWithoutFfmpeg|training\.python)$'

start=$(date +%s)
if [ -n "$build" ]; then
  cmake --preset asan -B "$build" -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
  cmake --build "$build" -j2
else
  cmake --preset asan -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
  cmake --build --preset asan
fi
built=$(date +%s)
echo "check_sanitizers.sh: asan build took $((built - start)) s"

if [ -n "$build" ]; then
  # ctest ignores --test-dir with a preset: same settings and environment as the asan test
  # preset (CMakePresets.json), spelled out.
  ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_init_order=1:halt_on_error=1" \
  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
  LSAN_OPTIONS="suppressions=$(pwd)/scripts/sanitizers/lsan.supp:print_suppressions=0" \
    ctest --test-dir "$build" --output-on-failure -j2 --timeout 900 -E "$EXCLUDE"
else
  ctest --preset asan -E "$EXCLUDE"
fi
echo "check_sanitizers.sh: asan tests took $(($(date +%s) - built)) s (build + tests $(($(date +%s) - start)) s)"
