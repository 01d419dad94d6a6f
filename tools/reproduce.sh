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

# The shipped policies' bags: `record` runs of the expert on worlds/train.yaml, in-process physics
# (v3, v4 from random starts). Footstep mode uses v2 + v3 + v4 (its first 20 worlds: the run the
# shipped policies came from went on to 31; see policies/README.md); joint mode uses v2.
PY=${PY:-.venv/bin/python}
first_worlds() { "$PY" -c "import sys,yaml; print(' '.join(w['name'] for w in yaml.safe_load(open('worlds/train.yaml'))['worlds'][:int(sys.argv[1])]))" "$1"; }
# --max-sim-time 240: the limit these bags were recorded with (record's default was 240 s then).
rec() { [ -f "$OUT/bags/$1/manifest.json" ] || gail-footstep record --suite worlds/train.yaml --out "$OUT/bags/$1" --via inproc --max-sim-time 240 "${@:2}"; }
step "record: the expert on worlds/train.yaml (3 runs, in-process physics)"
rec v2 --seed 100
rec v3 --seed 200 --random-start --episodes 2 --worlds $(first_worlds 2)
rec v4_20 --seed 300 --random-start --worlds $(first_worlds 20)
BAGS="$OUT/bags/v2 $OUT/bags/v3 $OUT/bags/v4_20"

# Each train command is the one the shipped policy came from (policies/README.md).
step "train: footstep BC"
gail-footstep train --bags $BAGS --algo bc --actor per_leg --bc-epochs 400 --out "$OUT/runs/bc" --seed 0
step "train: footstep GAIL (BC warm start, PPO generator in the fast env)"
gail-footstep train --bags $BAGS --algo gail --actor per_leg --bc-epochs 400 --iterations 20 --bc-coef 1.0 \
  --out "$OUT/runs/gail" --seed 0 --stop-after 410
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
