"""The ideal and field tracks of a leaderboard compared: how the ranking moves through the sensor chain.

A *track* is the set of a config's tasks on datasets of one tier.  A field dataset is *paired* with
the ideal dataset whose spec is the same apart from what the sensor chain changes (``name``,
``tier``, ``field``, ``fs``, ``revolutions``: :data:`CHAIN_KEYS`): the same seed and unit count draw
the same gearboxes, cracks and conditions, so every unit is tested on both tracks.

Per task on a pair of datasets (:func:`compare`), over the models that ran on both tracks:

* Kendall's τ_b between the models' main scores on the two tracks (1: the same order; 0: unrelated;
  −1: reversed), with a unit-bootstrap interval: each resample draws units with replacement (and the
  repetitions, as the leaderboard does: :class:`gearbench.bench.metrics.UnitBootstrap` with the
  leaderboard's seed), the *same* draw for both tracks (the units are paired), recomputes every
  model's main score on each track and τ_b between them; the interval is the 2.5–97.5 % percentile
  of τ_b over the resamples;
* which detectors *survive the sensor chain*: a detector survives when its field AUROC lies above
  0.5 (distinguishable from chance through the chain); a depth estimator survives when its field MAE
  lies below the field MAE of the ``mean`` predictor (which ignores the signal); both by the task's
  simultaneous max-T intervals over its models (family-wise 5 %, :func:`.verdicts.family_intervals`);
  with the share of the ideal skill kept, (AUROC_field − 0.5) / (AUROC_ideal − 0.5) or
  (MAE_mean − MAE) field / ideal.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from dataclasses import field as _field

import numpy as np

#: spec keys that may differ between paired ideal and field datasets
CHAIN_KEYS = ("name", "tier", "field", "fs", "revolutions")
#: the depth baseline that ignores the signal (survival reference of the depth tasks)
DEPTH_REFERENCE = "mean"


@dataclass
class TrackComparison:
    """One task on a paired (ideal, field) dataset: per-model scores, τ_b and survival."""

    task: str
    kind: str
    main: str
    ideal_dataset: str
    field_dataset: str
    n_units: int
    n_repetitions: int
    n_boot: int
    ideal: dict = _field(default_factory=dict)     # model -> (point, low, high)
    field: dict = _field(default_factory=dict)     # model -> (point, low, high)
    tau: tuple = (math.nan, math.nan, math.nan)   # (point, low, high)
    survivors: list = _field(default_factory=list)
    kept: dict = _field(default_factory=dict)      # model -> share of the ideal skill kept (point)


def _chain_free(spec) -> dict:
    d = spec.model_dump(mode="json")
    for k in CHAIN_KEYS:
        d.pop(k, None)
    return d


def pair_datasets(specs: dict) -> dict:
    """{field dataset name: ideal dataset name} of ``specs`` ({name: DatasetSpec}) (module docstring).

    A field dataset without an ideal partner is left out; one with several is an error.
    """
    ideal = {n: _chain_free(s) for n, s in specs.items() if getattr(s, "tier", "ideal") == "ideal"}
    out = {}
    for n, s in sorted(specs.items()):
        if getattr(s, "tier", "ideal") != "field":
            continue
        base = _chain_free(s)
        match = sorted(m for m, d in ideal.items() if d == base)
        if len(match) > 1:
            raise ValueError(f"field dataset {n!r} pairs with several ideal datasets {match}: their specs differ "
                             f"only in {CHAIN_KEYS}; keep one")
        if match:
            out[n] = match[0]
    return out


def kendall_tau(a, b) -> float:
    """Kendall's τ_b of two score vectors (ties counted as by :func:`scipy.stats.kendalltau`); NaN if undefined."""
    from scipy.stats import kendalltau

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 2:
        return math.nan
    return float(kendalltau(a[ok], b[ok]).statistic)


def _grouped(records, dataset: str) -> dict:
    out = defaultdict(lambda: defaultdict(list))
    for r in records:
        if r["dataset"] == dataset:
            out[r["task"]][r["model"]].append(r)
    return out


def _main_replicates(by_model: dict, boot, seeds: list) -> dict:
    """{model: (point, replicates)} of the task's main score on the bootstrap draws of ``boot``."""
    from .analysis import _float, rows_of, statistics_of

    out = {}
    for model, recs in by_model.items():
        rows = rows_of(recs)
        rows["rep"] = np.searchsorted(seeds, rows["rep"])
        stats = statistics_of(rows, recs[0]["kind"], boot.units, _float(recs[0].get("reference_thickness_mm")))
        out[model] = boot.replicates(stats[recs[0]["main_score"]])
    return out


def compare(records: list, specs: dict, *, n_boot: int | None = None) -> list:
    """:class:`TrackComparison` of every task run on both datasets of a pair (:func:`pair_datasets`)."""
    from . import metrics
    from .leaderboard import BOOT_SEED

    out = []
    for fname, iname in sorted(pair_datasets(specs).items()):
        fi, ff = _grouped(records, iname), _grouped(records, fname)
        for task in sorted(set(fi) & set(ff)):
            models = sorted(set(fi[task]) & set(ff[task]))
            seeds = sorted({r["seed"] for m in models for r in fi[task][m] + ff[task][m]})
            models = [m for m in models if sorted(r["seed"] for r in fi[task][m]) == seeds
                      and sorted(r["seed"] for r in ff[task][m]) == seeds]     # every repetition on both tracks
            if len(models) < 2:
                continue
            first = fi[task][models[0]][0]
            units = {tr: np.unique(np.concatenate([r["test"]["unit"] for m in models for r in recs[task][m]]))
                     for tr, recs in (("ideal", fi), ("field", ff))}
            if not np.array_equal(units["ideal"], units["field"]):
                raise ValueError(f"task {task}: the ideal ({iname}) and field ({fname}) records test different units; "
                                 "paired datasets must draw the same units (same seed and unit count)")
            boot = metrics.UnitBootstrap(units["ideal"], n_boot=n_boot, seed=BOOT_SEED, repetitions=len(seeds))
            reps = {tr: _main_replicates({m: recs[task][m] for m in models}, boot, seeds)
                    for tr, recs in (("ideal", fi), ("field", ff))}
            main, kind = first["main_score"], first["kind"]
            tc = TrackComparison(task, kind, main, iname, fname, int(units["ideal"].size), len(seeds),
                                 int(boot.picks.shape[0]))
            for tr in ("ideal", "field"):
                getattr(tc, tr).update({m: (p, *metrics.interval(r)) for m, (p, r) in reps[tr].items()})
            pi = np.array([reps["ideal"][m][0] for m in models])
            pf = np.array([reps["field"][m][0] for m in models])
            ri = np.stack([reps["ideal"][m][1] for m in models], axis=1)
            rf = np.stack([reps["field"][m][1] for m in models], axis=1)
            taus = np.array([kendall_tau(a, b) for a, b in zip(ri, rf, strict=True)])
            tc.tau = (kendall_tau(pi, pf), *metrics.interval(taus))
            _survival(tc, models, rf)
            out.append(tc)
    return out


def _survival(tc: TrackComparison, models: list, field_reps: np.ndarray) -> None:
    """Survivors by the task's simultaneous max-T intervals, family-wise 5 % over its models.

    :func:`gearbench.bench.verdicts.family_intervals`: a detector whose field AUROC lies above 0.5, a depth
    estimator whose field MAE lies below that of ``mean`` (the family of differences to it), all at once.
    """
    from .verdicts import family_intervals

    if tc.kind == "detect":
        low, _ = family_intervals([tc.field[m][0] for m in models], field_reps)
        for m, lo in zip(models, low, strict=True):
            ai, af = tc.ideal[m][0], tc.field[m][0]
            if lo > 0.5:
                tc.survivors.append(m)
            tc.kept[m] = (af - 0.5) / (ai - 0.5) if ai > 0.5 else math.nan
        return
    if DEPTH_REFERENCE not in tc.field:
        return
    ref_f, ref_i = tc.field[DEPTH_REFERENCE][0], tc.ideal[DEPTH_REFERENCE][0]
    others = [m for m in models if m != DEPTH_REFERENCE]
    j = models.index(DEPTH_REFERENCE)
    cols = [models.index(m) for m in others]
    diff_reps = field_reps[:, cols] - field_reps[:, [j]]
    _, high = family_intervals([tc.field[m][0] - ref_f for m in others], diff_reps)
    for m, hi in zip(others, high, strict=True):
        if hi < 0:
            tc.survivors.append(m)
        gain_i = ref_i - tc.ideal[m][0]
        tc.kept[m] = (ref_f - tc.field[m][0]) / gain_i if gain_i > 0 else math.nan


def dataset_specs(records: list, datasets_root) -> dict:
    """{dataset name: DatasetSpec} of the datasets the records name, read from their folders under ``datasets_root``."""
    from pathlib import Path

    from ..datasets import Dataset

    out = {}
    for r in records:
        if r["dataset"] in out:
            continue
        for folder in Path(datasets_root).glob(f"{r['dataset']}-{r['dataset_hash'][:12]}"):
            ds = Dataset.open(folder)
            if ds.digest == r["dataset_digest"]:
                out[r["dataset"]] = ds.spec
        if r["dataset"] not in out:
            raise ValueError(f"the dataset {r['dataset']} ({r['dataset_hash'][:12]}) of the records is not under "
                             f"{datasets_root}: run the config again to build it")
    return out


def _f(x, nd=3) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def markdown(comps: list) -> str:
    """The track comparison as markdown: one τ table, then per task the models' scores on both tracks."""
    if not comps:
        return "No task ran on a paired ideal and field dataset: no track comparison.\n"
    out = ["Kendall τ_b between the models' main scores on the ideal and the field track (same tasks, protocol "
           "and units; unit-bootstrap 95 % interval, the same resample of units and repetitions on both tracks).  "
           "A detector *survives* the sensor chain when its field AUROC lies above 0.5, a depth estimator when its "
           f"field MAE lies below that of `{DEPTH_REFERENCE}`, by the task's simultaneous max-T intervals "
           "(family-wise 5 % over its models; the per-model intervals shown are marginal).  *kept*: the "
           "share of its ideal skill over chance (or over `mean`) it keeps on the field track.\n",
           "| task | ideal / field dataset | models | units | repetitions | τ_b [95 % interval] | survivors |",
           "|---|---|---|---|---|---|---|"]
    for c in comps:
        out.append(f"| {c.task} | {c.ideal_dataset} / {c.field_dataset} | {len(c.ideal)} | {c.n_units} | "
                   f"{c.n_repetitions} | {_f(c.tau[0], 2)} [{_f(c.tau[1], 2)}, {_f(c.tau[2], 2)}] | "
                   f"{len(c.survivors)} of {len(c.kept)} |")
    for c in comps:
        out += ["", f"### {c.task} ({c.main}: ideal → field)", "",
                f"| model | ideal {c.main} | field {c.main} | kept | survives |", "|---|---|---|---|---|"]
        sign = 1 if c.main == "auroc" else -1
        for m in sorted(c.ideal, key=lambda k: -sign * c.ideal[k][0] if math.isfinite(c.ideal[k][0]) else math.inf):
            i, f = c.ideal[m], c.field[m]
            out.append(f"| {m} | {_f(i[0])} [{_f(i[1])}, {_f(i[2])}] | {_f(f[0])} [{_f(f[1])}, {_f(f[2])}] | "
                       f"{_f(c.kept.get(m, math.nan), 2)} | {'yes' if m in c.survivors else 'no'} |")
    return "\n".join(out) + "\n"


def findings(comps: list) -> list:
    """Sentences for the README's findings: τ per task and who survives."""
    out = []
    for c in comps:
        lost = sorted(m for m in c.kept if m not in c.survivors)
        out.append(f"* **{c.task}, ideal → field track** ({c.ideal_dataset} → {c.field_dataset}, {c.n_units} units, "
                   f"{c.n_repetitions} repetition(s)): Kendall τ_b = {_f(c.tau[0], 2)} [{_f(c.tau[1], 2)}, "
                   f"{_f(c.tau[2], 2)}]; {len(c.survivors)} of {len(c.kept)} models survive the sensor chain"
                   + (f" ({', '.join(c.survivors)})" if c.survivors else "")
                   + (f"; lost: {', '.join(lost)}." if lost else "."))
    return out


def split_tracks(records: list, specs: dict) -> tuple[list, list]:
    """(ideal-tier records, field-tier records) by the tier of the dataset each names."""
    ideal = [r for r in records if getattr(specs[r["dataset"]], "tier", "ideal") == "ideal"]
    return ideal, [r for r in records if getattr(specs[r["dataset"]], "tier", "ideal") != "ideal"]
