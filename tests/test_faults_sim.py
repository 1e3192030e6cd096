"""Fault injection on the simulator's inputs: wrong types, absurd sizes,
physically meaningless speeds and rates.  Each must be refused at once with an error that names
the argument, the value and (for ranges) the allowed range, never hang, allocate or return NaNs."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import gearbench as gb
from gearbench import Crack
from gearbench.datasets import DatasetSpec, load_spec
from gearbench.dynamics import simulate
from gearbench.dynamics.simulate import MAX_BYTES

A = gb.presets.get("A")
S = gb.SimulationSettings
SPEC = {"name": "t", "scenarios": ["uniform"], "depths_mm": [0.0, 0.5], "speeds_rpm": [2400.0], "loads_nm": [60.0],
        "snr_db": [20.0]}


@pytest.mark.parametrize(("call", "exc", "name"), [
    (lambda: simulate("A"), TypeError, "system"),
    (lambda: simulate(A, 5), TypeError, "cracks"),
    (lambda: simulate(A, [None, 5]), TypeError, r"cracks\[1\]"),
    (lambda: simulate(A, "crack"), TypeError, "cracks"),
    (lambda: simulate(A, None, {"fs": 1e5}), TypeError, "settings"),
    (lambda: simulate(A, None, dofs="yes"), TypeError, "dofs"),
    (lambda: gb.mesh_stiffness(A, 5), TypeError, "crack"),
    (lambda: gb.mesh_stiffness("A", None), TypeError, "system"),
    (lambda: gb.presets.get(["A"]), TypeError, "preset"),
    (lambda: A.with_(material="steel"), TypeError, "material"),
    (lambda: A.with_(pair="25/30"), TypeError, "pair"),
    (lambda: A.with_(speed="fast"), TypeError, "speed"),
    (lambda: A.with_(mass_p="heavy"), TypeError, "mass_p"),
    (lambda: Crack(depth="1"), TypeError, "depth"),
    (lambda: Crack(depth=1e-3, length="full"), TypeError, "length"),
    (lambda: S(fs="200k"), TypeError, "fs"),
])
def test_wrong_types_name_the_argument(call, exc, name):
    with pytest.raises(exc, match=name):
        call()


def test_a_crawling_speed_is_refused_at_once():
    """speed_p = 1e-3 rad/s used to hang (5·10⁹ samples for 4 revolutions): now a ValueError naming
    the field, the value and the allowed range, in well under a second."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"speed_p = 0.001 is outside the allowed range \[1, 10000\]"):
        A.with_(speed_p=1e-3)
    assert time.perf_counter() - t0 < 0.5


def test_a_huge_simulation_is_refused_before_allocating():
    """The output size is estimated first; above the limit the error gives the estimate.  The limit
    is configurable: a normal run is refused under a tiny limit and runs under a large one."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"MiB .*above the limit max_bytes"):
        simulate(A, [None] * 4, S(revolutions=2e4))          # 4 × 8e7 samples ≈ 2.4 GiB
    assert time.perf_counter() - t0 < 1.0
    st = S(revolutions=1.2, drop_revolutions=0.2)
    with pytest.raises(ValueError, match="max_bytes"):
        simulate(A, None, st, max_bytes=10_000)
    assert simulate(A, None, st, max_bytes=MAX_BYTES)[0].yp.size == 5000
    with pytest.raises(ValueError, match="max_bytes"):
        simulate(A, None, st, max_bytes=-1)


def test_mesh_frequency_above_nyquist_is_refused():
    """At 9000 rad/s the mesh frequency of set A is 35.8 kHz: above fs/2 at 50 kHz (the signal
    would alias), although fs is above twice the highest eigenfrequency."""
    fast = A.with_(speed_p=9000.0)
    with pytest.raises(ValueError, match=r"speed_p = 9000.0 rad/s .*mesh frequency 35809.9 Hz.*Nyquist"):
        simulate(fast, None, S(fs=50e3, revolutions=2))


@pytest.mark.parametrize(("kw", "name"), [
    ({"fs": math.inf}, "fs"), ({"fs": 2e7}, "fs"), ({"fs": -1.0}, "fs"), ({"fs": math.nan}, "fs"),
    ({"steady_state_tol": 0.5}, "steady_state_tol"), ({"accuracy_check": "some"}, "accuracy_check"),
])
def test_settings_out_of_range(kw, name):
    with pytest.raises(ValueError, match=name):
        S(**kw)


@pytest.mark.parametrize("snr", [math.inf, math.nan, 200.0, -50.0])
def test_snr_out_of_range(snr):
    with pytest.raises(ValueError, match="snr_db"):
        simulate(A, None, S(revolutions=1.2, drop_revolutions=0.2), snr_db=snr)


def test_fs_inf_in_a_dataset_toml_names_the_key(tmp_path):
    """``fs = inf`` in a dataset TOML is a validation error naming the key (it used to be an
    OverflowError from round(inf))."""
    path = tmp_path / "d.toml"
    path.write_text('[dataset]\nname = "t"\nscenarios = ["uniform"]\ndepths_mm = [0.0, 0.5]\n'
                    'speeds_rpm = [2400.0]\nloads_nm = [60.0]\nsnr_db = [20.0]\nfs = inf\n')
    with pytest.raises(ValueError, match=r"fs: .*(finite|less than)"):
        load_spec(path)


@pytest.mark.parametrize(("kw", "name"), [
    ({"speeds_rpm": [1e-3]}, "speeds_rpm"),
    ({"speeds_rpm": [math.inf]}, "speeds_rpm"),
    ({"speeds_rpm": [24000.0], "fs": 50e3}, "speeds_rpm"),     # 3rd mesh harmonic + 3 sidebands > 25 kHz
    ({"snr_db": [120.0]}, "snr_db"),
    ({"fs": 1e8}, "fs"),
])
def test_dataset_spec_bounds(kw, name):
    with pytest.raises(ValueError, match=name):
        DatasetSpec(**{**SPEC, **kw})


def test_an_over_damped_mode_sets_the_automatic_substeps_from_the_damped_eigenvalues(caplog):
    """8-DOF set A at 50 kHz: the undamped bound (13.8 kHz) would give 2 substeps, outside DP5's stability region
    for the over-damped 32 kHz mode (such a run diverged until SIMULATOR_VERSION 5); the automatic step is now the
    damped system's bound from the start: more substeps than the undamped bound, no divergence, no retry, and the
    run equals an explicit run at those substeps bit for bit.  The 6-DOF model has no over-damped mode: its
    damped bound is the undamped one (|λ| of an under-damped mode is its undamped frequency to within the
    rounding of the substep count)."""
    import logging

    import gearbench as gb
    from gearbench.dynamics.simulate import OMEGA_H, auto_substeps, prepare, stable_substeps

    sys_a = gb.presets.get("A")
    st = gb.SimulationSettings(model="8dof", revolutions=1.3, fs=50000.0)
    prob = prepare(sys_a, [None], st)
    undamped = math.ceil(2 * math.pi * prob.fmax * prob.dt / OMEGA_H["dp5"])
    assert auto_substeps(prob) == stable_substeps(prob) > undamped
    with caplog.at_level(logging.WARNING, logger="gearbench.dynamics.simulate"):
        rec = gb.simulate(sys_a, [None], st)[0]
    assert "diverged" not in caplog.text
    n = rec.provenance["substeps"]
    assert n >= stable_substeps(prob)
    again = gb.simulate(sys_a, [None], gb.SimulationSettings(model="8dof", revolutions=1.3, fs=50000.0,
                                                             substeps=n))[0]
    np.testing.assert_array_equal(rec.yp, again.yp)
    six = prepare(sys_a, [None], gb.SimulationSettings(model="6dof", revolutions=1.3, fs=50000.0))
    assert auto_substeps(six) == math.ceil(2 * math.pi * six.fmax * six.dt / OMEGA_H["dp5"])
