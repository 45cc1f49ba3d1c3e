"""Mean and spread over seeds of the TIP-vs-TAP runs written by tip_vs_tap.sh, as markdown."""
import json, statistics, sys, pathlib, re, collections

out = pathlib.Path(sys.argv[1])
rows = collections.defaultdict(list)
for path in sorted(out.glob("*.json")):
    m = re.match(r"(real-)?(planning|altruistic|warning)-(idm|heuristic)-s(\d)\.json$", path.name)
    if not m:
        continue
    real, task, reactor, _ = m.groups()
    results = json.loads(path.read_text())
    for run in results["runs"]:
        model = re.sub(r"-(idm|heuristic)-s\d\.safetensors$", "", pathlib.Path(run["predictor"].split(":", 1)[1]).name)
        rows[(bool(real), reactor, task, model)].append(run["metrics"])

def cell(values):
    values = [v for v in values if v is not None]
    if not values:
        return "undefined"
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"

print("| data | reactor | task (AUC of) | model | minADE m | minFDE m | AUC-ROC | seeds |")
print("|---|---|---|---|---|---|---|---|")
for (real, reactor, task, model), ms in sorted(rows.items()):
    print(f"| {'real mined' if real else 'synthetic'} | {reactor} | {task} | {model} | "
          f"{cell([m['min_ade_m'] for m in ms])} | {cell([m['min_fde_m'] for m in ms])} | "
          f"{cell([m['auc_roc'] for m in ms])} | {len(ms)} |")
