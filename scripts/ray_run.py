#!/usr/bin/env python3
"""Run a `sim run` as N shards on Ray, then merge them into the single run's results file; or
train a `sim sweep`'s models as N shards, then score them.

Each shard is one Ray task of one CPU that runs `sim run SIM_ARGS --shard I/N` in a scratch
folder of its node (with RAYON_NUM_THREADS=1: one thread per CPU asked for; results do not
depend on it) and returns the shard file's bytes; a task that fails (sim exits non-zero, or
its worker dies) is retried up to --max-retries times. The driver writes the shard files to
--work-dir and runs `sim merge` on them, which refuses an incomplete set, so the results file
is written only when every shard is in, and it is byte for byte what the single-process
`sim run SIM_ARGS --out F` writes.

With --sweep, SIM_ARGS are `sim sweep`'s and F is the sweep's folder, which every node must
see (shared storage): task I runs `sim sweep SIM_ARGS --out F --shard I/N`, training models
I, I + N, ... of the sweep's list into F/models (N = the model count: one task per model);
then the driver runs `sim sweep SIM_ARGS --out F --trained`, which refuses missing models by
name, reuses every checkpoint, scores them and writes the tables.

The cluster: --local-workers W starts one on this machine (a head without CPUs and W one-CPU
nodes, ray.cluster_utils.Cluster, on loopback) for tests and laptops; --address A joins an
existing one (`ray start --head` on one machine, `ray start --address HEAD:6379` on the
others), whose nodes need the sim binary at the same path (--sim).

Test hook: TIPSIM_RAY_KILL_FIRST=I:PATH makes the first attempt of shard I kill its own Ray
worker (SIGKILL) while its sim runs, after creating PATH; the retry finds PATH and runs to the
end. The tests use it to check that a killed worker's task is retried (PATH must be on a
filesystem that every node sees: a local cluster's).

Usage: scripts/ray_run.py [--sweep] --shards N --out F [--local-workers W | --address A]
           [--sim PATH] [--max-retries R] [--work-dir D] -- SIM_ARGS...
Needs: scripts/requirements-ray.txt (scripts/ray_venv.sh builds a venv of it).
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ray

KILL_HOOK = "TIPSIM_RAY_KILL_FIRST"


def parse_args(argv):
    parser = argparse.ArgumentParser(
        description="Run `sim run` as N shards on Ray and merge them (scripts/ray_run.py).",
        usage="%(prog)s --shards N --out F [--local-workers W | --address A] -- SIM_ARGS...",
    )
    parser.add_argument("--shards", type=int, required=True, help="shards (Ray tasks), N >= 1")
    parser.add_argument(
        "--out", type=Path, required=True, help="the merged results file (--sweep: its folder)"
    )
    parser.add_argument(
        "--sweep", action="store_true", help="SIM_ARGS are `sim sweep`'s: train its models in shards"
    )
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--local-workers", type=int, help="start a local cluster of W one-CPU nodes")
    where.add_argument("--address", help="join this Ray cluster (e.g. HEAD:6379, or auto)")
    parser.add_argument(
        "--sim",
        default=os.environ.get("TIPSIM_SIM", shutil.which("sim") or "sim"),
        help="the sim binary, at this path on every node [default: $TIPSIM_SIM, else sim on PATH]",
    )
    parser.add_argument("--max-retries", type=int, default=3, help="retries of a failed shard")
    parser.add_argument(
        "--work-dir", type=Path, help="where the shard files go [default: OUT's name + .shards/]"
    )
    parser.add_argument("sim_args", nargs="*", help="after --: the arguments of `sim run` (sweep)")
    args = parser.parse_args(argv)
    if args.shards < 1:
        parser.error(f"--shards {args.shards}: at least 1")
    if args.local_workers is not None and args.local_workers < 1:
        parser.error(f"--local-workers {args.local_workers}: at least 1")
    for flag in ("--shard", "--out"):
        if any(a == flag or a.startswith(flag + "=") for a in args.sim_args):
            parser.error(f"{flag} is the driver's: leave it out of SIM_ARGS")
    return args


def kill_hook(shard):
    """The marker path when this attempt of `shard` must kill its worker (TIPSIM_RAY_KILL_FIRST)."""
    hook = os.environ.get(KILL_HOOK)
    if not hook:
        return None
    index, _, marker = hook.partition(":")
    if int(index) != shard or not marker or os.path.exists(marker):
        return None
    return marker


@ray.remote(num_cpus=1)
def run_shard(sim, sim_args, shard, shards, kill_marker, sweep_dir=None):
    """`sim run SIM_ARGS --shard I/N` in a scratch folder: the shard file's bytes; with
    `sweep_dir`, `sim sweep SIM_ARGS --out SWEEP_DIR --shard I/N`: nothing (the checkpoints are
    in SWEEP_DIR/models)."""
    with tempfile.TemporaryDirectory(prefix=f"tipsim-shard-{shard}-") as scratch:
        out = os.path.join(scratch, "shard.json")
        if sweep_dir is None:
            command = [sim, "run", *sim_args, "--shard", f"{shard}/{shards}", "--out", out]
        else:
            command = [sim, "sweep", *sim_args, "--out", sweep_dir, "--shard", f"{shard}/{shards}"]
        env = {**os.environ, "RAYON_NUM_THREADS": "1"}
        child = subprocess.Popen(
            command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env
        )
        if kill_marker and not os.path.exists(kill_marker):
            # The test hook: die hard mid-task, as a node that goes away would.
            time.sleep(0.5)
            Path(kill_marker).touch()
            child.kill()
            os.kill(os.getpid(), signal.SIGKILL)
        _, stderr = child.communicate()
        if child.returncode != 0:
            raise RuntimeError(
                f"shard {shard}/{shards}: {' '.join(command)} exited {child.returncode}: "
                + stderr.decode(errors="replace").strip()
            )
        return None if sweep_dir is not None else Path(out).read_bytes()


def start_local_cluster(workers):
    """A head without CPUs and `workers` one-CPU nodes on this machine."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(
        initialize_head=True,
        head_node_args={"num_cpus": 0, "include_dashboard": False},
    )
    for _ in range(workers):
        cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    return cluster


def main(argv):
    args = parse_args(argv)
    sim = shutil.which(args.sim) or args.sim
    if not os.path.exists(sim):
        sys.exit(f"ray_run.py: no sim binary at {args.sim} (--sim or TIPSIM_SIM)")
    sim = os.path.abspath(sim)
    work = args.work_dir or args.out.with_name(args.out.name + ".shards")
    sweep_dir = str(args.out.resolve()) if args.sweep else None
    if args.sweep:
        args.out.mkdir(parents=True, exist_ok=True)
    else:
        work.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    cluster = None
    if args.local_workers is not None:
        cluster = start_local_cluster(args.local_workers)
        ray.init(address=cluster.address, log_to_driver=False)
    else:
        ray.init(address=args.address, log_to_driver=False)
    try:
        ready = time.monotonic()
        task = run_shard.options(max_retries=args.max_retries, retry_exceptions=True)
        pending = [
            task.remote(sim, args.sim_args, i, args.shards, kill_hook(i), sweep_dir)
            for i in range(args.shards)
        ]
        paths = []
        for i, result in enumerate(pending):
            shard_bytes = ray.get(result)
            if shard_bytes is not None:
                path = work / f"shard-{i}-of-{args.shards}.json"
                path.write_bytes(shard_bytes)
                paths.append(path)
        ran = time.monotonic()
    finally:
        ray.shutdown()
        if cluster is not None:
            cluster.shutdown()
    if args.sweep:
        last = [sim, "sweep", *args.sim_args, "--out", sweep_dir, "--trained"]
    else:
        last = [sim, "merge", *map(str, paths), "--out", str(args.out)]
    merged = subprocess.run(last)
    if merged.returncode != 0:
        sys.exit(f"ray_run.py: {' '.join(last[:2])} exited {merged.returncode}")
    print(
        f"ray_run.py: {args.shards} shards: cluster {ready - started:.1f} s, "
        f"shards {ran - ready:.1f} s, {'scoring' if args.sweep else 'merge'} "
        f"{time.monotonic() - ran:.1f} s",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main(sys.argv[1:])
