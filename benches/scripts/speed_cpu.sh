#!/usr/bin/env bash
# CPU time per training step and per forecast, candle against the PyTorch reference, for a
# loaded machine where wall-clock benches mostly measure the other processes: candle's
# `train_steps` and `forecasts` examples under `perf stat -e task-clock` (CPU ms of the
# process, setup and warm-up included, so slightly high), PyTorch's own process CPU time per
# step. Single-threaded configurations only (the CPU time of a spinning thread pool says
# little). ROUNDS times (default 2), interleaved.
#
# With `inference` as the second argument, only the forecasts: both backbones on the host pass
# and through candle's graph (the reference), each with its setup alone (0 calls) to subtract,
# and PyTorch's forward pass of one case with its three plans.
#
# usage: benches/scripts/speed_cpu.sh [ROUNDS] [inference] > speed_cpu.log
set -euo pipefail
rounds=${1:-2}
cargo build --release -p predictor --example train_steps --example forecasts 2> /dev/null
bin=${CARGO_TARGET_DIR:-target}/release/examples
cpu() { perf stat -e task-clock "$@" 2>&1 | grep -E "steps|calls|task-clock"; }
if [ "${2:-}" = inference ]; then
  for round in $(seq "$rounds"); do
    echo "=== round $round, $(date -u +%FT%TZ), $(uptime | sed 's/.*load/load/')"
    for pass in host graph; do
      echo "candle paper $pass setup (100 calls):"; cpu "$bin/forecasts" 0 paper "$pass"
      echo "candle paper $pass (20,100 calls):"; cpu "$bin/forecasts" 20000 paper "$pass"
      echo "candle vector $pass setup (100 calls):"; cpu "$bin/forecasts" 0 vector "$pass"
      echo "candle vector $pass (3,100 calls):"; cpu "$bin/forecasts" 3000 vector "$pass"
    done
    python3 benches/pytorch/tip_train_step.py --forward-only --batch 1 --threads 1 --steps 2000 --warmup 200 --repeats 2
    python3 benches/pytorch/vector_train_step.py --forward-only --batch 1 --threads 1 --steps 300 --warmup 30 --repeats 2
  done
  exit 0
fi
for round in $(seq "$rounds"); do
  echo "=== round $round, $(date -u +%FT%TZ), $(uptime | sed 's/.*load/load/')"
  echo "candle batch 32 (305 steps):"; cpu "$bin/train_steps" 300 32 16 1
  echo "candle batch 96 (155 steps):"; cpu "$bin/train_steps" 150 96 16 1
  echo "candle forecasts (20,100 calls):"; cpu "$bin/forecasts" 20000
  python3 benches/pytorch/tip_train_step.py --batch 32 --threads 1 --steps 200 --repeats 2
  python3 benches/pytorch/tip_train_step.py --batch 96 --threads 1 --steps 100 --repeats 2
  # The vector backbone: the setup alone (0 steps, 100 calls) is measured too, to be
  # subtracted.
  echo "candle vector setup (0 steps):"; cpu "$bin/train_steps" 0 32 16 1 vector
  echo "candle vector batch 32 (45 steps):"; cpu "$bin/train_steps" 40 32 16 1 vector
  echo "candle vector batch 96 (25 steps):"; cpu "$bin/train_steps" 20 96 16 1 vector
  echo "candle vector forecasts (100 calls):"; cpu "$bin/forecasts" 0 vector
  echo "candle vector forecasts (3,100 calls):"; cpu "$bin/forecasts" 3000 vector
  python3 benches/pytorch/vector_train_step.py --batch 32 --threads 1 --steps 40 --repeats 2
  python3 benches/pytorch/vector_train_step.py --batch 96 --threads 1 --steps 20 --repeats 2
done
