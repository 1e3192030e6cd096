"""The FEM-tabulated stiffness path (``method="fem"``, the default) against FEM solutions it was not built from.

Physical validation against our FEM (gearbench.fem: plane strain, whole gear, frictionless crack-face contact):
``gearbench/data/fem/check_*.json`` and ``gearbench/data/fem/set_*.json`` hold solutions at 16 contact points
and crack depths that are not the table's (17 points; depths between the held-out ones), so the checks test the
interpolation in the contact point, the depth and (off-node cases) the start tangent and the crack angle.  Tolerances:
the acceptance of the path (1 percentage point of the pair-stiffness change, 1 % of the healthy pair, 5 % of each
healthy term) where the achieved error is within a factor 10 of it; tighter bounds, about 10× the achieved
error, where it is far smaller (quoted per test, from ``python experiments/fem_validation.py``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import gearbench as gb
from gearbench.fem import reference as R
from gearbench.stiffness import FINE_GRID
from gearbench.stiffness.fem_table import crack_increase, load_table
from gearbench.stiffness.pair import pair_terms


def _fem_change(name, start, d):
    base = R.load(f"set_{name}")
    c0 = R.pair_compliance(base)
    if start == "base":
        return (c0 / R.pair_compliance(base, d) - 1) * 100
    nom = R.TABLE_NOMINAL
    cp = R.case(R.load(f"check_{name}"), "pinion", depth_mm=d, start=nom["start_deg"],
                angle_deg=nom["angle_deg"])["contact_compliance"]
    return (c0 / R.pair_compliance(base, c_pinion=cp) - 1) * 100


def _model_change(system, s, crack):
    c = pair_terms(system, s, [None, crack], FINE_GRID, method="fem")["pair"]
    return (c[0] / c[1] - 1) * 100


@pytest.mark.parametrize("name", ["table_A", "table_B", "check_A", "check_B"])
def test_cached_tables_match_their_inputs(name):
    """Each table and check file was made from the current inputs (digest), so a stale one is an error."""
    R.check(name, R.reference_inputs(name))


@pytest.mark.parametrize("name", ["A", "B"])
def test_the_interpolant_returns_the_table_at_its_nodes(name):
    """At the tabulated depths the depth interpolant returns the FEM's compliance increase (to rounding)."""
    t = load_table(name)
    for key in (t.nominal, ("base", t.nominal[1])):
        q, dc = t.curves[key]
        start = "base" if key[0] == "base" else math.radians(key[0])
        got = crack_increase(t, q, start, math.radians(key[1]))
        np.testing.assert_allclose(got, dc, rtol=1e-12, atol=1e-24)


@pytest.mark.parametrize("name", ["A", "B"])
@pytest.mark.parametrize("start", ["iso30", "base"])
def test_crack_change_matches_held_out_fem(name, start):
    """Worst gap of the default's pair-stiffness change to the FEM at every held-out depth (0.1 mm to the largest
    depth of the check files) and every contact point: within 1 percentage point (the acceptance)."""
    system = gb.presets.get(name).with_(crack_start=start)
    s = np.asarray(R.load(f"set_{name}")["cases"][0]["s"])
    depths = R.CHECK_DEPTHS_MM[name] if start == "iso30" else R.DEPTHS_MM[name]
    for d in depths:
        gap = np.max(np.abs(_model_change(system, s, gb.Crack(d * 1e-3)) - _fem_change(name, start, d)))
        assert gap <= 1.0, (name, start, d, gap)


@pytest.mark.parametrize("name", ["A", "B"])
def test_variation_between_the_arms_matches_fem(name):
    """Start tangent and crack angle off the table's nodes (the off-node cases of gearbench/data/fem/check_*.json):
    within 2 pp.

    The variation surface is first order (the two arm corrections added, no cross term; set B's arms at three
    depths): achieved 1.5 pp at its worst (set B, 33°/66°, 1.8 mm, at the tip contact), so the bound is 2 pp,
    not the nominal crack's 1 pp."""
    base = R.load(f"set_{name}")
    s = np.asarray(base["cases"][0]["s"])
    chk = R.load(f"check_{name}")
    for tau, ang, d in R.CHECK_OFF_NODE:
        cp = R.case(chk, "pinion", depth_mm=d, start=tau, angle_deg=ang)["contact_compliance"]
        fem = (R.pair_compliance(base) / R.pair_compliance(base, c_pinion=cp) - 1) * 100
        got = _model_change(gb.presets.get(name).with_(crack_start=math.radians(tau)), s,
                            gb.Crack(d * 1e-3, math.radians(ang)))
        assert np.max(np.abs(got - fem)) <= 2.0, (name, tau, ang, d)


@pytest.mark.parametrize("name", ["A", "B"])
def test_every_healthy_term_matches_the_fem_split(name):
    """Healthy, at the 16 reference points (not the table's 17): pair within 1 %, tooth + foundation and local
    contact of each gear within 5 % of the FEM's split (the acceptance)."""
    data = R.load(f"set_{name}")
    s = np.asarray(data["cases"][0]["s"])
    hp, hg = R.case(data, "pinion"), R.case(data, "gear")
    got = pair_terms(gb.presets.get(name), s, settings=FINE_GRID, method="fem")
    np.testing.assert_allclose(got["pair"][0], R.pair_compliance(data), rtol=0.01)
    np.testing.assert_allclose(got["tooth_p"], hp["compliance"], rtol=0.05)
    np.testing.assert_allclose(got["tooth_g"], hg["compliance"], rtol=0.05)
    np.testing.assert_allclose(got["local_p"], hp["contact_compliance"] - hp["compliance"], rtol=0.05)
    np.testing.assert_allclose(got["local_g"], hg["contact_compliance"] - hg["compliance"], rtol=0.05)


def test_km_scales_with_youngs_modulus_and_slices_act_in_parallel():
    """Linear elasticity: E × 1.1 gives Km × 1.1 (to rounding); a uniform crack gives the same Km on 1 slice as
    on 20; a partial-width crack lies between healthy and the through crack of its depth."""
    a = gb.presets.get("A")
    mat = a.material
    stiff = a.with_(material=type(mat)(mat.youngs_modulus * 1.1, mat.poisson_ratio, mat.density))
    crack = gb.Crack(1.0e-3)
    k0 = gb.mesh_stiffness(a, crack, points_per_mesh=20, n_slices=4).km
    np.testing.assert_allclose(gb.mesh_stiffness(stiff, crack, points_per_mesh=20, n_slices=4).km, 1.1 * k0,
                               rtol=1e-12)
    np.testing.assert_allclose(gb.mesh_stiffness(a, crack, points_per_mesh=20, n_slices=1).km,
                               gb.mesh_stiffness(a, crack, points_per_mesh=20, n_slices=20).km, rtol=1e-12)
    ms = gb.mesh_stiffness(a, [None, gb.Crack(1.0e-3, length=8e-3), crack], points_per_mesh=20, n_slices=10)
    w = ms.cracked_window()
    assert np.all(ms.km[2, w] < ms.km[1, w])
    assert np.all(ms.km[1, w] < ms.km[0, w])


def test_km_falls_monotonically_with_depth():
    """On a fine grid of depths (0 … 2.7 mm, set A, iso30, 70°) the cracked pair stiffness never rises with depth
    (monotone FEM data, PCHIP: no overshoot); rounding allowance 1e-9 relative."""
    a = gb.presets.get("A")
    s = np.asarray(R.load("set_A")["cases"][0]["s"])
    depths = np.linspace(0.0, 2.7e-3, 55)
    c = pair_terms(a, s, [gb.Crack(float(d)) if d > 0 else None for d in depths], FINE_GRID, method="fem")["pair"]
    assert np.all(np.diff(c, axis=0) >= -1e-9 * c[:-1])


def test_out_of_table_requests_are_refused():
    """Beyond the tabulated depth, start range or angle range, or a geometry without a table: ValueError naming
    the value and the allowed range; never an extrapolation."""
    a = gb.presets.get("A")
    with pytest.raises(ValueError, match=r"depth = .* allowed range"):
        gb.mesh_stiffness(a, gb.Crack(2.9e-3), FINE_GRID, points_per_mesh=20)
    with pytest.raises(ValueError, match="crack angle = 50 deg is outside the allowed range"):
        gb.mesh_stiffness(a, gb.Crack(1e-3, math.radians(50.0)), FINE_GRID, points_per_mesh=20)
    with pytest.raises(ValueError, match="start tangent = 40 deg is outside the allowed range"):
        gb.mesh_stiffness(a.with_(crack_start=math.radians(40.0)), gb.Crack(1e-3), FINE_GRID,
                          points_per_mesh=20)
    with pytest.raises(ValueError, match="base-circle table"):
        gb.mesh_stiffness(a.with_(crack_start="base"), gb.Crack(1e-3, math.radians(72.0)), FINE_GRID,
                          points_per_mesh=20)
    from dataclasses import replace

    other = a.with_(pair=replace(a.pair, pinion=replace(a.pinion, bore_radius=9e-3)))
    with pytest.raises(ValueError, match="tabulated preset"):
        gb.mesh_stiffness(other, None, FINE_GRID, points_per_mesh=20)
