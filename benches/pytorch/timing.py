"""The timing loop of the PyTorch references (tip_train_step.py, vector_train_step.py)."""

import time


def timed(step, args):
    """The best wall and process CPU time per call of `step` (s) over `args.repeats` runs of
    `args.steps` calls after `args.warmup`."""
    best, best_cpu = float("inf"), float("inf")
    for _ in range(args.repeats):
        for _ in range(args.warmup):
            step()
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(args.steps):
            step()
        best = min(best, (time.perf_counter() - start) / args.steps)
        best_cpu = min(best_cpu, (time.process_time() - start_cpu) / args.steps)
    return best, best_cpu
