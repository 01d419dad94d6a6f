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

step "record: the expert on the 36 worlds of worlds/train.yaml (in-process physics, seed 100)"
[ -f "$OUT/bags/manifest.json" ] || gail-footstep record --suite worlds/train.yaml --out "$OUT/bags" --via inproc --seed 100

# Each train command is the one the shipped policy came from (policies/README.md).
step "train: footstep BC"
gail-footstep train --bags "$OUT/bags" --algo bc --out "$OUT/runs/bc" --seed 0 --no-tensorboard
step "train: footstep GAIL (BC warm start, PPO generator in the fast env)"
gail-footstep train --bags "$OUT/bags" --algo gail --out "$OUT/runs/gail" --seed 0 --no-tensorboard
step "train: joint BC"
gail-footstep train --bags "$OUT/bags" --algo bc --action joint --out "$OUT/runs/bc-joint" --seed 0 --no-tensorboard
step "train: joint GAIL"
gail-footstep train --bags "$OUT/bags" --algo gail --action joint --out "$OUT/runs/gail-joint" --seed 0 --no-tensorboard

if [ "${INSTALL:-0}" = 1 ]; then
  for p in bc gail bc-joint gail-joint; do cp "$OUT/runs/$p/policy.pt" "ros2_ws/src/gail_footstep/policies/$p.pt"; done
  step "copied the four policies into ros2_ws/src/gail_footstep/policies/ (run make build)"
fi

step "results: expert + the four new policies on worlds/test.yaml"
gail-footstep results --suite worlds/test.yaml --out "$OUT/results" --heldout "$OUT/heldout_test" \
  --policies expert "$OUT/runs/gail/policy.pt" "$OUT/runs/bc/policy.pt" \
             "$OUT/runs/gail-joint/policy.pt" "$OUT/runs/bc-joint/policy.pt"
step "done: $OUT/results/results.md"
