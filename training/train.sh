#!/usr/bin/env bash
# Trains ThermalPoint from scratch end to end and exports models/thermalpoint.onnx.
#
#   training/train.sh [--quick] [--data DIR] [--out RUN_DIR] [any option of thermalpoint.train]
#
# Resumable: rerun the same command after an interruption; it continues from RUN_DIR/ckpt.pt
# (pseudo-labels and the cached FPN noise set are reused). Seeded (--seed, default 7).
# Logs: RUN_DIR/train.log (messages) and RUN_DIR/losses.csv (stage,step,detector,descriptor).
#
# Default settings (explicit here; CPU budget <= 90 min on 2 cores). Measured 2026-12-13 with
# --threads 1, one round: stage 1 0.44 CPU-s/step, pseudo-labels ~4 CPU-min, stage 2 0.22
# CPU-s/step, ~32 CPU-min in all; 80.6 min wall on the shared machine at load 5-10. 2026-12-25,
# --threads 2 on a loaded machine: round 1 23 min, each further round ~8 min, ~47 min for four
# (summed from separate runs; models/thermalpoint.md):
#   stage 1: 3000 steps x batch 16 synthetic shapes, 120x160 crops, detector loss (Eq. 1)
#   pseudo-labels: homographic adaptation (24 homographies) + 150 SIFT points per real frame
#   stage 2: 1500 steps x 8 pairs (6 real, 2 synthetic), detector + 0.02 x descriptor loss,
#   in 4 rounds: each round after the first relabels the real frames by homographic adaptation
#   of the previous round's model and trains 1500 steps more (SuperPoint's iteration; rep (a)
#   0.545 -> 0.598 -> 0.610 -> 0.616 over the rounds, models/thermalpoint.md)
#   (the hinge loss is ~0.5 against ~0.02 for Eq. 1: at weight 1 it dominates the gradients of
#   the shared encoder; SuperPoint also weights it down, by 1e-4; see models/thermalpoint.md)
# Simulator renders can join the real frames in stage 2: --sim-data DIR (a `tptio simulate`
# output; repeatable). Not in the default: they did not help here (models/thermalpoint.md).
# Trade-off: 120x160 crops (15x20 cells) instead of full frames keep a step under 0.5 s; the
# network is fully convolutional so it runs at any size (multiples of 8) afterwards. A GPU
# (CUDA is not used by this CPU script) could afford 240x320 crops and 10x the steps.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PY="${PYTHON:-/usr/bin/python3}"
DATA="${TPTIO_THERMAL_DATA:-$ROOT/../shared/data/flir_adas_16bit}"
OUT="$HERE/runs/default"
EXPORT="$ROOT/models/thermalpoint.onnx"
ARGS=()
QUICK=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --data) DATA="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --export) EXPORT="$2"; shift 2 ;;
    --quick) QUICK=1; ARGS+=("--quick"); shift ;;
    *) ARGS+=("$1"); shift ;;
  esac
done
if [[ $QUICK == 1 && "$OUT" == "$HERE/runs/default" ]]; then OUT="$HERE/runs/quick"; fi
if [[ $QUICK == 1 && "$EXPORT" == "$ROOT/models/thermalpoint.onnx" ]]; then EXPORT="$OUT/thermalpoint.onnx"; fi
mkdir -p "$OUT" "$(dirname "$EXPORT")"
OUT="$(cd "$OUT" && pwd)"
EXPORT="$(cd "$(dirname "$EXPORT")" && pwd)/$(basename "$EXPORT")"
DATA="$(cd "$DATA" 2>/dev/null && pwd || echo "$DATA")"
cd "$HERE"
DEFAULTS=(--seed 7 --width base --crop 120x160 --stage1-steps 3000 --stage2-steps 1500 --batch 16
          --real-fraction 0.75 --lr 1e-3 --det-loss logistic --pos-weight 1 --desc-weight 0.02
          --homographies 24 --rounds 4 --threads 2)
exec nice -n 10 "$PY" -m thermalpoint.train "${DEFAULTS[@]}" --data "$DATA" --out "$OUT" --export "$EXPORT" "${ARGS[@]}"
