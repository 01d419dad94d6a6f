#!/usr/bin/env bash
# From nothing to the results table: record the expert's demonstrations on worlds/train.yaml, train
# the shipped policies from those demonstrations with the seeds they were shipped with, and evaluate
# them with the expert on worlds/test.yaml. The commands are the ones policies/README.md lists.
#   tools/reproduce.sh [OUT]          (make reproduce: OUT = outputs/reproduce)
# INSTALL=1 also copies the five policy.pt into ros2_ws/src/gail_footstep/policies/ (then `make build`).
set -euo pipefail
OUT=${1:-outputs/reproduce}
mkdir -p "$OUT"
t0=$(date +%s)
step() { echo "[reproduce] $(( $(date +%s) - t0 )) s: $*"; }

# Footstep mode: the expert in physics from random starts (72 episodes of worlds/train.yaml), BC on
# them, one DAgger round in physics (the BC policy drives 70 % of the sets, the expert labels every
# state), then BC, GAIL and the null control on both folders (policies/README.md).
col() { [ -f "$OUT/data/$1/collect.json" ] && [ "$(ls "$OUT/data/$1/episodes" | wc -l)" -ge "$2" ] || \
  gail-footstep collect --suite worlds/train.yaml --out "$OUT/data/$1" --random-start --jobs 2 "${@:3}"; }
step "collect: the expert on worlds/train.yaml (2 episodes per world, in-process physics)"
col expert_a 72 --episodes 2 --seed 11
step "train: footstep BC on the expert"
gail-footstep train --algo bc --bags "$OUT/data/expert_a" --out "$OUT/runs/bc_a" --bc-epochs 100 --seed 0
step "collect: DAgger round 1 (the BC policy drives, beta 0.3)"
col dagger_1 36 --episodes 1 --seed 21 --policy "$OUT/runs/bc_a/policy.pt" --beta 0.3
DATA="$OUT/data/expert_a $OUT/data/dagger_1"
step "train: footstep BC, GAIL (BC warm start, PPO generator in the fast env), the null control"
gail-footstep train --algo bc --bags $DATA --out "$OUT/runs/bc" --bc-epochs 100 --seed 0
gail-footstep train --algo gail --bags $DATA --out "$OUT/runs/gail" --bc-epochs 100 --iterations 10 --bc-coef 1.0 --seed 0
mkdir -p "$OUT/runs/null"
[ -f "$OUT/runs/null/policy.pt" ] || gail-footstep null-policy --bags $DATA --out "$OUT/runs/null/policy.pt"

# Joint mode: v2 (seed 100, the suite's own starts, the 240 s limit its bags were recorded with;
# see policies/README.md).
rec() { [ -f "$OUT/bags/$1/manifest.json" ] || gail-footstep record --suite worlds/train.yaml --out "$OUT/bags/$1" --via inproc "${@:2}"; }
step "record: the expert on worlds/train.yaml for joint mode (in-process physics)"
rec v2 --seed 100 --max-sim-time 240

step "train: joint BC"
gail-footstep train --bags "$OUT/bags/v2" --algo bc --action joint --out "$OUT/runs/bc-joint" --seed 0 --bc-epochs 10
step "train: joint GAIL"
gail-footstep train --bags "$OUT/runs/bc-joint/joint_dataset.npz" --algo gail --action joint --out "$OUT/runs/gail-joint" \
  --seed 0 --bc-epochs 10 --iterations 30

if [ "${INSTALL:-0}" = 1 ]; then
  for p in bc gail null bc-joint gail-joint; do cp "$OUT/runs/$p/policy.pt" "ros2_ws/src/gail_footstep/policies/$p.pt"; done
  step "copied the five policies into ros2_ws/src/gail_footstep/policies/ (run make build)"
fi

step "results: every row of the README's table on worlds/test.yaml, the new policies"
P="$OUT/runs"
gail-footstep results --suite worlds/test.yaml --out "$OUT/results" --heldout "$OUT/heldout_test" \
  --runs "$P/gail/policy.pt:none" "$P/bc/policy.pt:none" "$P/null/policy.pt:none" \
         "$P/gail/policy.pt:verifier" "$P/bc/policy.pt:verifier" "$P/null/policy.pt:verifier" expert
step "done: $OUT/results/results.md"
