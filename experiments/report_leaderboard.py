"""The leaderboard and its analyses for the README, from one run's records.

    python experiments/report_leaderboard.py [--results DIR] [--out docs/leaderboard]

Reads the records named by the run manifest of ``--results`` (default: the folder of ``gearbench run
leaderboard``, under the cache folder; every model and task found there: no model list here), analyses
them once (:func:`gearbench.bench.leaderboard.analyse`) and writes into ``--out``:

* ``leaderboard.md/.html/.png``, ``paired.md``, ``ranks.md`` (cross-dataset claims) — as ``gearbench run``;
* ``analysis.md`` (+ ``earliest_detectable.png``) —
  1. the earliest detectable crack level per propagation scenario at each SNR, from the ``detect`` task's
     test recordings at the *deployed* 1 % thresholds (TPR ≥ 0.9 at that level and every larger one),
     with its unit-bootstrap interval;
  2. the cost of each shift track: AUROC on the held-out condition when it was seen in training (the
     ``detect`` task's test recordings of that condition) minus AUROC when it was not (the shift task),
     a paired difference on the same units and recordings, with a simultaneous max-T interval over all
     (model, track) costs (family-wise 5 %);
  3. depth MAE (mm) per scenario on the cracked test recordings, with intervals;
* ``findings.md`` — the sentences the README's analysis rests on, generated from the controlled verdicts
  (:mod:`gearbench.bench.verdicts`: simultaneous bands per task, equivalence margins, P(best)): per task,
  which models are equivalent to the best within ±δ, which are beaten and which are inconclusive; whose
  deployed false-alarm rate overshoots its target (interval above it); which shift costs are
  distinguishable from zero (simultaneous over all costs); no rank claim over tasks sharing units; then, per
  task run on both tracks, Kendall τ between the ideal and the field track and who survives the sensor chain;
* ``tracks.md`` — the ideal and field tracks compared (:mod:`gearbench.bench.track_comparison`): Kendall τ_b per
  task with its paired unit-bootstrap interval, each model's main score on both tracks, which survive;
* ``headline.md`` — the README's findings: per task the best model of each track, how many the band cannot
  separate from it, τ_b and the survivors.

The analyses 1–3 use the ideal track's records (the field track's tasks are in the leaderboard and ``tracks.md``).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from gearbench._io import write_text
from gearbench.bench import leaderboard, metrics, refit, track_comparison, verdicts
from gearbench.bench.leaderboard import rows_of
from gearbench.bench.runner import load_results
from gearbench.bench.tasks import TASKS
from gearbench.datasets import Dataset
from gearbench.dynamics import SIMULATOR_VERSION

N_BOOT = 1000


def _f(x, nd=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "never"
    return f"{x:.{nd}f}"


def _ci(p, lo, hi, nd=3):
    return f"{_f(p, nd)} [{_f(lo, nd)}, {_f(hi, nd)}]"


def _metas(records, datasets_root):
    """Recording metadata (indexed by recording) of every dataset the records name."""
    out = {}
    for r in records:
        d = r["dataset_digest"]
        if d in out:
            continue
        for folder in Path(datasets_root).glob(f"{r['dataset']}-{r['dataset_hash'][:12]}"):
            ds = Dataset.open(folder)
            if ds.digest == d:
                out[d] = ds.meta.set_index("recording")
        if d not in out:
            raise SystemExit(f"the dataset {r['dataset']} ({r['dataset_hash'][:12]}) of the records is not under "
                             f"{datasets_root}: run the config again to build it")
    return out


def _by(records, task):
    out = defaultdict(list)
    for r in records:
        if r["task"] == task:
            out[r["model"]].append(r)
    return out


def earliest_by_scenario(records, metas):
    """{(model, scenario, snr): (point, low, high)} of the earliest detectable level at the deployed 1 % threshold."""
    out = {}
    for model, recs in _by(records, "detect").items():
        rows = rows_of(recs)
        meta = metas[recs[0]["dataset_digest"]].loc[rows["recording"]]
        boot = metrics.UnitBootstrap(rows["unit"], N_BOOT, seed=leaderboard.BOOT_SEED)
        y = rows["target"].astype(bool)
        flag = rows[f"flag_{metrics.TARGET_FPRS[0]}"]
        for sc in sorted(meta["scenario"].unique()):
            for snr in sorted(meta["snr_db"].unique()):
                sel = (meta["snr_db"].to_numpy() == snr) & ((meta["scenario"].to_numpy() == sc) | ~y)
                col = boot.columns(rows["unit"][sel])
                st = metrics.weighted_earliest(flag[sel], y[sel], rows["level"][sel], col, boot.units.size)
                p, reps = boot.replicates(st)
                out[(model, sc, float(snr))] = (p, *metrics.interval(reps, method="inverted_cdf"))
    return out


def shift_costs(records, metas):
    """{(model, track): (id point, shifted point, diff, low, high, held values, n units, n rec)}: paired on the
    recordings of the held-out condition."""
    out = {}
    detect = _by(records, "detect")
    for track in sorted(t for t in TASKS if TASKS[t].holdout and TASKS[t].kind == "detect"):
        task = TASKS[track]
        for model, recs in _by(records, track).items():
            if model not in detect:
                continue
            shifted = rows_of(recs)
            base = rows_of(detect[model])
            meta = metas[recs[0]["dataset_digest"]]
            held = task.holdout_values(meta.reset_index())
            keep = np.isin(meta.loc[base["recording"], task.holdout].to_numpy(), held)
            base = {k: v[keep] for k, v in base.items() if isinstance(v, np.ndarray)}
            units = np.union1d(base["unit"], shifted["unit"])
            seeds = sorted(set(shifted["rep"].tolist()))
            boot = metrics.UnitBootstrap(units, N_BOOT, seed=leaderboard.BOOT_SEED)
            res = []
            for rows in (base, shifted):
                st = metrics.BetweenUnitAUROC(rows["target"].astype(bool), rows["score"], rows["fold"],
                                              boot.columns(rows["unit"]), boot.units.size,
                                              np.searchsorted(seeds, rows["rep"]))
                # unit-bootstrap replicates (repetitions weighted equally) and per-repetition points
                res.append(refit.score_interval(st, boot.counts, len(seeds)))
            (p0, _, _, q0, r0), (p1, _, _, q1, r1) = res
            out[(model, track)] = [p0, p1, p0 - p1, math.nan, math.nan, held, int(units.size),
                                   int(np.unique(shifted["recording"]).size), r0 - r1, units.tobytes(), q0 - q1]
    # every cost is one claim of one family: simultaneous max-T intervals over those on the same units
    groups = {}
    for key, v in out.items():
        groups.setdefault(v[9], []).append(key)
    for keys in groups.values():
        n_units = out[keys[0]][6]
        lo, hi = verdicts.family_intervals([out[k][2] for k in keys], np.column_stack([out[k][8] for k in keys]),
                                           df=max(n_units - 1, 1),
                                           rep_points=np.column_stack([out[k][10] for k in keys]))
        for k, a, b in zip(keys, lo, hi, strict=True):
            out[k][3], out[k][4] = float(a), float(b)
    return {k: tuple(v[:8]) for k, v in out.items()}


def depth_by_scenario(records, metas):
    """{(task, model, scenario): (point, low, high)} of MAE (mm) on cracked test recordings."""
    out = {}
    for task in sorted(t for t in TASKS if TASKS[t].kind == "depth"):
        for model, recs in _by(records, task).items():
            rows = rows_of(recs)
            meta = metas[recs[0]["dataset_digest"]].loc[rows["recording"]]
            boot = metrics.UnitBootstrap(rows["unit"], N_BOOT, seed=leaderboard.BOOT_SEED)
            for sc in sorted(meta["scenario"].unique()):
                sel = (meta["scenario"].to_numpy() == sc) & meta["cracked"].to_numpy()
                if not sel.any():
                    continue
                st = metrics.weighted_mae(rows["target"][sel], rows["score"][sel], boot.columns(rows["unit"][sel]),
                                          boot.units.size)
                p, reps = boot.replicates(st)
                out[(task, model, sc)] = (p, *metrics.interval(reps))
    return out


def analysis_markdown(board, ear, shifts, dep) -> str:
    lines = []
    det = board.tasks.get("detect")
    if ear:
        models = [m.model for m in det.models] if det else sorted({k[0] for k in ear})
        cols = sorted({(k[1], k[2]) for k in ear})
        lines.append("#### Earliest detectable crack level (CL %) at the deployed 1 % threshold, by scenario, SNR\n")
        lines.append(f"TPR ≥ {metrics.DETECT_TPR} at that level and at every larger one, on the `detect` task's test "
                     f"recordings (healthy ones of the same SNR); 95 % unit-bootstrap interval; never = not within "
                     f"the depth grid; n = {det.n_text if det else '—'} in all.\n")
        lines.append("| detector | " + " | ".join(f"{sc}, {snr:g} dB" for sc, snr in cols) + " |")
        lines.append("|---|" + "---|" * len(cols))
        for m in models:
            if any((m, *c) in ear for c in cols):
                lines.append(f"| {m} | " + " | ".join(_ci(*ear[(m, *c)], nd=1) if (m, *c) in ear else "—"
                                                      for c in cols) + " |")
        lines.append("")
    if shifts:
        tracks = sorted({k[1] for k in shifts})
        lines.append("#### Cost of a shift: AUROC on the held-out condition seen in training − unseen\n")
        held = "; ".join(f"{t}: {next(v[5] for k, v in shifts.items() if k[1] == t)}" for t in tracks)
        lines.append(f"Seen: the `detect` task's test recordings of that condition; unseen: the shift task.  Paired "
                     f"on the same units and recordings (between-gearbox AUROC; simultaneous 95 % max-T intervals "
                     f"over every cost of the table).  Held out: {held}.\n")
        lines.append("| detector | " + " | ".join(f"{t} (n {next(v[6] for k, v in shifts.items() if k[1] == t)} units"
                                                   f" / {next(v[7] for k, v in shifts.items() if k[1] == t)} rec.)"
                                                   for t in tracks) + " |")
        lines.append("|---|" + "---|" * len(tracks))
        models = [m.model for m in det.models] if det else sorted({k[0] for k in shifts})
        for m in models:
            cells = []
            for t in tracks:
                v = shifts.get((m, t))
                cells.append("—" if v is None else f"{v[0]:.3f} → {v[1]:.3f}: {_ci(v[2], v[3], v[4])}")
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        lines.append("")
    if dep:
        scen = sorted({k[2] for k in dep})
        lines.append("#### Depth estimation: MAE (mm) on the cracked test recordings, per scenario\n")
        lines.append("| task | estimator | " + " | ".join(scen) + " |")
        lines.append("|---|---|" + "---|" * len(scen))
        for task in sorted({k[0] for k in dep}):
            tr = board.tasks.get(task)
            order = [m.model for m in tr.models] if tr else sorted({k[1] for k in dep if k[0] == task})
            for m in order:
                lines.append(f"| {task} | {m} | " + " | ".join(_ci(*dep[(task, m, s)]) if (task, m, s) in dep else "—"
                                                               for s in scen) + " |")
        lines.append("")
    return "\n".join(lines)


#: the baselines added in later rounds: each is compared with the best model of the earlier ones
NEW_BASELINES = ("minirocket", "minirocket_depth", "multirocket", "multirocket_depth", "condnorm", "na4star",
                 "nb4star", "threshold:demod_dom_pm_peak", "threshold:demod_dom_fm_peak",
                 "threshold:residual_energy_operator_kurtosis", "quant", "quant_depth", "own_baseline_rms",
                 "own_baseline_kurtosis")

_SAID = {"better": "beats it", "worse": "is beaten", "equivalent": "is equivalent", "inconclusive": "is inconclusive"}


def new_against_previous(board) -> list:
    """Per task: every new baseline against the best earlier model, from the task's simultaneous band."""
    out = []
    for tr in board.tasks.values():
        old = [m for m in tr.models if m.model not in NEW_BASELINES and m.model not in ("random", "mean")]
        new = [m for m in tr.models if m.model in NEW_BASELINES]
        if not old or not new:
            continue
        prev = old[0]  # tr.models is sorted best first
        parts = []
        for m in new:
            key = (m.model, prev.model)
            if key not in tr.bands:
                parts.append(f"{m.model} not paired")
                continue
            d, lo, hi = tr.bands[key]
            parts.append(f"{m.model} {_SAID[tr.pairs[key]]} ({d:+.3f} [{lo:+.3f}, {hi:+.3f}])")
        out.append(f"* **new baselines on {tr.name}** against the best earlier model, {prev.model} "
                   f"({_ci(*prev.scores[tr.main])}), {leaderboard.SCORES[tr.main][0]} difference with the task's "
                   "simultaneous band: " + "; ".join(parts) + ".")
    return out


def findings_markdown(board, shifts) -> str:
    """Sentences generated from the controlled verdicts: the only claims of "A beats B" the README makes."""
    out = ["Every verdict below comes from the task's simultaneous 95 % band over all pairwise differences "
           "(family-wise error 5 % per task); *equivalent* means the band lies within the declared margin "
           f"(AUROC ±{verdicts.MARGINS['auroc']:g}, MAE ±{verdicts.MARGINS['mae_mm']:g} mm); *inconclusive* is "
           "not a tie.\n"]
    for tr in board.tasks.values():
        label = leaderboard.SCORES[tr.main][0]
        best = tr.models[0]
        by = defaultdict(list)
        for p in tr.paired:
            by[p["side"]].append(p["model"])
        s = (f"* **{tr.name}** ({label}, n = {tr.n_text}, {len(tr.seeds)} repetition(s)): best {best.model} "
             f"({_ci(*best.scores[tr.main])}; P(best) {best.p_best:.2f}); ")
        s += (f"equivalent to it within ±{tr.margin:g}: {', '.join(by['equivalent'])}; " if by["equivalent"]
              else f"none shown equivalent to it within ±{tr.margin:g}; ")
        s += (f"inconclusive against it: {', '.join(by['inconclusive'])}; " if by["inconclusive"] else "")
        s += f"beaten by it: {len(by['worse'])} model(s)."
        if tr.kind == "detect":
            over = [m.model for m in tr.models if m.scores["fpr_1pct"][1] > metrics.TARGET_FPRS[0]]
            how = "calibration units' uncertainty included" if tr.calibration_resampled else "thresholds held fixed"
            if over:
                s += (f"  Deployed 1 % thresholds whose realised false-alarm rate lies above 1 % (whole interval, "
                      f"{how}): {', '.join(over)}.")
            note = leaderboard.calibration_note(tr)
            if "maximum" in note:
                s += f"  Calibration: {note}."
            at_chance = [m.model for m in tr.models if m.scores["auroc"][1] <= 0.5 <= m.scores["auroc"][2]]
            if at_chance:
                s += f"  AUROC interval covers 0.5 (no evidence of detection): {', '.join(at_chance)}."
        out.append(s)
    detect = [t for t in board.tasks.values() if t.kind == "detect"]
    if detect:
        widest = max(((m.scores["auroc"][2] - m.scores["auroc"][1]) / 2, m.model, t.name) for t in detect
                     for m in t.models)
        out.append(f"* **interval widths**: the widest AUROC interval of any detector on any detect task has "
                   f"half-width {widest[0]:.3f} ({widest[1]} on {widest[2]}).")
        chance = [t.name for t in detect for m in t.models if m.model == "random"]
        missed = [t.name for t in detect for m in t.models if m.model == "random"
                  and not m.scores["auroc"][1] <= 0.5 <= m.scores["auroc"][2]]
        if chance:
            out.append(f"* **the chance detector** (`random`): its AUROC interval covers 0.5 on "
                       f"{len(chance) - len(missed)} of {len(chance)} detect tasks"
                       + (f" (not on {', '.join(missed)})." if missed else "."))
    for task, r in board.cross.items():
        if not r["table"]:
            out.append(f"* **{task} across datasets**: {r['note']}.")
            continue
        sure = sorted(f"{a} over {b} ({pt:.2f} [{lo:.2f}, {hi:.2f}])" for (a, b), (pt, lo, hi) in r["table"].items()
                      if lo > 0.5)
        out.append(f"* **{task} across {len(r['datasets'])} independent datasets**: probability of improvement "
                   "with its whole interval above 0.5: " + (", ".join(sure) if sure else "none") + ".")
    out.extend(new_against_previous(board))
    if shifts:
        real = sorted(f"{m} on {t} ({v[2]:+.3f} [{v[3]:+.3f}, {v[4]:+.3f}])" for (m, t), v in shifts.items()
                      if v[3] > 0 or v[4] < 0)
        out.append("* **shift costs distinguishable from zero** (simultaneous interval over all costs excludes 0): "
                   + (", ".join(real) if real else "none") + ".")
    return "\n".join(out) + "\n"


def plot_earliest(ear, path):
    """Heat map of the earliest detectable level (detectors that reach one somewhere; the rest named below)."""
    from gearbench.plotting import save, subplots

    cols = sorted({(k[1], k[2]) for k in ear})
    models = sorted({k[0] for k in ear})
    some = [m for m in models if any(math.isfinite(ear[(m, *c)][0]) for c in cols)]
    never = [m for m in models if m not in some]
    some.sort(key=lambda m: np.mean([min(ear[(m, *c)][0], 100.0) for c in cols]))
    vals = np.array([[ear[(m, *c)][0] for c in cols] for m in some]) if some else np.zeros((0, len(cols)))
    fig, ax = subplots(figsize=(1.3 * len(cols) + 3.5, 0.42 * max(len(some), 1) + 1.8))
    shown = np.where(np.isfinite(vals), vals, np.nan)
    im = ax.imshow(shown, cmap="viridis_r", aspect="auto")
    for i in range(vals.shape[0]):
        for j in range(vals.shape[1]):
            ax.text(j, i, "never" if not np.isfinite(vals[i, j]) else f"{vals[i, j]:.1f}", ha="center",
                    va="center", fontsize=7, color="k" if not np.isfinite(vals[i, j]) or vals[i, j] < 35 else "w")
    ax.set_xticks(range(len(cols)), [f"{c[0]}\n{c[1]:g} dB" for c in cols], fontsize=7)
    ax.set_yticks(range(len(some)), some, fontsize=7)
    fig.colorbar(im, ax=ax, label="earliest detectable CL (%)")
    title = "Earliest detectable crack level at the deployed 1 % threshold (TPR ≥ 0.9)"
    if never:
        import textwrap

        title += "\n" + "\n".join(textwrap.wrap(f"never within the grid: {', '.join(never)}", 110))
    ax.set_title(title, fontsize=7)
    fig.tight_layout()
    save(fig, path)


def headline_markdown(board, comps) -> str:
    """The README's findings: per task on both tracks the best model with its interval and P(best), what the
    simultaneous band says about the rest, and the ideal → field Kendall τ_b with the survivors."""
    by_name = {tr.name: tr for tr in board.tasks.values()}
    out = [f"Every verdict: the task's simultaneous 95 % max-T band (family-wise error 5 % per task), "
           f"{len(next(iter(board.tasks.values())).seeds)} repetitions with their refit variance; *equivalent* "
           f"within ±{verdicts.MARGINS['auroc']:g} AUROC / ±{verdicts.MARGINS['mae_mm']:g} mm MAE, else "
           "*inconclusive* (never a tie).  *beats*: the band excludes 0 in its favour.\n",
           "| task | ideal track: best [95 % CI] | not beaten by it | field track: best [95 % CI] | not beaten by it "
           "| τ_b ideal → field [95 %] | survive the chain |",
           "|---|---|---|---|---|---|---|"]

    def best(name):
        tr = by_name.get(name)
        if tr is None:
            return "—", "—"
        b = tr.models[0]
        rest = sum(1 for q in tr.paired if q["side"] != "worse")
        return f"{b.model} {_ci(*b.scores[tr.main])} (P(best) {b.p_best:.2f})", f"{rest} of {len(tr.models) - 1}"

    for c in comps:
        i_best, i_rest = best(f"{c.task}@{c.ideal_dataset}")
        f_best, f_rest = best(f"{c.task}@{c.field_dataset}")
        out.append(f"| {c.task} ({c.ideal_dataset}) | {i_best} | {i_rest} | {f_best} | {f_rest} | "
                   f"{c.tau[0]:.2f} [{c.tau[1]:.2f}, {c.tau[2]:.2f}] | {len(c.survivors)} of {len(c.kept)} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    from perf._common import add_run_folders, run_folders

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_run_folders(ap)
    ap.add_argument("--out", default="docs/leaderboard", help="output folder")
    args = ap.parse_args(argv)
    run_folders(args)
    records, manifest = load_results(args.results)
    board = leaderboard.analyse(records, n_boot=manifest.get("n_boot", N_BOOT), notes=manifest["notes"])
    out = Path(args.out)
    stamp = f"<!-- generated by `python experiments/report_leaderboard.py`; simulator_version={SIMULATOR_VERSION} -->\n"
    leaderboard.render(board, out, title=f"gearbench leaderboard: {manifest.get('benchmark')}", stamp=stamp,
                       datasets=manifest.get("datasets"))
    specs = track_comparison.dataset_specs(records, args.datasets_root)
    ideal_records, _ = track_comparison.split_tracks(records, specs)   # the analyses below: the ideal track
    metas = _metas(ideal_records, args.datasets_root)
    ear = earliest_by_scenario(ideal_records, metas)
    shifts = shift_costs(ideal_records, metas)
    dep = depth_by_scenario(ideal_records, metas)
    text = analysis_markdown(board, ear, shifts, dep)
    write_text(out / "analysis.md", stamp + text)
    comps = track_comparison.compare(records, specs, n_boot=manifest.get("n_boot", N_BOOT))
    write_text(out / "tracks.md", stamp + track_comparison.markdown(comps))
    write_text(out / "headline.md", stamp + headline_markdown(board, comps))
    write_text(out / "findings.md", stamp + findings_markdown(board, shifts)
               + "".join(s + "\n" for s in track_comparison.findings(comps)))
    tm = manifest["timings"]
    cpu = sum(r.get("cpu_time_s", math.nan) for r in records)
    bc, rc = tm.get("build_cpu_s", math.nan), tm.get("run_cpu_s", math.nan)
    write_text(out / "timing.md", stamp +
               f"Measured by the run ({manifest['benchmark']}, manifest of {manifest['created']}): datasets and "
               f"features {tm['build_s']:.0f} s wall ({bc:.0f} s CPU), fitting and scoring {tm['run_s']:.0f} s wall "
               f"({rc:.0f} s CPU; {manifest.get('computed')} records computed, {manifest.get('reused')} reused from "
               f"earlier runs); the {len(records)} records took {cpu:.0f} s of CPU to compute in all.\n")
    if ear:
        plot_earliest(ear, out / "earliest_detectable.png")
    print(text)
    print((out / "findings.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
