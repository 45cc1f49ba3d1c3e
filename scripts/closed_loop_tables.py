#!/usr/bin/env python3
"""Tables of closed-loop results.json files, as results/closed_loop.md shows them.

  closed_loop_tables.py table RESULTS.json...       one markdown table per file
  closed_loop_tables.py paired RESULTS.json A B     A - B over the same rollouts: score,
                                                    at-fault collision, collision, with a
                                                    percentile bootstrap 95% interval
                                                    (1,000 resamples, numpy seed 0)
  closed_loop_tables.py study CLOSED.json OPEN.json OUT.md
                                                    issue 16's tables of one closed-loop run
                                                    and its `sim proposals` rows: per
                                                    predictor the closed-loop score, at-fault
                                                    rate, progress, paired differences from
                                                    the TAP of the same seed (models named
                                                    tap-sS / tip-aA-sS), the open-loop AUC-ROC
                                                    and regret; per model family the mean and
                                                    sd over seeds; OUT.md and OUT.csv
  closed_loop_tables.py spearman TABLES.csv...      Spearman's rank correlation (average ranks
                                                    for ties) of the open-loop AUC-ROC and
                                                    regret with the closed-loop score over the
                                                    trained models (TAP, TIP) of all the
                                                    study's CSV files together
"""
import csv
import json
import re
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


def bootstrap(x):
    idx = np.random.default_rng(0).integers(0, len(x), (1000, len(x)))
    m = x[idx].mean(axis=1)
    return x.mean(), np.percentile(m, 2.5), np.percentile(m, 97.5)


def family(p):
    """(family, seed) of a model file tap-sS / tip-aA-sS, or (the name, None)."""
    m = re.search(r"(tap|tip)(?:-a([0-9.]+))?-s([0-9]+)\.safetensors$", p)
    if not m:
        return name(p), None
    fam = "TAP" if m.group(1) == "tap" else f"TIP alpha {m.group(2)}"
    return fam, int(m.group(3))


def study(closed_path, open_path, out_md):
    d = json.load(open(closed_path))
    rows = {r["predictor"]: r for r in json.load(open(open_path))}
    runs = {r["predictor"]: r for r in d["runs"]}
    taps = {family(p)[1]: p for p in runs if family(p)[0] == "TAP"}
    lines = [
        f"`{closed_path}` ({d['cases']} rollouts, `--planner {d['planner']} --others "
        f"{d['others']} --reactor {d['reactor']}`) and `{open_path}` (the same cases' starts).",
        "",
        "| predictor | seed | closed-loop score [95% CI] | at-fault % [95% CI] | ego progress (m) | "
        "Δscore vs TAP [95% CI] | Δat-fault pp vs TAP [95% CI] | open-loop AUC-ROC | regret | "
        "wrong choices % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    table = []
    for p, r in runs.items():
        a = r["aggregates"]
        fam, seed = family(p)
        tap = taps.get(seed if seed is not None else 0)
        dscore = dfault = "-"
        delta = (None, None)
        if tap and tap != p:
            ra, rb = r["rollouts"], runs[tap]["rollouts"]
            assert [x["case_id"] for x in ra] == [x["case_id"] for x in rb]
            x = np.array([x["score"] for x in ra]) - np.array([x["score"] for x in rb])
            f = np.array([float(x["at_fault_collision"]) for x in ra]) - np.array(
                [float(x["at_fault_collision"]) for x in rb]
            )
            (ms, ls, hs), (mf, lf, hf) = bootstrap(x), bootstrap(f)
            dscore = f"{ms:+.4f} [{ls:+.4f}, {hs:+.4f}]"
            dfault = f"{100 * mf:+.2f} [{100 * lf:+.2f}, {100 * hf:+.2f}]"
            delta = (ms, mf)
        o = rows.get(p, {})
        auc = o.get("auc_roc")
        table.append(
            {
                "predictor": p,
                "family": fam,
                "seed": "" if seed is None else seed,
                "score": a["score_mean"],
                "score_lo": a["score_ci95"][0],
                "score_hi": a["score_ci95"][1],
                "at_fault_rate": a["at_fault_collision_rate"],
                "ego_progress_m": a["mean_ego_progress_m"],
                "d_score_vs_tap": "" if delta[0] is None else delta[0],
                "d_at_fault_vs_tap": "" if delta[1] is None else delta[1],
                "open_auc_roc": "" if auc is None else auc,
                "open_regret": o.get("mean_regret", ""),
                "open_wrong": o.get("wrong_choices", ""),
            }
        )
        lines.append(
            f"| {fam} | {'' if seed is None else seed} | {a['score_mean']:.4f} "
            f"{ci(a['score_ci95'], 1, 4)} | {100 * a['at_fault_collision_rate']:.2f} "
            f"{ci(a['at_fault_collision_rate_ci95'], 100, 2)} | {a['mean_ego_progress_m']:.1f} | "
            f"{dscore} | {dfault} | {'-' if auc is None else f'{auc:.4f}'} | "
            f"{o.get('mean_regret', float('nan')):.4f} | "
            f"{100 * o.get('wrong_choices', float('nan')):.1f} |"
        )
    lines += [
        "",
        "Per family, mean ± sd over seeds (sd over the seeds' values; one value: no sd):",
        "",
        "| family | seeds | closed-loop score | at-fault % | open-loop AUC-ROC | regret |",
        "|---|---|---|---|---|---|",
    ]
    fams = {}
    for t in table:
        fams.setdefault(t["family"], []).append(t)
    for fam, ts in fams.items():
        def ms(key, scale=1.0, digits=4):
            v = np.array([float(t[key]) * scale for t in ts if t[key] != ""])
            if len(v) == 0:
                return "-"
            sd = f" ± {v.std(ddof=1):.{digits}f}" if len(v) > 1 else ""
            return f"{v.mean():.{digits}f}{sd}"
        lines.append(
            f"| {fam} | {len(ts)} | {ms('score')} | {ms('at_fault_rate', 100, 2)} | "
            f"{ms('open_auc_roc')} | {ms('open_regret')} |"
        )
    open(out_md, "w").write("\n".join(lines) + "\n")
    with open(out_md[:-3] + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(table[0].keys()))
        w.writeheader()
        w.writerows(table)


def ranks(v):
    """Ranks from 1, ties given their average rank (as scipy.stats.rankdata)."""
    order = sorted(range(len(v)), key=lambda i: v[i])
    r = [0.0] * len(v)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and v[order[j + 1]] == v[order[i]]:
            j += 1
        for k in range(i, j + 1):
            r[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return r


def spearman(paths):
    rows = [
        r
        for p in paths
        for r in csv.DictReader(open(p))
        if r["family"].startswith(("TAP", "TIP"))
    ]
    score = ranks([float(r["score"]) for r in rows])
    for column in ("open_auc_roc", "open_regret"):
        rho = np.corrcoef(ranks([float(r[column]) for r in rows]), score)[0, 1]
        print(f"{len(rows)} trained models: Spearman({column}, closed-loop score) {rho:+.3f}")


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "table":
        print("\n\n".join(table(p) for p in sys.argv[2:]))
    elif len(sys.argv) == 5 and sys.argv[1] == "paired":
        paired(*sys.argv[2:])
    elif len(sys.argv) == 5 and sys.argv[1] == "study":
        study(*sys.argv[2:])
    elif len(sys.argv) >= 3 and sys.argv[1] == "spearman":
        spearman(sys.argv[2:])
    else:
        sys.exit(__doc__)
