#!/usr/bin/env python3
"""Tables of closed-loop results.json files, as results/closed_loop.md shows them.

  closed_loop_tables.py table RESULTS.json...       one markdown table per file
  closed_loop_tables.py paired RESULTS.json A B     A - B over the same rollouts: score,
                                                    at-fault collision, collision, with a
                                                    percentile bootstrap 95% interval
                                                    (1,000 resamples, numpy seed 0)
"""
import json
import sys

import numpy as np

NAMES = {"log": "oracle (log)", "aggressive": "always-aggressive"}


def name(p):
    return NAMES.get(p, p)


def ci(c, s=1.0, digits=3):
    return f"[{c[0] * s:.{digits}f}, {c[1] * s:.{digits}f}]"


def table(path):
    d = json.load(open(path))
    skipped = ", ".join(f"{k} {v}" for k, v in d["skipped"].items()) or "none"
    out = [
        f"`{path}`: {d['cases']} rollouts, `--planner {d['planner']} --others {d['others']}`, "
        f"skipped: {skipped}.",
        "",
        "| predictor | score [95% CI] | at-fault % [95% CI] | at-fault % of avoidable | "
        "collisions % [95% CI] | unavoidable | ego progress (m) | dynamic minADE (m) | "
        "Δscore vs oracle [95% CI] | Δat-fault pp vs oracle [95% CI] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in d["runs"]:
        a, v = r["aggregates"], r["vs_oracle"]
        dyn = "-" if a["dynamic"] is None else f"{a['dynamic']['min_ade_m']:.2f}"
        if v:
            ds = f"{v['score']['mean']:+.3f} {ci(v['score']['ci95'])}"
            df = (
                f"{100 * v['at_fault_collision_rate']['mean']:+.2f} "
                f"{ci(v['at_fault_collision_rate']['ci95'], 100, 2)}"
            )
        else:
            ds = df = "-"
        out.append(
            f"| {name(r['predictor'])} | {a['score_mean']:.3f} {ci(a['score_ci95'])} | "
            f"{100 * a['at_fault_collision_rate']:.2f} "
            f"{ci(a['at_fault_collision_rate_ci95'], 100, 2)} | "
            f"{100 * a['at_fault_collision_rate_avoidable']:.2f} | "
            f"{100 * a['collision_rate']:.2f} {ci(a['collision_rate_ci95'], 100, 2)} | "
            f"{a['unavoidable']} | {a['mean_ego_progress_m']:.1f} | {dyn} | {ds} | {df} |"
        )
    return "\n".join(out)


def paired(path, a, b):
    runs = {r["predictor"]: r["rollouts"] for r in json.load(open(path))["runs"]}
    ra, rb = runs[a], runs[b]
    assert [r["case_id"] for r in ra] == [r["case_id"] for r in rb], "different cases"
    idx = np.random.default_rng(0).integers(0, len(ra), (1000, len(ra)))
    for key, f in [
        ("score", lambda r: r["score"]),
        ("at_fault", lambda r: float(r["at_fault_collision"])),
        ("collided", lambda r: float(r["collided"])),
    ]:
        x = np.array([f(r) for r in ra]) - np.array([f(r) for r in rb])
        m = x[idx].mean(axis=1)
        lo, hi = np.percentile(m, 2.5), np.percentile(m, 97.5)
        print(f"{a} - {b} {key}: {x.mean():+.4f} [{lo:+.4f}, {hi:+.4f}]")


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "table":
        print("\n\n".join(table(p) for p in sys.argv[2:]))
    elif len(sys.argv) == 5 and sys.argv[1] == "paired":
        paired(*sys.argv[2:])
    else:
        sys.exit(__doc__)
