"""The finite-element reference (gearbench.fem): analytic checks, the generated tooth, one small solve,
and the cached results (gearbench/data/fem) against their inputs and against the potential-energy method."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import gearbench as gb
from gearbench.fem import reference as R
from gearbench.stiffness import FINE_GRID
from gearbench.stiffness.pair import pair_terms

ROOT = Path(__file__).resolve().parents[1]


def _fem():
    pytest.importorskip("skfem")
    pytest.importorskip("triangle")


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_fem_cantilever_matches_timoshenko_goodier(plane):
    """Timoshenko & Goodier §21 exact cantilever (parabolic end shear), L/D = 5: end deflection.
    Achieved 6e-7 relative (P2 elements reproduce the cubic field almost exactly); tolerance 1e-5."""
    _fem()
    from gearbench.fem import analytic

    fe, ex = analytic.cantilever(plane)
    assert fe == pytest.approx(ex, rel=1e-5)


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_fem_thick_ring_matches_lame(plane):
    """Lamé ring with a fixed bore and outer pressure: radial displacement at mid-radius and at the
    outer radius.  Achieved 7e-5 (polygonal boundary); tolerance 1e-3."""
    _fem()
    from gearbench.fem import analytic

    for fe, ex in analytic.ring(plane, n=128):
        assert fe == pytest.approx(ex, rel=1e-3)


@pytest.mark.parametrize("name", ["A", "B"])
def test_generated_fillet_is_the_offset_of_the_trochoid(name):
    """The rack-generated fillet lies at distance ρ from the trochoid of the tip-round centre (the
    offset-curve definition, checked independently of the law-of-gearing construction), starts on the
    root circle and meets the involute at the form circle with a continuous tangent."""
    for g in (gb.presets.get(name).pinion, gb.presets.get(name).gear):
        x_c, y_c, rho = g._cutter_round()
        r = g.pitch_radius
        ends = sorted([-x_c / r, (y_c / math.tan(g.pressure_angle) - x_c) / r])
        phi = np.linspace(ends[0] - 0.05, ends[1] + 0.05, 4001)
        c, s = np.cos(phi), np.sin(phi)
        cx, cy = x_c + r * phi, np.full_like(phi, r + y_c)
        troch = np.column_stack([c * cx - s * cy, s * cx + c * cy])
        h, u, _ = g.fillet_points(101)
        d = np.min(np.linalg.norm(troch[None, :, :] - np.column_stack([h, u])[:, None, :], axis=2), axis=1)
        np.testing.assert_allclose(d, rho, rtol=1e-5)
        assert math.hypot(h[0], u[0]) == pytest.approx(g.root_radius, rel=1e-12)
        hi, ui = g.profile_point(np.array([g.form_radius, g.form_radius * (1 + 1e-6)]))
        t_inv = np.array([hi[1] - hi[0], ui[1] - ui[0]])
        t_fil = np.array([h[-1] - h[-2], u[-1] - u[-2]])
        cosang = t_inv @ t_fil / np.linalg.norm(t_inv) / np.linalg.norm(t_fil)
        assert cosang == pytest.approx(1.0, abs=1e-4)
        assert (h[-1], u[-1]) == pytest.approx((float(hi[0]), float(ui[0])), rel=1e-9)


def test_small_fem_solve_with_a_closing_crack():
    """One small solve (coarse mesh, 1.2 mm crack, three contact points): the crack faces never
    interpenetrate (frictionless contact), and the compliances agree with the cached fine-mesh
    reference within 1.5 % (achieved about 0.15 % for this coarse mesh)."""
    _fem()
    from gearbench.fem.tooth import MeshSettings, tooth_compliance

    data = R.load("set_A")
    ref = R.case(data, "pinion", "strain", 1.2)
    idx = [0, 8, 15]
    res = tooth_compliance(gb.presets.get("A"), "pinion", ref["s"][idx], gb.Crack(1.2e-3),
                           mesh=MeshSettings(h_tooth=1 / 15, h_crack=1 / 30, h_tip=1 / 200, h_max=0.8,
                                             neighbours=1))
    assert res.seconds < 30
    assert np.all(res.crack_opening > -1e-6)
    assert res.crack_opening[0] < 1e-6 < res.crack_opening[-1]  # closed at the root contact, open at the tip
    np.testing.assert_allclose(res.contact_compliance, ref["contact_compliance"][idx], rtol=0.015)


def test_bad_fem_input_names_the_field():
    _fem()
    from gearbench.fem.tooth import MeshSettings, tooth_compliance

    a = gb.presets.get("A")
    with pytest.raises(ValueError, match="plane"):
        tooth_compliance(a, plane="3d")
    with pytest.raises(ValueError, match="uniform"):
        tooth_compliance(a, crack=gb.Crack(1e-3, length=5e-3))
    with pytest.raises(ValueError, match="not in the metal"):        # out through the other flank
        tooth_compliance(a, crack=gb.Crack(4.0e-3))
    with pytest.raises(ValueError, match="not in the metal"):        # from the root circle into the gap
        tooth_compliance(a, crack=gb.Crack(1.0e-3), crack_start="root")
    with pytest.raises(ValueError, match="h_tooth"):
        MeshSettings(h_tooth=-1.0)


@pytest.mark.parametrize("name", ["set_A", "set_B", "convergence"])
def test_fem_cache_matches_its_inputs(name):
    """The cached FEM file was made from the current presets, mesh settings and FEM version (its
    stored digest equals the digest of the inputs rebuilt now); otherwise run fem_reference.py."""
    R.check(name, R.reference_inputs(name))


def test_fem_cache_detects_a_changed_input():
    inp = R.reference_inputs("set_A")
    inp["pinion"]["bore_radius"] *= 1.01
    with pytest.raises(ValueError, match="stale"):
        R.check("set_A", inp)


def test_fem_mesh_converged_within_one_percent():
    """Mesh convergence (gearbench/data/fem/convergence.json): the reference mesh (refinement 1) is within 1 %
    of the finest (4×) for the healthy and the 1.2 mm tooth at every contact point."""
    data = R.load("convergence")
    for d in (0.0, 1.2):
        cases = {c["refine"]: np.asarray(c["contact_compliance"]) for c in data["cases"]
                 if math.isclose(c["depth_mm"], d) and c["neighbours"] is None}
        np.testing.assert_allclose(cases[1.0], cases[max(cases)], rtol=0.01)


@pytest.mark.parametrize("name", ["A", "B"])
def test_default_pem_within_5_percent_of_the_fem(name):
    """Physical validation against our FEM (plane strain, gearbench/data/fem): the default potential-energy
    single-pair stiffness is within 5 % of the FEM's at every one of the 16 contact points of the
    path of contact (achieved: see docs/fem/validation.md)."""
    data = R.load(f"set_{name}")
    system = gb.presets.get(name)
    s = np.asarray(data["cases"][0]["s"])
    k_fem = 1 / R.pair_compliance(data)
    k_pem = 1 / pair_terms(system, s, settings=FINE_GRID.replace(method=1))["pair"][0]
    assert np.max(np.abs(k_pem / k_fem - 1)) < 0.05


def test_method3_calibrated_exponent_is_the_scripts_fit():
    """METHOD3_CALIBRATED_EXPONENT is what experiments/fit_method3.py fits to the cached FEM (refit here)."""
    from gearbench.stiffness.tooth import METHOD3_CALIBRATED_EXPONENT

    spec = importlib.util.spec_from_file_location("fit_method3", ROOT / "experiments" / "fit_method3.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    g, _report = mod.fit()
    assert METHOD3_CALIBRATED_EXPONENT == pytest.approx(g, abs=2e-3)  # noqa: SIM300 — a constant, not a literal; approx goes on the right
    saved = R.load("method3_calibration")
    assert saved["exponent"] == pytest.approx(g, abs=2e-3)
    assert saved["fem_digest"] == R.load("check_A")["digest"]
