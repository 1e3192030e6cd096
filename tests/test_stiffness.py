import math
from dataclasses import replace

import numpy as np
import pytest

import gearbench as gb
from gearbench import Crack
from gearbench import crack as C
from gearbench.stiffness import FINE_GRID, ToothBeam, fillet_compliance, hertz_compliance
from gearbench.stiffness.tooth import tooth_terms
from gearbench.testing import XFormTooth, angle_form_healthy

SYS_A = gb.presets.get("A")
E, NU = SYS_A.material.youngs_modulus, SYS_A.material.poisson_ratio
G = SYS_A.material.shear_modulus


@pytest.fixture(scope="module")
def paper2():
    """Km of the three Paper II scenarios (method 1) and the ABCD cases with the three methods."""
    out = {sc: gb.mesh_stiffness(SYS_A, C.paper2_cases(sc), FINE_GRID) for sc in
           ("uniform", "parabolic_depth", "depth_and_length", "parabolic_length")}
    abcd = C.series("paper3_ABCD")
    for m in (1, 2, 3):
        out[f"m{m}"] = gb.mesh_stiffness(SYS_A, abcd, FINE_GRID, method=m)
    return out


@pytest.mark.parametrize("gear", [SYS_A.pinion, SYS_A.gear])
def test_healthy_tooth_matches_the_angle_form_oracle(gear):
    """Kernel vs SciPy quad of the Yang & Lin / Tian angle form (tooth fixed at the base circle).

    Achieved 1.2e-14 relative (4-point Gauss–Legendre on ~400 intervals of a smooth integrand);
    tolerance 1e-13."""
    beam = ToothBeam.of(gear, "base")
    a1 = np.array([0.05, 0.2, 0.35, 0.45])
    t = tooth_terms(beam, a1, [None], 1, E, G, 1)
    w = gear.face_width
    for j, al in enumerate(a1):
        ref = angle_form_healthy(gear, float(al), E, NU)
        got = (t["bending"][0, 0, j] / w, t["shear"][0, 0, j] / w, t["axial"][0, 0, j] / w)
        np.testing.assert_allclose(got, ref, rtol=1e-13)


@pytest.mark.parametrize("method", [1, 2, 3])
@pytest.mark.parametrize("depth", [0.3e-3, 1.1e-3, 1.7e-3])
def test_cracked_tooth_matches_the_x_form_oracle(method, depth):
    """Kernel vs SciPy quad of the x-form with an independent implementation of each method's
    limiting line (parallel root segment included; method 3 with its flank-shaped curve, γ = 1).
    Achieved 2.6e-8 (the kink of min(hx, hq) inside one Gauss interval, method 3's interpolated
    shape); tolerance 3e-7."""
    beam = ToothBeam.of(SYS_A.pinion, "parallel")
    beam = replace(beam, u_crack=beam.u_fix, h_crack=beam.h_fix)     # the oracle's crack starts at the fixed end
    oracle = XFormTooth(beam)
    crack = Crack(depth=depth)
    a1 = np.array([0.0, 0.2, 0.45])
    t = tooth_terms(beam, a1, [crack], method, E, G, 1, method3_exponent=1.0)
    hq = beam.h_fix - depth * math.sin(crack.angle)
    ut = beam.u_fix + depth * math.cos(crack.angle)
    for j, al in enumerate(a1):
        ref = oracle.compliance(float(al), E, G, method, hq, ut)
        got = [t["bending"][0, 0, j], t["shear"][0, 0, j], t["axial"][0, 0, j]]
        np.testing.assert_allclose(got, ref, rtol=3e-7)


def test_width_slices_converge():
    """Midpoint slices: 20 slices within 0.5 % of 400 for the sqrt-singular parabolic profile."""
    crack = C.paper2_cases("depth_and_length")[8]
    k20 = gb.mesh_stiffness(SYS_A, crack, n_slices=20, points_per_mesh=20).km[0]
    k400 = gb.mesh_stiffness(SYS_A, crack, n_slices=400, points_per_mesh=20).km[0]
    np.testing.assert_allclose(k20, k400, rtol=5e-3)


def test_fillet_and_hertz_formulas():
    """Sainsot's polynomial evaluated by hand for one point; Hertz 4(1-ν²)/(πEW)."""
    g = SYS_A.pinion
    a1 = 0.3
    hf, tf = g.root_radius / g.bore_radius, g.base_half_angle
    coef = {k: v[0] / tf ** 2 + v[1] * hf ** 2 + v[2] * hf / tf + v[3] / tf + v[4] * hf + v[5]
            for k, v in gb.stiffness.fillet.SAINSOT.items()}
    uf, sf = g.base_radius / math.cos(a1) - g.root_radius, 2 * g.root_radius * tf
    ref = math.cos(a1) ** 2 / (E * g.face_width) * (coef["L"] * (uf / sf) ** 2 + coef["M"] * uf / sf
                                                     + coef["P"] * (1 + coef["Q"] * math.tan(a1) ** 2))
    assert float(fillet_compliance(g, a1, E)) == pytest.approx(ref, rel=1e-12)
    assert hertz_compliance(0.02, E, NU) == pytest.approx(4 * (1 - NU ** 2) / (math.pi * E * 0.02))


def test_fillet_variants_by_hand():
    """θf at the root circle (generated fillet) and u_f to the contact point, evaluated by hand."""
    g = SYS_A.pinion
    a1 = 0.3
    hf, tf = g.root_radius / g.bore_radius, g.root_half_angle
    coef = {k: v[0] / tf ** 2 + v[1] * hf ** 2 + v[2] * hf / tf + v[3] / tf + v[4] * hf + v[5]
            for k, v in gb.stiffness.fillet.SAINSOT.items()}
    u_contact = float(ToothBeam.of(g).load_point(np.array([a1]))[0][0])
    uf, sf = u_contact - g.root_radius, 2 * g.root_radius * tf
    ref = math.cos(a1) ** 2 / (E * g.face_width) * (coef["L"] * (uf / sf) ** 2 + coef["M"] * uf / sf
                                                     + coef["P"] * (1 + coef["Q"] * math.tan(a1) ** 2))
    assert float(fillet_compliance(g, a1, E, "root", "contact")) == pytest.approx(ref, rel=1e-12)
    with pytest.raises(ValueError, match="fillet_angle"):
        fillet_compliance(g, a1, E, "tip")


def test_trochoid_beam_follows_the_generated_fillet():
    """The trochoid root model's half thickness is the generated fillet below the form circle and
    the involute above; it is fixed on the root circle where the fillets meet it."""
    beam = ToothBeam.of(SYS_A.pinion, "trochoid")
    h, u, _ = SYS_A.pinion.fillet_points(301)
    np.testing.assert_allclose(beam.half_thickness(u[1:-1]), h[1:-1], rtol=1e-6)
    assert beam.u_fix == pytest.approx(u[0])
    assert beam.h_fix == pytest.approx(h[0])
    hb = ToothBeam.of(SYS_A.pinion, "trochoid", "base")
    assert math.hypot(hb.h_crack, hb.u_crack) == pytest.approx(SYS_A.pinion.base_radius, rel=1e-6)


def test_method3_exponent_powers_the_profile_shape():
    beam = ToothBeam.of_system(SYS_A)
    _, p1 = beam.profile_shape(1.0)
    _, p2 = beam.profile_shape(1.7)
    np.testing.assert_allclose(p2, p1 ** 1.7)


def test_crack_starting_above_the_fixed_end_leaves_the_sections_below_whole():
    """Crack at the base circle on the parallel beam: the parallel root segment is not thinned, so the
    tooth is stiffer than with the same crack at the fixed end, and softer than healthy."""
    a1 = np.array([0.1, 0.3])
    crack = [Crack(depth=1.0e-3)]
    fixed = ToothBeam.of(SYS_A.pinion, "parallel")
    fixed = replace(fixed, u_crack=fixed.u_fix, h_crack=fixed.h_fix)
    k_root = tooth_terms(fixed, a1, crack, 1, E, G, 1)["tooth"]
    k_base = tooth_terms(ToothBeam.of(SYS_A.pinion, "parallel", "base"), a1, crack, 1, E, G, 1)["tooth"]
    k0 = tooth_terms(ToothBeam.of(SYS_A.pinion, "parallel"), a1, [None], 1, E, G, 1)["tooth"]
    assert np.all(k_root < k_base)
    assert np.all(k_base < k0)


@pytest.mark.parametrize("scenario", ["uniform", "parabolic_depth", "depth_and_length", "parabolic_length"])
def test_km_falls_monotonically_with_depth(paper2, scenario):
    m = paper2[scenario]
    w = m.cracked_window()
    assert np.all(np.diff(m.km[:, w], axis=0) <= 1e-6 * m.km[0, w])
    assert np.all(np.diff(m.km[:, w].min(axis=1)) < 0)


def test_crack_acts_only_while_the_cracked_tooth_is_in_mesh(paper2):
    m = paper2["uniform"]
    w = m.cracked_window()
    np.testing.assert_array_equal(m.km[:, ~w], np.broadcast_to(m.km[0, ~w], m.km[:, ~w].shape))
    # one tooth of 25 is in mesh for CR mesh cycles
    assert np.mean(w) == pytest.approx(SYS_A.pair.contact_ratio / 25, abs=2 / m.angle.size)
    assert np.all(m.km[19, w] < m.km[0, w])
    # at most one affected pair at a time
    assert np.all((m.active & (m.tooth == 0)).sum(axis=1) <= 1)


def test_scenario_ordering_of_paper2(paper2):
    """Paper II: at equal q0 uniform reduces Km most; depth_and_length reduces less than
    parabolic_depth up to q0 = 0.8 mm (crack shorter than W) and more beyond (q2 > 0)."""
    mins = {sc: paper2[sc].km[:, paper2[sc].cracked_window()].min(axis=1)
            for sc in ("uniform", "parabolic_depth", "depth_and_length")}
    q0 = np.array(C.PAPER2_Q0_MM)
    cracked = q0 > 0
    assert np.all(mins["uniform"][cracked] < mins["parabolic_depth"][cracked])
    assert np.all(mins["uniform"][cracked] < mins["depth_and_length"][cracked])
    early = cracked & (q0 < 0.8)
    late = q0 > 0.8
    assert np.all(mins["depth_and_length"][early] > mins["parabolic_depth"][early])
    # at 0.8 mm the depth_and_length crack reaches the full width with q2 = 0: the same crack
    at08 = int(np.flatnonzero(np.isclose(q0, 0.8))[0])
    assert mins["depth_and_length"][at08] == pytest.approx(mins["parabolic_depth"][at08], rel=1e-12)
    assert np.all(mins["depth_and_length"][late] < mins["parabolic_depth"][late])


def test_methods_of_paper3(paper2):
    """Method 2 thins only the cracked root band, a subset of what methods 1 and 3 thin, so it is the
    stiffest for every cracked case (and clearly stiffer than method 1 at D).  How method 3 compares with
    method 1 is not asserted from the seed: its curve is calibrated on our FEM (tests/test_fem.py)."""
    w = paper2["m1"].cracked_window()
    k1, k2, k3 = (paper2[f"m{i}"].km[:, w] for i in (1, 2, 3))
    for c in (1, 2, 3):
        assert np.all(k2[c] >= k1[c] - 1e-6 * k1[c])
        assert np.all(k2[c] >= k3[c] - 1e-6 * k3[c])
    assert np.max(k2[3] / k1[3]) > 1.01


def test_healthy_is_identical_for_every_method():
    a = [gb.mesh_stiffness(SYS_A, None, FINE_GRID, method=m, points_per_mesh=20).km for m in (1, 2, 3)]
    np.testing.assert_array_equal(a[0], a[1])
    np.testing.assert_array_equal(a[0], a[2])


def test_method3_is_continuous_at_zero_depth():
    k0 = gb.mesh_stiffness(SYS_A, None, FINE_GRID, method=3, points_per_mesh=20).km[0]
    k = gb.mesh_stiffness(SYS_A, Crack(depth=1e-7), FINE_GRID, method=3, points_per_mesh=20).km[0]
    np.testing.assert_allclose(k, k0, rtol=1e-4)


def test_bad_input_to_mesh_stiffness():
    with pytest.raises(ValueError, match="method"):
        gb.mesh_stiffness(SYS_A, None, method=4)
    with pytest.raises(ValueError, match="depth"):
        gb.mesh_stiffness(SYS_A, Crack(depth=3.0e-3), FINE_GRID)
    with pytest.raises(ValueError, match="points_per_mesh"):
        gb.mesh_stiffness(SYS_A, None, points_per_mesh=2)
    with pytest.raises(TypeError, match="crack"):
        gb.mesh_stiffness(SYS_A, [1.0])


def test_set_b_and_root_models_give_finite_km():
    for sys_ in (gb.presets.get("B"), SYS_A.with_(root_model="base"), SYS_A.with_(root_model="parallel")):
        m = gb.mesh_stiffness(sys_, Crack(depth=0.5e-3), FINE_GRID, points_per_mesh=20)
        assert np.all(np.isfinite(m.km))
        assert np.all(m.km > 1e7)
    m = gb.mesh_stiffness(SYS_A, None, FINE_GRID, points_per_mesh=20, driver="gear")
    assert np.all(np.isfinite(m.km))
    assert replace(SYS_A.pair, driver="gear").driver == "gear"


def test_one_case_of_a_mesh_stiffness():
    """``MeshStiffness.case(c)``: the per-case arrays of case c alone (Km, pair stiffnesses, the crack, the
    2-D pinion terms), the shared ones unchanged; an index outside the cases is a ValueError naming it."""
    system = gb.presets.get("A")
    cracks = [None, gb.Crack(depth=0.8e-3), gb.Crack(depth=1.6e-3)]
    ms = gb.mesh_stiffness(system, cracks, points_per_mesh=10, n_slices=4)
    one = ms.case(2)
    assert one.km.shape == (1, ms.km.shape[1])
    np.testing.assert_array_equal(one.km[0], ms.km[2])
    np.testing.assert_array_equal(one.pair_stiffness[0], ms.pair_stiffness[2])
    assert one.cracks == (cracks[2],)
    np.testing.assert_array_equal(one.terms["pair"][0], ms.terms["pair"][2])
    assert one.terms["pair_healthy"] is ms.terms["pair_healthy"]
    assert one.angle is ms.angle
    for bad in (3, -1, 1.0, True):
        with pytest.raises(ValueError, match="case"):
            ms.case(bad)
