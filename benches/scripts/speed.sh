#!/usr/bin/env bash
# Training and inference speed of the candle models against the PyTorch references of the same
# models (the paper's and the vector backbone), in one sitting: the criterion benches of
# predictor (train_step, inference) and benches/pytorch/{tip,vector}_train_step.py,
# interleaved, ROUNDS times (default 2), each preceded by the machine's load. Needs
# `pip install torch`.
#
# usage: benches/scripts/speed.sh [ROUNDS] > speed.log
set -euo pipefail
rounds=${1:-2}
load() { uptime | sed 's/.*load/load/'; }
for round in $(seq "$rounds"); do
  echo "=== round $round, $(date -u +%FT%TZ), $(load)"
  cargo bench -p predictor --bench train_step --bench inference 2>&1 |
    grep -E "^(train_step|inference)/|^ +(time|thrpt):" | grep -v "%"
  echo "--- pytorch, $(load)"
  python3 benches/pytorch/tip_train_step.py --batch 32 --threads 1 --steps 200 --repeats 2
  python3 benches/pytorch/tip_train_step.py --batch 96 --threads 1 --steps 100 --repeats 2
  python3 benches/pytorch/tip_train_step.py --batch 96 --threads 2 --steps 100 --repeats 2
  python3 benches/pytorch/vector_train_step.py --batch 32 --threads 1 --steps 50 --repeats 2
  python3 benches/pytorch/vector_train_step.py --batch 96 --threads 2 --steps 30 --repeats 2
  python3 benches/pytorch/tip_train_step.py --forward-only --batch 1 --threads 1 --steps 2000 --warmup 200 --repeats 2
  python3 benches/pytorch/vector_train_step.py --forward-only --batch 1 --threads 1 --steps 300 --warmup 30 --repeats 2
done
echo "=== end, $(date -u +%FT%TZ), $(load)"
