#!/usr/bin/env bash
# From nothing to the results table: record the expert's demonstrations on worlds/train.yaml, train
# the four shipped policies from those bags with the seeds they were shipped with, and evaluate
# them with the expert on worlds/test.yaml. The commands are the ones policies/README.md lists.
#   tools/reproduce.sh [OUT]          (make reproduce: OUT = outputs/reproduce)
# INSTALL=1 also copies the four policy.pt into ros2_ws/src/gail_footstep/policies/ (then `make build`).
set -euo pipefail
OUT=${1:-outputs/reproduce}
mkdir -p "$OUT"
t0=$(date +%s)
step() { echo "[reproduce] $(( $(date +%s) - t0 )) s: $*"; }

# The shipped policies' bags: `record` runs of the expert on worlds/train.yaml, in-process physics.
# Footstep mode: two runs of the 36 worlds from random starts (seeds 600, 700; record's default
# 400 s sim-time limit). Joint mode: v2 (seed 100, the suite's own starts, the 240 s limit its
# bags were recorded with then; see policies/README.md).
rec() { [ -f "$OUT/bags/$1/manifest.json" ] || gail-footstep record --suite worlds/train.yaml --out "$OUT/bags/$1" --via inproc "${@:2}"; }
step "record: the expert on worlds/train.yaml (3 runs, in-process physics)"
rec v7_600 --seed 600 --random-start
rec v7_700 --seed 700 --random-start
rec v2 --seed 100 --max-sim-time 240
BAGS="$OUT/bags/v7_600 $OUT/bags/v7_700"

# Each train command is the one the shipped policy came from (policies/README.md).
step "train: footstep BC"
gail-footstep train --bags $BAGS --algo bc --actor per_leg --bc-epochs 300 --out "$OUT/runs/bc" --seed 0
step "train: footstep GAIL (BC warm start, PPO generator in the fast env)"
# (the GAIL run reads the dataset the BC run wrote from the same bags: the same pairs, without reading the bags again)
gail-footstep train --bags "$OUT/runs/bc/dataset.npz" --algo gail --actor per_leg --bc-epochs 300 --iterations 10 --bc-coef 1.0 \
  --out "$OUT/runs/gail" --seed 0
step "train: joint BC"
gail-footstep train --bags "$OUT/bags/v2" --algo bc --action joint --out "$OUT/runs/bc-joint" --seed 0 --bc-epochs 10
step "train: joint GAIL"
gail-footstep train --bags "$OUT/runs/bc-joint/joint_dataset.npz" --algo gail --action joint --out "$OUT/runs/gail-joint" \
  --seed 0 --bc-epochs 10 --iterations 30

if [ "${INSTALL:-0}" = 1 ]; then
  for p in bc gail bc-joint gail-joint; do cp "$OUT/runs/$p/policy.pt" "ros2_ws/src/gail_footstep/policies/$p.pt"; done
  step "copied the four policies into ros2_ws/src/gail_footstep/policies/ (run make build)"
fi

step "results: expert + the four new policies on worlds/test.yaml"
gail-footstep results --suite worlds/test.yaml --out "$OUT/results" --heldout "$OUT/heldout_test" \
  --policies expert "$OUT/runs/gail/policy.pt" "$OUT/runs/bc/policy.pt" \
             "$OUT/runs/gail-joint/policy.pt" "$OUT/runs/bc-joint/policy.pt"
step "done: $OUT/results/results.md"
