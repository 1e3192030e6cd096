"""Recordings: one type for simulated and measured vibration, file loaders, speed and angle, scoring.

* :mod:`.recording` — :class:`Recording`, :class:`GearTrain`, :class:`Stage`, :class:`Channel`;
* :mod:`.loaders` — CSV / TSV (.gz), NPZ, WAV, MAT v5 / v7.3, Parquet;
* :mod:`.recording_set` — the TOML recording-set file;
* :mod:`.speed` — tachometer, virtual tachometer, declared speed; angular resampling;
* :mod:`.features` — per-window features of a recording, each refused or NaN with its reason;
* :mod:`.detector` — a window detector fitted on simulated recordings, saved without pickle;
* :mod:`.simulated` — simulated datasets and records as :class:`Recording` objects;
* :mod:`.score` and :mod:`.cli` — ``gearbench score`` (and ``gearbench features --recordings``).

Names are imported on first use (PEP 562), so the command line loads no numerical library early.
"""

from __future__ import annotations

from .._lazy import lazy_names

_LAZY = {"Channel": ".recording", "GearTrain": ".recording", "Recording": ".recording", "Stage": ".recording",
         "channel_quality": ".recording", "load_recording_set": ".recording_set", "read_signals": ".loaders",
         "recordings_from_dataset": ".simulated", "recording_from_record": ".simulated"}


__getattr__, __dir__ = lazy_names(__name__, _LAZY)


__all__ = sorted(_LAZY)
