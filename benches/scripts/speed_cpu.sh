#!/usr/bin/env bash
# CPU time per training step and per forecast, candle against the PyTorch reference, for a
# loaded machine where wall-clock benches mostly measure the other processes: candle's
# `train_steps` and `forecasts` examples under `perf stat -e task-clock` (CPU ms of the
# process, setup and warm-up included, so slightly high), PyTorch's own process CPU time per
# step. Single-threaded configurations only (the CPU time of a spinning thread pool says
# little). ROUNDS times (default 2), interleaved.
#
# usage: benches/scripts/speed_cpu.sh [ROUNDS] > speed_cpu.log
set -euo pipefail
rounds=${1:-2}
cargo build --release -p predictor --example train_steps --example forecasts 2> /dev/null
bin=${CARGO_TARGET_DIR:-target}/release/examples
cpu() { perf stat -e task-clock "$@" 2>&1 | grep -E "steps|calls|task-clock"; }
for round in $(seq "$rounds"); do
  echo "=== round $round, $(date -u +%FT%TZ), $(uptime | sed 's/.*load/load/')"
  echo "candle batch 32 (305 steps):"; cpu "$bin/train_steps" 300 32 16 1
  echo "candle batch 96 (155 steps):"; cpu "$bin/train_steps" 150 96 16 1
  echo "candle forecasts (20,100 calls):"; cpu "$bin/forecasts" 20000
  python3 benches/pytorch/tip_train_step.py --batch 32 --threads 1 --steps 200 --repeats 2
  python3 benches/pytorch/tip_train_step.py --batch 96 --threads 1 --steps 100 --repeats 2
done
