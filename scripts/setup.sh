#!/usr/bin/env bash
# Installs every Debian 12 package tptio needs (only those missing), then configures and builds
# the Release preset. Usage: scripts/setup.sh [--no-build] [--preset NAME]
set -euo pipefail
cd "$(dirname "$0")/.."

preset=release
build=1
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) build=0 ;;
    --preset) preset="$2"; shift ;;
    -h|--help) sed -n 2,3p "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done

# Build tools and C++ libraries, clang + its runtimes (libFuzzer harnesses, scripts/fuzz.sh; llvm
# for llvm-symbolizer in sanitizer reports), then the Python side (training, tests of the training package).
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libceres-dev libopencv-dev libyaml-cpp-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  librosbag-storage-dev libsensor-msgs-dev
  ffmpeg chromium
  clang libclang-rt-dev llvm
  python3 python3-numpy python3-opencv python3-torch
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup.sh: installing ${#missing[@]} Debian packages: ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup.sh: all Debian packages present"
fi

if [ "$build" -eq 1 ]; then
  cmake --preset "$preset" -DPython3_EXECUTABLE=/usr/bin/python3
  cmake --build --preset "$preset"
fi
