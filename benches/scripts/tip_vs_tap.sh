#!/usr/bin/env bash
# TIP against TAP on the default synthetic set, for both reactors and three seeds (issue: TIP and
# TAP in candle). Trains TAP (alpha 0) and TIP_P, TIP_Pa (alpha 20) for the planning tasks and
# TAP_W, TIP_W for warning, scores every planning model on both AUC-ROC_P and AUC-ROC_Pa, and the
# same models on the real mined pairs. Summarise with summarise_tip_vs_tap.py.
#
# usage: benches/scripts/tip_vs_tap.sh OUT_DIR [TRAIN_CASES EPOCHS EVAL_CASES]
set -euo pipefail
out=${1:?output folder}
train_cases=${2:-8000}
epochs=${3:-10}
eval_cases=${4:-20000}
sim=${SIM:-target/release/sim}
mkdir -p "$out"
"$sim" scenarios mine ../shared/womd --out "$out/real-pairs.tfrecord" > "$out/mine.txt"
for reactor in idm heuristic; do
  for seed in 0 1 2; do
    tag="$reactor-s$seed"
    train() { "$sim" train --reactor "$reactor" --seed "$seed" --train-cases "$train_cases" --epochs "$epochs" "$@" 2> >(grep -v '^tip\|^tap' >&2); }
    train --task planning --alpha 0 --out "$out/tap-$tag.safetensors"
    train --task planning --alpha 20 --out "$out/tipP-$tag.safetensors"
    train --task altruistic --alpha 20 --out "$out/tipPa-$tag.safetensors"
    train --task warning --alpha 0 --out "$out/tapW-$tag.safetensors"
    train --task warning --alpha 20 --out "$out/tipW-$tag.safetensors"
    planning=(--predictor "tap:$out/tap-$tag.safetensors" --predictor "tip:$out/tipP-$tag.safetensors" --predictor "tip:$out/tipPa-$tag.safetensors")
    warning=(--predictor "tap:$out/tapW-$tag.safetensors" --predictor "tip:$out/tipW-$tag.safetensors")
    for task in planning altruistic; do
      "$sim" run --task "$task" --reactor "$reactor" --seed "$seed" --default-cases "$eval_cases" "${planning[@]}" --out "$out/$task-$tag.json" > "$out/$task-$tag.txt"
      "$sim" run --task "$task" --reactor "$reactor" --seed "$seed" --data "$out/real-pairs.tfrecord" "${planning[@]}" --out "$out/real-$task-$tag.json" > "$out/real-$task-$tag.txt"
    done
    "$sim" run --task warning --reactor "$reactor" --seed "$seed" --default-cases "$eval_cases" "${warning[@]}" --out "$out/warning-$tag.json" > "$out/warning-$tag.txt"
    "$sim" run --task warning --reactor "$reactor" --seed "$seed" --data "$out/real-pairs.tfrecord" "${warning[@]}" --out "$out/real-warning-$tag.json" > "$out/real-warning-$tag.txt"
  done
done
