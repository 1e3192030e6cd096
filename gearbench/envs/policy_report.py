"""The report of a policy evaluation: the Markdown table and the bar chart.

The table holds the per-bank means, the paired comparisons against the reference and the best
heuristic, the goals of the learned policy and the bank bias.  Written by ``gearbench policy eval``
(:mod:`gearbench.envs.cli`) from the records of :func:`gearbench.envs.evaluation.evaluate_policies`.
"""

from __future__ import annotations

from pathlib import Path


def _paired(a: dict, b: dict) -> dict:
    from .evaluation import paired_banks

    return paired_banks(a["cost_per_hour_episodes"], b["cost_per_hour_episodes"])


def policy_table(records: dict, bias: dict | None = None, banks=None, best: str | None = None) -> str:
    """Markdown: one row per policy, the per-bank means, the paired comparisons, the bank bias.

    ``best``: the best heuristic, chosen on the tuning episodes (never on these evaluation records).
    """
    lines = ["| policy | kind | parameters | cost per operating hour | failures per 1000 h | availability |"
             " episodes × banks |", "|---|---|---|---|---|---|---|"]
    for name, r in records.items():
        m = r["metrics"]
        lines.append(f"| {name} | {r.get('kind', '')} | {_fmt_params(r)} | {m['cost_per_hour']:.5f} ± "
                     f"{m['cost_per_hour_se']:.5f} | {m['failures_per_1000h']:.3f} ± {m['failures_per_1000h_se']:.3f} "
                     f"| {m['availability']:.4f} ± {m['availability_se']:.4f} | "
                     f"{m['episodes']} × {m.get('banks', 1)} |")
    first = next(iter(records.values()))["metrics"] if records else {"episodes": 0, "banks": 1}
    n, nb = first["episodes"], first.get("banks", 1)
    where = f" on each of {nb} evaluation banks (noise seeds {', '.join(map(str, banks))})" if banks else ""
    lines += ["", f"Mean ± standard error over the same {n} evaluation episodes{where}; cost units per operating "
              "hour." + (" The standard errors are those of a crossed random-effects design (episodes × banks) and "
                         "include the bank-to-bank variance.  Every episode seed splits into one random stream per "
                         "process (crack growth, operating schedule, inspection, measurement), so the policies meet "
                         "common random numbers." if nb > 1 else "")]
    if nb > 1:
        lines += ["", "Per evaluation bank (mean cost per operating hour; bank SE = σ_bank/√banks, a part of the SE "
                  "above):", "", "| policy | " + " | ".join(f"bank {b}" for b in banks) + " | bank SE |",
                  "|---|" + "---|" * (len(banks) + 1)]
        for name, r in records.items():
            means = [pb["cost_per_hour"] for pb in r.get("per_bank", [])]
            lines.append(f"| {name} | " + " | ".join(f"{x:.5f}" for x in means)
                         + f" | {r['metrics'].get('cost_per_hour_bank_se', float('nan')):.5f} |")
    heur = {k: r for k, r in records.items() if r.get("kind") == "heuristic"}
    ref = {k: r for k, r in records.items() if r.get("kind") == "reference"}
    lrn = {k: r for k, r in records.items() if r.get("kind") == "learned"}
    best = best if best in heur else None
    if best:
        lines += ["", f"Best heuristic, chosen on the tuning episodes (tuning bank) before any evaluation: {best}."]
    comps = []
    for ln in lrn:
        if best:
            comps.append((ln, best))
        comps += [(ln, rn) for rn in ref]
    if best:
        comps += [(rn, best) for rn in ref]
    if comps:
        lines += ["", "Paired over the same episode seeds and banks (a − b; negative: a is cheaper; the SE includes "
                  "the bank variance):", "",
                  "| a | b | a − b (cost per operating hour) | paired SE units | a / b − 1 |", "|---|---|---|---|---|"]
        for a, b in comps:
            d = _paired(records[a], records[b])
            rel = records[a]["metrics"]["cost_per_hour"] / records[b]["metrics"]["cost_per_hour"] - 1
            lines.append(f"| {a} | {b} ({records[b].get('kind')}) | {d['mean']:+.5f} ± {d['se']:.5f} | "
                         f"{d['z']:+.1f} | {100 * rel:+.1f} % |")
    for ln in lrn:
        goals = []
        if best:
            d = _paired(records[ln], records[best])
            goals.append(f"beats the best heuristic ({best}) by at least 3 paired standard errors: "
                         f"{'yes' if d['z'] <= -3 else 'no'} ({abs(d['z']):.1f} paired SE "
                         f"{'cheaper' if d['z'] < 0 else 'dearer'})")
        for rn in ref:
            rel = records[ln]["metrics"]["cost_per_hour"] / records[rn]["metrics"]["cost_per_hour"] - 1
            goals.append(f"within 10 % of the cost of the reference {rn}: {'yes' if rel <= 0.10 else 'no'} "
                         f"({100 * rel:+.1f} %)")
        if goals:
            lines += ["", f"Goal for the learned policy {ln}: " + "; ".join(goals) + "."]
    if bias:
        lines += ["", "Bank bias: the same policy on the bank it was tuned (heuristics, reference) or trained "
                  "(learned) on, minus its mean over the evaluation banks, paired over the evaluation seeds:", "",
                  "| policy | own bank | cost on own bank | own − evaluation banks | relative |",
                  "|---|---|---|---|---|"]
        for name, b in bias.items():
            own, ev = b["record"], records[name]
            rel = b["mean"] / ev["metrics"]["cost_per_hour"]
            lines.append(f"| {name} | {b['bank_seed']} | {own['metrics']['cost_per_hour']:.5f} | "
                         f"{b['mean']:+.5f} ± {b['se']:.5f} | {100 * rel:+.1f} % |")
    return "\n".join(lines) + "\n"


def _fmt_params(r) -> str:
    p = r.get("policy_params", {})

    def f(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, list):
            return "/".join(f(x) for x in v)
        return str(v)

    keep = {k: v for k, v in p.items() if k not in ("n_c", "n_depths", "n_features")}
    return ", ".join(f"{k}={f(v)}" for k, v in keep.items()) or "—"


def plot_policies(records: dict, path: Path) -> None:
    """Bar charts of every policy's cost per operating hour, failures per 1000 h and availability (mean ± s.e.)."""
    from ..plotting import save, subplots

    names = list(records)
    keys = [("cost_per_hour", "cost per operating hour"), ("failures_per_1000h", "failures per 1000 h"),
            ("availability", "availability")]
    colour = {"heuristic": "tab:blue", "reference": "tab:green", "learned": "tab:orange"}
    fig, axes = subplots(1, 3, figsize=(13, 4))
    for ax, (k, label) in zip(axes, keys, strict=True):
        vals = [records[n]["metrics"][k] for n in names]
        errs = [records[n]["metrics"][k + "_se"] for n in names]
        ax.bar(range(len(names)), vals, yerr=errs, capsize=4,
               color=[colour.get(records[n].get("kind"), "tab:gray") for n in names])
        ax.set_xticks(range(len(names)), [n.replace("_", " ") for n in names], fontsize=8, rotation=30,
                      ha="right")
        ax.set_title(label + " (mean ± s.e.)")
        if k == "availability":
            lo = min(v - e for v, e in zip(vals, errs, strict=True))
            ax.set_ylim(max(0.0, lo - 0.01), 1.0)
    n = records[names[0]]["metrics"]["episodes"]
    nb = records[names[0]]["metrics"].get("banks", 1)
    fig.suptitle(f"gearbench/GearInspection-v0, {n} episodes × {nb} evaluation banks per policy "
                 "(blue heuristic, green belief-state reference, orange learned)")
    fig.tight_layout()
    save(fig, path, dpi=120)

