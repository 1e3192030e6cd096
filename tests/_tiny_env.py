"""The tiny :class:`GearInspectionEnv` of the environment tests: few depths and draws, short records, fast growth.

``tiny_config(**kw)``: its keyword arguments (the operating points and the horizon are each module's own);
``env_fixtures(config, other=...)``: the module-scoped fixtures ``cache`` (a bank folder), ``env`` and a
second environment on bank seed 1, for a module to bind to names of its own.
"""

from __future__ import annotations

import pytest

from gearbench.envs.gear_inspection import GearInspectionEnv

MEAS = {"revolutions": 3.0, "points_per_mesh": 20, "n_slices": 5}
#: flaws of 150 µm initiating within tens of hours
GROWTH = {"initiation_scale_hours": 20.0, "initial_depth_median": 150e-6}


def tiny_config(**kw) -> dict:
    """Keyword arguments of a tiny environment: 5 depths, 16 draws, ``MEAS``, ``GROWTH``, no progress bar; ``kw``."""
    return {"n_depths": 5, "n_draws": 16, "progress": False, "measurement": MEAS, "growth": GROWTH, **kw}


def env_fixtures(config: dict, other: str = "env_other_bank"):
    """(cache, env, other) module-scoped fixtures: a bank folder, ``GearInspectionEnv(**config)`` on it, and the
    same on bank seed 1 (fixture name ``other``)."""

    @pytest.fixture(scope="module", name="cache")
    def cache(tmp_path_factory):
        return str(tmp_path_factory.mktemp("c"))

    @pytest.fixture(scope="module", name="env")
    def env(cache):
        return GearInspectionEnv(cache_dir=cache, **config)

    @pytest.fixture(scope="module", name=other)
    def other_bank(cache):
        return GearInspectionEnv(cache_dir=cache, bank_seed=1, **config)

    return cache, env, other_bank
