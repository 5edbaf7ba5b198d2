#!/usr/bin/env bash
# ctest entry for the Python training package tests (tests/training/*.py, including a --quick
# end-to-end training run that exports an ONNX model). Exit 77 (ctest: skipped) when the Python
# interpreter lacks torch / numpy / cv2, e.g. on a machine without Debian's python3-torch.
#   tests/training/run_training_tests.sh [PYTHON]     (default /usr/bin/python3)
set -uo pipefail
PY="${1:-/usr/bin/python3}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if ! "$PY" -c "import torch, numpy, cv2" >/dev/null 2>&1; then
  echo "skipped: $PY cannot import torch, numpy and cv2 (install python3-torch python3-numpy python3-opencv)"
  exit 77
fi
cd "$HERE/../.."
OMP_NUM_THREADS=1 exec nice -n 5 "$PY" -m unittest discover -s tests/training -p "test_*.py" -v
