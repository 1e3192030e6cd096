"""The sim→real task: train on a simulated dataset, test on a labelled recording set, grouped by machine.

Protocol: the detector is fitted on every recording of the simulated dataset (its units are the
machines of the fit; the deployed threshold comes from its held-out units, :mod:`.detector`); no
measured recording is seen before scoring.  A recording's score is the largest score of its valid
windows (any channel); a recording with no valid window is not scored and is named in the record.
AUROC (the Mann–Whitney statistic, ties ½) and its 95 % percentile interval by the machine
bootstrap of :class:`gearbench.bench.metrics.UnitBootstrap` (the recordings of one gearbox are
resampled together, as the benchmark resamples simulated units), realised FPR / TPR at the deployed
threshold.  The set's labels must say ``cracked`` for every recording.
"""

from __future__ import annotations

import math

import numpy as np


def evaluate(scores, det, *, n_boot: int | None = None, seed: int = 0) -> dict:
    """The sim→real record of a scored set (``scores`` from :func:`.score.score_set`)."""
    from ..bench.metrics import StratifiedAUROC, UnitBootstrap, interval
    from ..bench.tasks import get

    task = get("sim_to_real")
    if "label_cracked" not in scores.columns or scores["label_cracked"].isna().any():
        raise ValueError("the sim→real task needs labels = {cracked = true|false} on every recording of the set")
    valid = scores[scores["valid"]]
    per = valid.groupby("recording", sort=False).agg(score=("score", "max"), machine=("machine", "first"),
                                                     cracked=("label_cracked", "first"))
    unscored = sorted(set(scores["recording"]) - set(per.index))
    y = per["cracked"].astype(bool).to_numpy()
    if y.all() or not y.any():
        raise ValueError(f"the sim→real task needs healthy and cracked scored recordings, got {int(y.sum())} "
                         f"cracked of {y.size}")
    if n_boot is None:
        from .. import _settings as T

        n_boot = T.default("n_boot")
    boot = UnitBootstrap(per["machine"].to_numpy(), n_boot=n_boot, seed=seed)
    col = boot.columns(per["machine"].to_numpy())
    stat = StratifiedAUROC(y, per["score"].to_numpy(), np.zeros(y.size, dtype=int), col, boot.units.size)
    point, reps = boot.replicates(stat)
    flagged = per["score"].to_numpy() > det.threshold_
    lo, hi = interval(reps)
    return {**task.identity(), "n_recordings": int(y.size), "n_machines": int(boot.units.size),
            "auroc": point, "auroc_interval": [lo, hi], "threshold": det.threshold_,
            "fpr": float(flagged[~y].mean()), "tpr": float(flagged[y].mean()),
            "unscored_recordings": unscored, "n_boot": n_boot, "bootstrap_seed": seed,
            "note": None if boot.units.size >= 3 else
            f"{boot.units.size} machine(s): the interval over machines is not informative",
            "per_recording": {k: {"score": float(r.score), "cracked": bool(r.cracked), "machine": r.machine,
                                  "alarm": bool(r.score > det.threshold_) if math.isfinite(r.score) else False}
                              for k, r in per.iterrows()}}
