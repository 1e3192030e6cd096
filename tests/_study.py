"""``experiments/calibration_study.py`` loaded as a module (its generator, truths and cells), for the tests."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def calibration_study():
    """The calibration study script as a module (not on the import path: it lives in ``experiments/``)."""
    spec = importlib.util.spec_from_file_location("calibration_study", ROOT / "experiments" / "calibration_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
