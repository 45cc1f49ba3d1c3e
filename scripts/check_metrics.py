#!/usr/bin/env python3
"""Recompute every decision metric of a `sim run` results.json from its per-case records.

An independent check of the Rust metrics: the AUC-ROC with scikit-learn's `roc_auc_score`
(one-vs-one macro over the plan classes, binary for warning), the average precision with
`average_precision_score`, and the rest (ties, regret, its CVaR, wrong decisions, plan KL,
the contested subset, the positive share) with numpy from the definitions in
planner/src/regret.rs. Every number must agree with the file to 1e-6 (absolute), and a
metric the file reports as undefined (null) must be undefined here too (a class without
cases). Accuracy (minADE ...) is not in the case records and is not checked.

Usage: scripts/check_metrics.py RESULTS.json   (exit 0: all agree; 1: a mismatch; 2: bad input)
"""

import json
import math
import sys

import numpy as np
from sklearn.metrics import average_precision_score, roc_auc_score

TOLERANCE = 1e-6
# u_P's blind utility adds beta * d_safe (planner/src/utility.rs: BETA 5, D_SAFE_M 3.64).
BETA_D_SAFE = 5.0 * 3.64
CVAR_FRACTION = 0.1


class Checker:
    def __init__(self):
        self.checked = 0
        self.failures = []

    def same(self, where, name, ours, theirs):
        """Compare a recomputed value (None: undefined) with the file's (None: null)."""
        self.checked += 1
        if ours is None or theirs is None:
            if ours is not None or theirs is not None:
                self.failures.append(f"{where}: {name}: recomputed {ours}, file {theirs}")
            return
        if isinstance(ours, (int, np.integer)) and isinstance(theirs, int):
            if int(ours) != theirs:
                self.failures.append(f"{where}: {name}: recomputed {ours}, file {theirs}")
            return
        if not math.isclose(float(ours), float(theirs), rel_tol=0.0, abs_tol=TOLERANCE):
            self.failures.append(
                f"{where}: {name}: recomputed {float(ours)!r}, file {float(theirs)!r}"
            )


def auc_or_none(fn):
    """scikit-learn raises ValueError when a class has no sample: undefined."""
    try:
        return float(fn())
    except ValueError:
        return None


def ovo_auc(labels, scores):
    if len(labels) == 0 or len(set(labels.tolist())) < scores.shape[1]:
        return None
    return auc_or_none(lambda: roc_auc_score(labels, scores, multi_class="ovo"))


def log_softmax(u):
    m = u.max(axis=1, keepdims=True)
    z = u - m
    return z - np.log(np.exp(z).sum(axis=1, keepdims=True))


def decision(true_u, pred_u):
    """Mean regret, CVaR10, wrong share and plan KL of cases (None without cases)."""
    if len(true_u) == 0:
        return dict.fromkeys(
            ["regret_mean_m", "regret_cvar10_m", "wrong_decision_share", "plan_kl"]
        )
    chosen = np.argmax(pred_u, axis=1)  # the first maximum: ties to the lowest index
    regret = true_u.max(axis=1) - true_u[np.arange(len(true_u)), chosen]
    worst = np.sort(regret)[::-1]
    n = min(max(math.ceil(CVAR_FRACTION * len(regret)), 1), len(regret))
    log_p, log_q = log_softmax(true_u), log_softmax(pred_u)
    p = np.exp(log_p)
    kl = np.where(p > 0, p * (log_p - log_q), 0.0).sum(axis=1)
    return {
        "regret_mean_m": regret.mean(),
        "regret_cvar10_m": worst[:n].mean(),
        "wrong_decision_share": float((regret > 0).mean()),
        "plan_kl": kl.mean(),
    }


def check_plans(check, where, task, cases, metrics):
    labels = np.array([c["optimal_plan"] for c in cases], dtype=int)
    true_u = np.array([c["true_utilities"] for c in cases], dtype=float).reshape(-1, 3)
    pred_u = np.array([c["predicted_utilities"] for c in cases], dtype=float).reshape(-1, 3)
    scores = np.array([c["scores"] for c in cases], dtype=float).reshape(-1, 3)
    progress = np.array([c["plan_progress_m"] for c in cases], dtype=float).reshape(-1, 3)
    # The label is the argmax of the true utilities; a tie is two or more at the maximum.
    check.same(where, "labels that are not the argmax of the true utilities", 0,
               int((labels != np.argmax(true_u, axis=1)).sum()))
    tied = (true_u == true_u.max(axis=1, keepdims=True)).sum(axis=1) > 1
    check.same(where, "tied flags that disagree", 0,
               int((tied != np.array([c["tied"] for c in cases], dtype=bool)).sum()))
    check.same(where, "tied_cases", int(tied.sum()), metrics["tied_cases"])
    check.same(where, "auc_roc", ovo_auc(labels, scores), metrics["auc_roc"])
    check.same(where, "auc_roc_untied", ovo_auc(labels[~tied], scores[~tied]),
               metrics["auc_roc_untied"])
    for name, value in decision(true_u, pred_u).items():
        check.same(where, name, value, metrics.get(name))
    # Contested: the blind choice loses true utility, or a plan that travels less is truly
    # better than one that travels more.
    if task == "planning":
        blind_u = progress + BETA_D_SAFE
    else:  # altruistic: the object's progress is unknown, every plan scores beta d_safe
        blind_u = np.full_like(progress, BETA_D_SAFE)
    blind = np.argmax(blind_u, axis=1)
    blind_wrong = true_u.max(axis=1) - true_u[np.arange(len(true_u)), blind] > 0
    inverted = np.zeros(len(cases), dtype=bool)
    for a in range(3):
        for b in range(3):
            inverted |= (progress[:, a] < progress[:, b]) & (true_u[:, a] > true_u[:, b])
    contested = blind_wrong | inverted
    check.same(where, "contested flags that disagree", 0,
               int((contested != np.array([c["contested"] for c in cases], dtype=bool)).sum()))
    sub = metrics["contested"]
    check.same(where, "contested.cases", int(contested.sum()), sub["cases"])
    check.same(where, "contested.auc_roc", ovo_auc(labels[contested], scores[contested]),
               sub["auc_roc"])
    for name, value in decision(true_u[contested], pred_u[contested]).items():
        check.same(where, f"contested.{name}", value, sub.get(name))
    return int(contested.sum()), int(tied.sum())


def check_warning(check, where, cases, metrics):
    labels = np.array([c["label"] for c in cases], dtype=int)
    scores = np.array([c["score"] for c in cases], dtype=float)
    both = len(set(labels.tolist())) == 2
    check.same(where, "auc_roc",
               auc_or_none(lambda: roc_auc_score(labels, scores)) if both else None,
               metrics["auc_roc"])
    ap = (auc_or_none(lambda: average_precision_score(labels, scores))
          if labels.sum() > 0 else None)
    check.same(where, "average_precision", ap, metrics["average_precision"])
    check.same(where, "positive_share", float(labels.mean()) if len(labels) else 0.0,
               metrics["positive_share"])


def check_results(check, results, where):
    task = results["task"]
    counts = None
    for run in results["runs"]:
        here = f"{where}{run['predictor']}"
        cases, metrics = run["cases"], run["metrics"]
        check.same(here, "cases", len(cases), results["cases"])
        if task == "warning":
            check_warning(check, here, cases, metrics)
            run_counts = (0, 0)
        else:
            run_counts = check_plans(check, here, task, cases, metrics)
        if counts is None:
            counts = run_counts
            check.same(where or "results", "contested", run_counts[0], results["contested"])
            check.same(where or "results", "tied_truths", run_counts[1], results["tied_truths"])
    if results.get("stratified"):
        check_results(check, results["stratified"]["results"], f"{where}stratified/")


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    path = argv[1]
    try:
        with open(path) as f:
            results = json.load(f)
        if results.get("mode") == "closed_loop":
            print(f"{path}: closed-loop results have no per-case decision metrics to check",
                  file=sys.stderr)
            return 2
        check = Checker()
        check_results(check, results, "")
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"{path}: cannot check: {e!r}", file=sys.stderr)
        return 2
    if check.failures:
        for f in check.failures:
            print(f"{path}: {f}", file=sys.stderr)
        print(f"{path}: {len(check.failures)} of {check.checked} checks disagree "
              f"(tolerance {TOLERANCE})", file=sys.stderr)
        return 1
    print(f"{path}: all {check.checked} checks agree with scikit-learn and numpy "
          f"(tolerance {TOLERANCE})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
