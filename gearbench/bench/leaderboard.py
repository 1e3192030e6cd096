"""Leaderboard: render one run's analysis as tables (terminal, Markdown, HTML) and figures.

The analysis — scores with unit-bootstrap intervals, the controlled verdicts (a simultaneous band
over every pairwise difference of a task, family-wise error 5 %; "beaten" / "equivalent within ±δ" /
"inconclusive"; the probability of being best) and the comparison over independent datasets — is
:func:`gearbench.bench.analysis.analyse`, re-exported here; this module only renders it.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from .._io import write_text
from . import metrics
from .analysis import (  # noqa: F401
    BOOT_SEED,
    SCORES,
    WITH_INTERVAL,
    Board,
    ModelResult,
    TaskResult,
    analyse,
    paired_difference,
    point_scores,
    rows_of,
    sign_of,
    statistics_of,
)
from .tasks import HIGHER_IS_BETTER

_sign = sign_of


# -- rendering -------------------------------------------------------------------------------------
def _fmt(x, nd=3) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "never"
    return f"{x:.{nd}f}"


def _nd(name: str) -> int:
    return 1 if name.startswith("earliest") or name == "mae_cl_points" else 3


def _ci(score: tuple, name: str) -> str:
    p, lo, hi = score
    nd = _nd(name)
    if name not in WITH_INTERVAL:
        return _fmt(p, nd)
    return f"{_fmt(p, nd)} [{_fmt(lo, nd)}, {_fmt(hi, nd)}]"


def _columns(tr: TaskResult) -> list:
    names = [k for k, v in SCORES.items() if v[2] == tr.kind]
    return [tr.main] + [k for k in names if k != tr.main]


def _header(tr: TaskResult, datasets: dict | None = None) -> str:
    seeds = ", ".join(map(str, tr.seeds))
    reps = (f"{len(tr.seeds)} of {tr.protocol['repetitions']} repetitions (seeds {seeds}; refit variance inside "
            "the intervals: unit-bootstrap + between-repetition variance, Student's t at the Satterthwaite df)"
            if tr.refit_variance else
            f"1 of {tr.protocol['repetitions']} repetitions (seed {seeds}; no refit variance in the intervals)")
    return (f"{tr.name}: {tr.main} (task v{tr.version}, dataset {dataset_key(tr.dataset, datasets)}; "
            f"{tr.n_folds}-fold over units × {reps}; 95 % intervals: bootstrap over {tr.n_units} test units, "
            f"{tr.n_recordings} test recordings)")


def dataset_key(name: str, datasets: dict | None) -> str:
    """The dataset's folder name ``<name>-<spec hash>`` (named by what made it, the same on every machine).

    ``datasets``: the run manifest's ``datasets`` table (:func:`gearbench.bench.runner.describe_dataset`);
    without it (a manifest of an older run) the name alone.
    """
    described = (datasets or {}).get(name)
    return str(described["folder"]) if isinstance(described, dict) and "folder" in described else name


def _values(xs) -> str:
    return ", ".join(f"{float(x):g}" for x in xs)


def dataset_lines(datasets: dict | None) -> list[str]:
    """One line per dataset of the run: its folder key and what it holds (units, speeds, loads, SNR)."""
    lines = []
    for d in (datasets or {}).values():
        if not isinstance(d, dict) or "folder" not in d:
            continue
        what = [f"preset {d['preset']}" if "preset" in d else "", f"{d['tier']} tier" if "tier" in d else "",
                f"{d['units']} units" if "units" in d else "", ", ".join(map(str, d.get("scenarios", []))),
                f"speeds {_values(d['speeds_rpm'])} rpm" if "speeds_rpm" in d else "",
                f"loads {_values(d['loads_nm'])} N·m" if "loads_nm" in d else "",
                f"SNR {_values(d['snr_db'])} dB" if "snr_db" in d else ""]
        lines.append(f"dataset {d['folder']}: " + "; ".join(w for w in what if w))
    return lines


def calibration_note(tr: TaskResult) -> str:
    """How the deployed thresholds were calibrated, and the finest false-alarm rate they can attain."""
    if tr.kind != "detect":
        return ""
    ns = [m.n_calibration for m in tr.models if m.n_calibration]
    if not ns:
        return ""
    lo, hi = min(n[0] for n in ns), max(n[1] for n in ns)
    parts = [f"{lo}–{hi} healthy calibration recordings per fold"]
    for a in metrics.TARGET_FPRS:
        if math.floor(a * lo) == 0:
            parts.append(f"the {a:.0%} threshold is the calibration maximum for {lo} recordings (attainable "
                         f"FPR ≥ 1/{lo + 1} = {1 / (lo + 1):.1%}, not {a:.0%})")
    parts.append("calibration units' uncertainty inside the FPR/TPR intervals (slot bootstrap over test and "
                 "calibration units)" if tr.calibration_resampled else
                 "thresholds held fixed in the FPR/TPR intervals (records without calibration scores)")
    return "; ".join(parts)


def to_markdown(board: Board, datasets: dict | None = None) -> str:
    """Leaderboard tables in Markdown, one per task, with the interval legend and the notes.

    ``datasets``: the run manifest's ``datasets`` table (named by their folder, with their conditions).
    """
    out = [f"Intervals (95 %, over test units, {board.n_boot} unit-bootstrap resamples, pooled over folds; with "
           "several repetitions the refit variance between them included): AUROC between gearboxes (only pairs of "
           "recordings from different units) by the studentized unit bootstrap on its unbiased U-statistic "
           "variance; FPR/TPR at the thresholds deployed from healthy validation recordings by the slot "
           "bootstrap variance over test and calibration units (every unit's place in the folds filled by a unit "
           "drawn from all units, the thresholds re-set; logit scale); MAE and the earliest level by the percentile "
           "unit bootstrap.  `n` = test units / test recordings behind every interval.  The oracle column reads "
           "its threshold off the test ROC.  P(best): fraction of resamples in which the model has the best main "
           "score.\n"]
    for note in board.notes:
        out.append(f"*Note: {note}.*\n")
    out += [f"*{line}*\n" for line in dataset_lines(datasets)]
    for tr in board.tasks.values():
        cols = _columns(tr)
        out.append(f"### {_header(tr, datasets)}\n")
        head = ["rank", "model", "n"] + [SCORES[c][0] + (" [95 % CI]" if c in WITH_INTERVAL else "") for c in cols]
        head += ["P(best)", "tuned on validation", "fit+predict s"]
        note = calibration_note(tr)
        if note:
            out.append(f"Calibration: {note}.\n")
        out.append("| " + " | ".join(head) + " |")
        out.append("|" + "---|" * len(head))
        for i, m in enumerate(tr.models, 1):
            name = m.model + (" (transductive)" if m.transductive else "")
            cells = [str(i), name, tr.n_text] + [_ci(m.scores[c], c) for c in cols]
            cells += [_fmt(m.p_best, 2), m.tuned, _fmt(m.fit_s, 2)]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def paired_markdown(board: Board) -> str:
    """Controlled verdicts against the best model of each task, in Markdown."""
    out = ["Differences of the main score against the best model of each task, with **simultaneous** 95 % bands "
           "(max-T over every pairwise difference of the task's models on the same unit resamples, so the "
           "family-wise rate of any false verdict on a task is ≤ 5 %).  *beaten*: the band excludes 0; "
           "*equivalent within ±δ*: the band lies inside the declared margin δ; *inconclusive*: neither (this is "
           "not a tie).\n"]
    for tr in board.tasks.values():
        label = SCORES[tr.main][0]
        best = tr.models[0]
        out.append(f"#### {tr.name}: best {best.model} ({label} {_fmt(best.scores[tr.main][0])}, P(best) "
                   f"{_fmt(best.p_best, 2)}); margin δ = {tr.margin:g}, max-T critical value {_fmt(tr.crit, 2)}"
                   + (f" (per pair up to {_fmt(tr.crit_max, 2)}: t at the Satterthwaite df of the unit and refit "
                      "components)" if tr.refit_variance and tr.crit_max > tr.crit else "") + "\n")
        out.append(f"| model | Δ {label} vs best [simultaneous 95 % band] | n | P(best) | verdict |")
        out.append("|---|---|---|---|---|")
        pb = {m.model: m.p_best for m in tr.models}
        for p in tr.paired:
            out.append(f"| {p['model']} | {_fmt(p['diff'])} [{_fmt(p['low'])}, {_fmt(p['high'])}] | {tr.n_text} | "
                       f"{_fmt(pb[p['model']], 2)} | {p['verdict']} |")
        out.append("")
    return "\n".join(out)


def cross_markdown(board: Board) -> str:
    """Comparisons over independent datasets (probability of improvement), or why there are none."""
    out = ["Cross-task claims are made only over datasets with disjoint units and independent seeds: tasks of one "
           "dataset share its units and are not independent blocks, so no rank test or aggregate is formed over "
           "them.  Probability of improvement P(A > B) (rliable): over pairs of repetitions, mean over the "
           "independent datasets, 95 % interval from their unit bootstraps.\n"]
    for task, r in board.cross.items():
        out.append(f"#### {task} ({', '.join(r['datasets'])})\n")
        if r["note"]:
            out.append(f"{r['note']}.\n")
        if not r["table"]:
            continue
        out.append("| A | B | P(A > B) [95 % CI] |")
        out.append("|---|---|---|")
        for (a, b), (pt, lo, hi) in sorted(r["table"].items(), key=lambda kv: -kv[1][0]):
            if pt >= 0.5:
                out.append(f"| {a} | {b} | {_fmt(pt, 2)} [{_fmt(lo, 2)}, {_fmt(hi, 2)}] |")
        out.append("")
    return "\n".join(out)


ranks_markdown = cross_markdown


def missing_comparison_packages() -> list:
    """Optional packages the comparison needs and lacks: none (the probability of improvement is computed here)."""
    return []


def to_text(board: Board, datasets: dict | None = None) -> str:
    """Leaderboard as plain text for the terminal, one block per task (``datasets``: see :func:`to_markdown`)."""
    lines = [f"note: {n}" for n in board.notes] + dataset_lines(datasets)
    if lines:
        lines.append("")
    for tr in board.tasks.values():
        cols = [tr.main, "tpr_1pct", "fpr_1pct", "earliest_cl_1pct"] if tr.kind == "detect" else _columns(tr)
        lines.append(f"== {_header(tr, datasets)} ==")
        width = max(len(m.model) for m in tr.models) + 2
        heads = []
        for c in cols:
            heads.append(f"{c:>26s}" if c in WITH_INTERVAL else f"{c:>12s}")
        heads.append(f"  {'Δ ' + tr.main + ' vs best [simult. 95 %]':<28s}")
        lines.append(f"{'model':{width}s}" + " ".join(heads))
        paired = {p["model"]: p for p in tr.paired}
        for m in tr.models:
            cells = [f"{_ci(m.scores[c], c):>26s}" if c in WITH_INTERVAL else f"{_fmt(m.scores[c][0], _nd(c)):>12s}"
                     for c in cols]
            p = paired.get(m.model)
            short = {"worse": "beaten", "equivalent": f"equivalent ±{tr.margin:g}"}
            verdict = (f"best (P {_fmt(m.p_best, 2)})" if p is None else
                       f"{_fmt(p['diff'])} [{_fmt(p['low'])}, {_fmt(p['high'])}] {short.get(p['side'], p['side'])}")
            cells.append(f"  {verdict}")
            lines.append(f"{m.model:{width}s}" + " ".join(cells))
        lines.append("")
    return "\n".join(lines)


def to_png(board: Board, path) -> str:
    """Main score of every model with its interval, one panel per task."""
    from ..plotting import save, subplots

    tables = list(board.tasks.values())
    fig, axes = subplots(len(tables), 1, figsize=(8, sum(0.3 * len(t.models) + 1.0 for t in tables)), squeeze=False,
                         gridspec_kw={"height_ratios": [len(t.models) + 1.5 for t in tables]})
    for ax, tr in zip(axes[:, 0], tables, strict=True):
        vals = np.array([m.scores[tr.main][0] for m in tr.models])
        lo = np.array([m.scores[tr.main][1] for m in tr.models])
        hi = np.array([m.scores[tr.main][2] for m in tr.models])
        y = np.arange(len(tr.models))[::-1]
        ax.hlines(y, lo, hi, color="#4477aa", lw=2.5)
        ax.plot(vals, y, "o", color="#223355", ms=4)
        ax.set_yticks(y, [m.model for m in tr.models], fontsize=7)
        better = "higher" if HIGHER_IS_BETTER.get(tr.main, True) else "lower"
        ax.set_xlabel(f"{SCORES[tr.main][0]} ({better} is better), 95 % unit-bootstrap interval", fontsize=8)
        ax.set_title(f"{tr.name} (n = {tr.n_text})", fontsize=9)
        if tr.main == "auroc":
            ax.axvline(0.5, color="grey", ls="--", lw=0.8)
        ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return save(fig, path)


def to_html(board: Board, png_name: str | None = None, title: str = "gearbench leaderboard",
            datasets: dict | None = None) -> str:
    """Leaderboard as a standalone HTML page (the PNG ``png_name`` if given; ``datasets``: see :func:`to_markdown`)."""
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin-bottom:2em}"
             "td,th{border:1px solid #ccc;padding:4px 8px;text-align:right}td:nth-child(2){text-align:left}"
             "</style></head><body>", f"<h1>{html.escape(title)}</h1>"]
    for note in board.notes:
        parts.append(f"<p><em>Note: {html.escape(note)}.</em></p>")
    parts += [f"<p>{html.escape(line)}</p>" for line in dataset_lines(datasets)]
    if png_name:
        parts.append(f"<img src='{html.escape(png_name)}' style='max-width:100%'>")
    for tr in board.tasks.values():
        cols = _columns(tr)
        parts.append(f"<h2>{html.escape(tr.name)}</h2><p>{html.escape(_header(tr, datasets))}</p><table>")
        head = ["rank", "model", "n"] + [SCORES[c][0] + (" [95% CI]" if c in WITH_INTERVAL else "") for c in cols]
        head += ["tuned on validation", "fit+predict s"]
        parts.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
        for i, m in enumerate(tr.models, 1):
            cells = [str(i), m.model, tr.n_text] + [_ci(m.scores[c], c) for c in cols] + [m.tuned, _fmt(m.fit_s, 2)]
            parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
        parts.append("</table>")
    parts.append("</body></html>")
    return "\n".join(parts)


def render(board: Board, out_dir, title: str = "gearbench leaderboard", stamp: str | None = None,
           datasets: dict | None = None) -> dict:
    """Write the leaderboard files (Markdown, HTML, PNG) into ``out_dir``.

    Write leaderboard.{md,html,png}, paired.md and ranks.md (the cross-dataset comparison) into ``out_dir``
    (``stamp``: a first line for the Markdown files, e.g. the command that made them; ``datasets``: the
    run manifest's ``datasets`` table, see :func:`to_markdown`).
    """
    out = Path(out_dir)
    paths = {"md": out / "leaderboard.md", "html": out / "leaderboard.html", "png": out / "leaderboard.png",
             "paired": out / "paired.md", "ranks": out / "ranks.md"}
    head = "" if stamp is None else stamp.rstrip("\n") + "\n"
    to_png(board, paths["png"])
    write_text(paths["md"], head + to_markdown(board, datasets))
    write_text(paths["html"], to_html(board, "leaderboard.png", title, datasets))
    write_text(paths["paired"], head + paired_markdown(board))
    write_text(paths["ranks"], head + cross_markdown(board))
    return {k: str(v) for k, v in paths.items()}
