"""Declared, versioned benchmark tasks and their leakage-safe resampling protocol.

A :class:`Task` names its kind (``detect`` or ``depth``), the split rule, the main score and the
resampling protocol.  A changed task is a new version, not an edit: the version, the protocol and the
dataset's content hash go into every result record.

Protocol (version 2): **repeated grouped K-fold over units** (simulated gearboxes).  Repetition *r*
permutes the units with ``numpy.random.default_rng([protocol_seed, r])`` and cuts them into ``folds``
near-equal folds; in fold *f* the units of fold *f* are tested, those of fold *f + 1 (mod K)* are the
validation units (hyper-parameter selection, alarm-threshold calibration) and the rest are the
training units.  So every unit is tested exactly once per repetition, and train / validation / test
are disjoint by unit in every fold: a model that memorises a unit or a recording cannot carry that
knowledge to the test set.  A benchmark seed *selects the repetition* (seed *r* → repetition *r*), so
seeds vary the test units as well as the models' randomness.  A dataset with fewer units than
``folds`` gets one fold per unit (at least 3 units).  (Version 1 had one fixed 50/25/25 unit split by
a ``split_seed``; its records are not comparable and are not reused.)

Shift tracks additionally hold out an operating condition: train and validation use the units of
their split *and* the training conditions, test uses the test units *and* the held-out conditions
(``holdout``: a column of the recordings table and the values held out).  ``early`` restricts test
and validation recordings to healthy + CL ≤ 10 %.

**Monitoring** tasks (``own_baseline=True``, the own-baseline method of condition monitoring: the
same gearbox measured when new and later, aligned TSAs subtracted) give every gearbox its own healthy
*commissioning recordings*: the healthy recordings of the dataset's first scenario (every SNR and draw)
at each (unit, speed, load).  They are never trained on, calibrated on or tested; a detector whose
``fit`` / ``decision_function`` name ``X_baseline`` receives, row by row, the mean of the commissioning
inputs of the row's own (unit, speed, load) (:meth:`Task.commissioning`), for the training, validation
and test units alike.  The test set is the other healthy recordings and the cracked ones.  ``early``
stays the fleet-only variant (no own baseline).

Built-in tasks (``TASKS``):

=================  ======  ==============================================================
name               kind    test set
=================  ======  ==============================================================
detect             detect  all test recordings
early              detect  healthy + cracks with CL ≤ 10 %
depth              depth   all test recordings (healthy depth 0)
depth_heldout      depth   every second crack depth of the grid, unseen in training
shift_speed        detect  the highest speed of the dataset, unseen in training
shift_load         detect  the highest load, unseen in training
shift_snr          detect  the lowest SNR, unseen in training
shift_scenario     detect  the last scenario of the dataset, unseen in training
monitor            detect  own baseline: commissioning recordings per gearbox, all levels
monitor_early      detect  own baseline, healthy + cracks with CL ≤ 10 %
=================  ======  ==============================================================

Recording-set tasks (``RECORDING_TASKS``, not run by the benchmark runner): ``sim_to_real`` trains on
the whole simulated dataset and tests on a labelled recording set (measured), intervals over its
machines (``gearbench score --evaluate``, :mod:`gearbench.recordings.simreal`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Task:
    """A benchmark task: what is predicted, its main score, test-set restriction and protocol."""

    name: str
    kind: str  # "detect" | "depth"
    version: int = 2
    main_score: str = "auroc"
    description: str = ""
    max_cl: float | None = None  # test set restricted to healthy + CL ≤ max_cl
    holdout: str | None = None  # column held out for shift tracks
    holdout_rule: str = "max"  # "max" | "min" | "last"
    repetitions: int = 5  # benchmark seeds 0 .. repetitions-1 select a repetition
    folds: int = 5
    protocol_seed: int = 12345
    own_baseline: bool = False  # monitoring task: per-gearbox healthy commissioning recordings
    extra: dict = field(default_factory=dict, compare=False)
    test_on: str = "dataset"  # "dataset" (its test units) | "recording_set" (sim→real)

    def commissioning(self, meta) -> tuple[np.ndarray, np.ndarray]:
        """``(is_commissioning, group)``: the commissioning rows and every row's (unit, speed, load) group.

        Commissioning rows: the healthy recordings of the first scenario (in table order).  Raises
        ValueError when the dataset has a single scenario (nothing would be left to test healthy) or a
        group without commissioning recordings.
        """
        scen = list(dict.fromkeys(meta["scenario"].tolist()))
        if len(scen) < 2:
            raise ValueError(f"task {self.name}: needs at least two scenarios (the first gives the commissioning "
                             f"recordings), the dataset has {scen}")
        comm = (~meta["cracked"].to_numpy().astype(bool)) & (meta["scenario"].to_numpy() == scen[0])
        keys = meta[["unit", "speed_rpm", "load_nm"]].astype(float).to_numpy()
        _, group = np.unique(keys, axis=0, return_inverse=True)
        group = np.asarray(group).ravel()
        missing = np.setdiff1d(group, group[comm])
        if missing.size:
            raise ValueError(f"task {self.name}: {missing.size} (unit, speed, load) group(s) without commissioning "
                             "recordings")
        return comm, group

    def holdout_values(self, meta) -> list:
        """Values of the held-out column that form the test side of a shift track (empty without one)."""
        if self.holdout is None:
            return []
        vals = list(dict.fromkeys(meta[self.holdout].tolist()))  # order of first appearance
        if len(vals) < 2:
            raise ValueError(f"task {self.name}: column {self.holdout!r} has a single value {vals}; "
                             "a shift track needs at least two")
        if self.holdout_rule == "max":
            return [max(vals)]
        if self.holdout_rule == "min":
            return [min(vals)]
        if self.holdout_rule == "alternate":  # every second non-zero value, sorted
            nonzero = sorted(v for v in vals if v != 0)
            return nonzero[1::2]
        return [vals[-1]]

    def protocol(self) -> dict:
        """The resampling protocol (stored in every record)."""
        if self.test_on == "recording_set":
            return {"scheme": "train on the simulated dataset, test on a recording set", "repetitions": 1,
                    "folds": 1, "validation": "held-out simulated units", "interval": "bootstrap over machines"}
        out = {"scheme": "repeated grouped k-fold over units", "repetitions": self.repetitions,
               "folds": self.folds, "validation": "next fold", "protocol_seed": self.protocol_seed}
        if self.own_baseline:
            out["commissioning"] = "healthy recordings of the first scenario, per (unit, speed, load)"
        return out

    def check_seed(self, seed: int) -> int:
        """A benchmark seed selects a repetition: it must lie in [0, repetitions)."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < self.repetitions:
            raise ValueError(f"seed = {seed!r} is outside the allowed range [0, {self.repetitions - 1}]: "
                             f"task {self.name} v{self.version} declares {self.repetitions} repetitions "
                             "and a seed selects one")
        return int(seed)

    def unit_folds(self, units, seed: int) -> list[dict]:
        """Units of train / val / test of every fold of repetition ``seed`` (sorted arrays)."""
        seed = self.check_seed(seed)
        units = np.unique(np.asarray(units))
        if units.size < 3:
            raise ValueError(f"task {self.name}: needs at least 3 units, the dataset has {units.size}")
        k = min(self.folds, units.size)
        perm = units[np.random.default_rng([self.protocol_seed, seed]).permutation(units.size)]
        parts = np.array_split(perm, k)
        out = []
        for f in range(k):
            v = (f + 1) % k
            train = np.concatenate([p for j, p in enumerate(parts) if j not in (f, v)])
            out.append({"train": np.sort(train), "val": np.sort(parts[v]), "test": np.sort(parts[f])})
        return out

    def splits(self, meta, seed: int) -> list[dict]:
        """Row indices of ``meta`` in train / val / test of every fold of repetition ``seed``."""
        unit = meta["unit"].to_numpy()
        held = None
        if self.holdout is not None:
            held = np.isin(meta[self.holdout].to_numpy(), self.holdout_values(meta))
        small = None
        if self.max_cl is not None:
            cl = meta["crack_level_pct"].to_numpy()
            small = (~meta["cracked"].to_numpy()) | (cl <= self.max_cl + 1e-9)
        y = meta["cracked"].to_numpy()
        comm = self.commissioning(meta)[0] if self.own_baseline else np.zeros(len(meta), dtype=bool)
        out = []
        for f, us in enumerate(self.unit_folds(unit, seed)):
            masks = {k: np.isin(unit, v) & ~comm for k, v in us.items()}
            if held is not None:
                masks["train"] &= ~held
                masks["val"] &= ~held
                masks["test"] &= held
            if small is not None:
                masks["test"] &= small
                masks["val"] &= small
            rows = {k: np.flatnonzero(m) for k, m in masks.items()}
            for k, ix in rows.items():
                if ix.size == 0:
                    raise ValueError(f"task {self.name}: the {k} split of fold {f} is empty for this dataset")
                if self.kind == "detect" and (y[ix].all() or not y[ix].any()):
                    raise ValueError(f"task {self.name}: the {k} split of fold {f} needs healthy and cracked "
                                     "recordings")
            out.append({**rows, "units": us})
        return out

    def target(self, meta, idx):
        """Targets of rows ``idx``: cracked (0/1) for a detection task, else the depth (mm)."""
        if self.kind == "detect":
            return meta["cracked"].to_numpy()[idx].astype(int)
        return meta["depth_mm"].to_numpy()[idx].astype(float)

    def identity(self) -> dict:
        """Task fields stored in every record: name, version, kind, main score and protocol."""
        return {"task": self.name, "task_version": self.version, "kind": self.kind,
                "main_score": self.main_score, "protocol": self.protocol()}


TASKS = {
    "detect": Task("detect", "detect", description="healthy vs cracked, all crack levels"),
    "early": Task("early", "detect", max_cl=10.0,
                  description="healthy vs cracked with CL <= 10 % (early cracks)"),
    "depth": Task("depth", "depth", main_score="mae_mm", description="crack depth regression (mm)"),
    "depth_heldout": Task("depth_heldout", "depth", main_score="mae_mm", holdout="depth_mm",
                          holdout_rule="alternate",
                          description="crack depth (mm) at depths never seen in training (every second level)"),
    "shift_speed": Task("shift_speed", "detect", holdout="speed_rpm", holdout_rule="max",
                        description="detection at an unseen (highest) speed"),
    "shift_load": Task("shift_load", "detect", holdout="load_nm", holdout_rule="max",
                       description="detection at an unseen (highest) load"),
    "shift_snr": Task("shift_snr", "detect", holdout="snr_db", holdout_rule="min",
                      description="detection at an unseen (lowest) SNR"),
    "shift_scenario": Task("shift_scenario", "detect", holdout="scenario", holdout_rule="last",
                           description="detection on an unseen propagation scenario"),
    "monitor": Task("monitor", "detect", own_baseline=True,
                    description="monitoring: each gearbox with its own healthy commissioning recordings"),
    "monitor_early": Task("monitor_early", "detect", own_baseline=True, max_cl=10.0,
                          description="monitoring with own baseline, healthy vs CL <= 10 %"),
}

#: tasks tested on a user's recording set (sim→real), looked up by :func:`get` too
RECORDING_TASKS = {
    "sim_to_real": Task("sim_to_real", "detect", repetitions=1, folds=1, test_on="recording_set",
                        description="trained on simulation, tested on a labelled recording set (by machine)"),
}

#: larger is better for these scores
HIGHER_IS_BETTER = {"auroc": True, "mae_mm": False, "mae_cl_points": False}


def get(name: str) -> Task:
    """The registered task ``name`` (``ValueError`` naming the registered ones if unknown)."""
    if name in RECORDING_TASKS:
        return RECORDING_TASKS[name]
    if name not in TASKS:
        from .._validate import did_you_mean

        raise ValueError(f"task = {name!r} is not one of {sorted(TASKS)}{did_you_mean(name, TASKS)}")
    return TASKS[name]
