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
# Tests left out under the sanitizers (they run in the release suite): none by default; see
# EXCLUDE below. Every excluded test must say why.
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
EXCLUDE=""

start=$(date +%s)
if [ -n "$build" ]; then
  cmake --preset asan -B "$build" -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
  cmake --build "$build" -j2
  test_dir=(--test-dir "$build")
else
  cmake --preset asan -DPython3_EXECUTABLE=/usr/bin/python3 >/dev/null
  cmake --build --preset asan
  test_dir=()
fi
built=$(date +%s)
echo "check_sanitizers.sh: asan build took $((built - start)) s"

exclude=()
[ -n "$EXCLUDE" ] && exclude=(-E "$EXCLUDE")
ctest --preset asan "${test_dir[@]}" "${exclude[@]}"
echo "check_sanitizers.sh: asan tests took $(($(date +%s) - built)) s (build + tests $(($(date +%s) - start)) s)"
