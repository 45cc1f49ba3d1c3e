#!/usr/bin/env bash
# Issue 16's study: TAP and TIP trained for the pdm planner (sim train --planner pdm) over
# seeds and alphas, then one closed-loop run (sim run --closed-loop --planner pdm) and one
# open-loop run (sim proposals) of every model beside log, blind and cv on the same cases, and
# the tables (scripts/closed_loop_tables.py study), the rank correlation and its scatter.
#
#   scripts/closed_loop_study.sh SIM OUT_DIR
#
# Sizes from the environment (defaults: the committed study's budget): SEEDS ("0 1 2"),
# ALPHAS ("5 20 80"), TRAIN (2000 cases), VALIDATION (500), EPOCHS (8), CASES (500 evaluation
# cases), OTHERS (log), BACKBONE (paper), BACKGROUND (0 background vehicles per scenario, in
# training and evaluation: the others that OTHERS moves). Models go to OUT_DIR/models (not
# committed).
set -euo pipefail
sim=$1
out=$2
seeds=${SEEDS:-0 1 2}
alphas=${ALPHAS:-5 20 80}
train=${TRAIN:-2000}
validation=${VALIDATION:-500}
epochs=${EPOCHS:-8}
cases=${CASES:-500}
others=${OTHERS:-log}
backbone=${BACKBONE:-paper}
background=(--background-agents "${BACKGROUND:-0}")
mkdir -p "$out/models"
predictors=(--predictor log --predictor blind --predictor cv)
for s in $seeds; do
  for a in 0 $alphas; do
    if [ "$a" = 0 ]; then m="$out/models/tap-s$s.safetensors"; else m="$out/models/tip-a$a-s$s.safetensors"; fi
    if [ ! -f "$m" ]; then
      start=$(date +%s)
      "$sim" train --planner pdm --others "$others" --backbone "$backbone" --reactor idm \
        --alpha "$a" --seed "$s" --train-cases "$train" --validation-cases "$validation" \
        --epochs "$epochs" "${background[@]}" --out "$m" 2> "$m.log"
      echo "trained $m in $(( $(date +%s) - start )) s" >&2
    fi
    if [ "$a" = 0 ]; then predictors+=(--predictor "tap:$m"); else predictors+=(--predictor "tip:$m"); fi
  done
done
"$sim" run --closed-loop --planner pdm --others "$others" --reactor idm --seed 0 \
  --default-cases "$cases" "${background[@]}" "${predictors[@]}" --out "$out/closed.json" \
  > "$out/closed.txt"
"$sim" proposals --others "$others" --reactor idm --seed 0 --default-cases "$cases" "${background[@]}" \
  "${predictors[@]}" --out "$out/open.json" --closed "$out/closed.json" \
  --figure "$out/open_vs_closed.svg" > "$out/open.txt"
python3 "$(dirname "$0")/closed_loop_tables.py" study "$out/closed.json" "$out/open.json" "$out/tables.md"
