"""Tests of the dynamic simulator: SciPy oracle, generated kernels, mesh events, physics checks,
modal analysis, noise, validation.

Oracle (design rule 6): ``scipy.integrate.solve_ivp`` DOP853 at rtol 1e-10 on the same equations
(``DynamicProblem.rhs``, a NumPy right-hand side from the assembled matrices, independent of the generated
numba right-hand sides and of the integrator), the same Km spline and the same initial state,
integrated piecewise between the mesh events (``gearbench.testing.dop853_reference``).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

import gearbench as gb
from gearbench.crack import paper2_cases
from gearbench.dynamics import (
    DivergenceError,
    _codegen,
    _generated,
    assemble,
    campbell,
    frf,
    highest_frequency,
    modes,
    peak_frequencies,
    prepare,
    simulate,
    static_state,
)
from gearbench.dynamics.models import MODELS
from gearbench.dynamics.simulate import auto_substeps, integrate, representative_case
from gearbench.signals import add_noise
from gearbench.stiffness import FINE_GRID
from gearbench.testing import dop853_reference as oracle

S = gb.SimulationSettings

A = gb.presets.get("A")
B = gb.presets.get("B")
CASE20 = paper2_cases("depth_and_length")[19]


# Short runs to keep the suite fast (the oracle costs a few seconds per revolution); case 20's cracked
# tooth is in mesh during the first 1.6 mesh cycles (0.065 revolution), inside every kept window but the
# 6-DOF one, which starts at 0.2 revolution and so covers the crack's second passage at 1.0
# revolution.  experiments/dynamics_accuracy.py runs every model over 4 revolutions.
# Model 4 with the asymmetric disc so that the tilt coupling and the gyroscopic terms are exercised.
ASYM = {"support_a": 0.07, "support_b": 0.03}
ORACLE_CASES = [
    ("6dof", {}, 1.2, 0.2, CASE20),
    ("6dof", {}, 0.6, 0.02, None),
    ("8dof", {}, 0.6, 0.02, CASE20),
    ("8dof", {}, 0.6, 0.02, None),
    ("8to6dof", {}, 0.6, 0.02, CASE20),
    ("8to6dof", {}, 0.6, 0.02, None),
    ("12dof", ASYM, 0.6, 0.02, CASE20),
    ("12dof", ASYM, 0.6, 0.02, None),
]
#: about 10× the relative L2 error achieved at the default (automatic) step: 3.6e-5 (6 DOF, one step
#: per sample at 200 kHz), 9.1e-6 (8 DOF), 9.4e-6 (8→6 DOF), 2.7e-7 (12 DOF, two steps per sample)
ORACLE_TOL = {"6dof": 4e-4, "8dof": 9e-5, "8to6dof": 9e-5, "12dof": 3e-6}


@pytest.mark.parametrize(("model", "ov", "revs", "drop", "crack"), ORACLE_CASES,
                         ids=[f"{c[0]}-{'case20' if c[4] else 'healthy'}-{c[2]}rev" for c in ORACLE_CASES])
def test_matches_solve_ivp(model, ov, revs, drop, crack):
    """yp matches DOP853 (rtol 1e-10) to relative L2 error below ORACLE_TOL[model].  The error is relative
    to the vibration ||yp_ref − mean||, stricter than relative to ||yp_ref||.  The Richardson estimate in
    the provenance is the accuracy control: it must track the true error within a factor 1.5 (achieved
    1.06–1.25)."""
    system = A.with_(**ov)
    st = S(model=model, revolutions=revs, drop_revolutions=drop)
    prob = prepare(system, [crack], st)
    ref = oracle(prob)[:, prob.model.index("yp")]
    rec = simulate(system, [crack], st)[0]
    err = np.linalg.norm(rec.yp - ref) / np.linalg.norm(ref - ref.mean())
    assert err < ORACLE_TOL[model], err
    est = rec.provenance["error_estimate"]
    assert err / 1.5 < est < 1.5 * err, (est, err)


def test_rk4_with_angle_feedback_matches_solve_ivp():
    """The RK4 path and the lookup at ωp·t + θp (state-dependent events, located by Newton steps)
    both match the oracle (achieved 1.6e-4, tolerance 2e-3), and the feedback changes yp by a
    few % only (θp ~ 1e-4 rad against a 0.25 rad mesh cycle; achieved 0.07)."""
    st = S(revolutions=0.6, drop_revolutions=0.02)
    prob = prepare(A, [CASE20], st.replace(angle_feedback=True))
    ref = oracle(prob)[:, prob.model.index("yp")]
    rec = simulate(A, CASE20, st.replace(angle_feedback=True, integrator="rk4"))[0]
    ac = np.linalg.norm(ref - ref.mean())
    assert np.linalg.norm(rec.yp - ref) / ac < 2e-3
    nominal = simulate(A, CASE20, st)[0]
    assert 1e-3 < np.linalg.norm(nominal.yp - ref) / ac < 0.5


@pytest.mark.parametrize("preset", ["A", "B"])
@pytest.mark.parametrize("model", MODELS)
def test_generated_rhs_matches_assembled_matrices(preset, model):
    """The generated straight-line right-hand side equals the matrix form q̈ = b − AK·q − AC·q̇ −
    N·am + μN(f·a) (``DynamicProblem.rhs``, the assembled matrices as oracle) at random states, times and
    friction weights, to 3e-13 relative (achieved 2.6e-14: round-off of the different summation order)."""
    system = gb.presets.get(preset).with_(support_a=0.07, support_b=0.03)
    prob = prepare(system, [paper2_cases("uniform")[9]], S(model=model, revolutions=1.1, drop_revolutions=0.1))
    f = prob.rhs(0)
    rng = np.random.default_rng(3)
    cc = np.moveaxis(prob.coef[0], 2, 0)
    for _ in range(25):
        y = prob.y0s[0] * (1 + 0.2 * rng.standard_normal(prob.y0s.shape[1])) + 1e-6 * rng.standard_normal(
            prob.y0s.shape[1])
        t = rng.uniform(0.0, 2 * math.pi / system.speed_p)
        row = prob.grid.evaluate(cc, [system.speed_p * t])[:, 0]
        ref = f(t, y)
        got = np.empty_like(y)
        _generated.RHS[model](y, got, prob.params, *row)
        assert np.max(np.abs(got - ref)) <= 3e-13 * np.max(np.abs(ref))


def test_generated_kernels_are_current():
    """_generated.py is exactly what the generator writes from the current models and template."""
    assert _codegen.path().read_text() == _codegen.source()


def test_a_nonzero_outside_the_generated_pattern_is_refused():
    """A model whose matrices have an entry the generated code does not read is refused, not
    integrated with the entry silently dropped."""
    from dataclasses import replace

    mdl = assemble(A, "6dof")
    k0 = mdl.k0.copy()
    k0[0, 3] = k0[3, 0] = -1e7                # an x coupling of the two bearings
    with pytest.raises(RuntimeError, match="regenerate"):
        _codegen.pack(replace(mdl, k0=k0))


def test_dp5_keeps_fifth_order_at_3000rpm_50khz():
    """Event-aligned steps: halving the step divides the error of DP5 by ~2^5 at a speed and rate
    whose Km jumps do not fall on output samples (3000 rpm, 50 kHz: 16.7 samples per mesh cycle).
    Reference: the same run at 64 substeps.  Observed ratios 36, 34 (first order would give 2);
    required > 2^4.5 ≈ 22.6."""
    system = A.with_(speed_p=3000 * 2 * math.pi / 60)
    prob = prepare(system, [CASE20], S(revolutions=0.5, drop_revolutions=0.1, fs=50e3))
    ref = integrate(prob, 64, parallel=False)[0, :, 0]
    ac = np.linalg.norm(ref - ref.mean())
    errs = [np.linalg.norm(integrate(prob, n, parallel=False)[0, :, 0] - ref) / ac for n in (2, 4, 8)]
    assert errs[0] / errs[1] > 2 ** 4.5, errs
    assert errs[1] / errs[2] > 2 ** 4.5, errs


def test_periodic_steady_state_is_repeated():
    """With an integer number of samples per revolution the response becomes periodic after the
    transient: revolutions 3 and 4 are then bitwise copies of revolution 2, and they equal the fully
    integrated ones to 1e-10 of the vibration (achieved 3e-13; the tolerance 1e-9 on the state)."""
    st = S(revolutions=4)
    spr = 5000
    got = simulate(A, [None, CASE20], st)
    full = simulate(A, [None, CASE20], st.replace(steady_state_tol=None))
    for g, f in zip(got, full, strict=True):
        assert np.array_equal(g.yp[spr:2 * spr], g.yp[2 * spr:3 * spr])
        assert not np.array_equal(f.yp[spr:2 * spr], f.yp[2 * spr:3 * spr])
        assert np.linalg.norm(g.yp - f.yp) / np.linalg.norm(f.yp - f.yp.mean()) < 1e-10


def test_accuracy_check_choices_give_the_same_signals():
    """The check runs before the batch (on the case with the lowest Km, case 0 or all); when it
    accepts the automatic step the signals are identical bytes whichever case it ran on, and with
    or without the parallel kernel."""
    cracks = [None, paper2_cases("uniform")[10], CASE20]
    st = S(revolutions=1.5, drop_revolutions=0.5)
    prob = prepare(A, cracks, st)
    assert representative_case(prob) == 2          # case 20 has the lowest Km
    runs = [simulate(A, cracks, st.replace(accuracy_check=c)) for c in ("representative", "first", "all", "none")]
    runs.append(simulate(A, cracks, st, parallel=False))
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            assert np.array_equal(a.yp, b.yp)
    assert runs[0][0].provenance["error_estimate"] <= st.rtol
    assert runs[3][0].provenance["error_estimate"] is None


def test_step_is_refined_until_rtol_is_met(caplog):
    """Automatic substeps: a tight rtol refines the step (predicted from the estimate) until the
    estimate is below it, and the estimate then tracks the true error (against a run at 4× the step
    count: within a factor 2); with fixed substeps the shortfall is logged as a warning instead."""
    st = S(revolutions=1.2, drop_revolutions=0.2, fs=50e3, rtol=1e-8)
    rec = simulate(A, CASE20, st)[0]
    n = rec.provenance["substeps"]
    assert n >= 8 * auto_substeps(prepare(A, CASE20, st))
    est = rec.provenance["error_estimate"]
    assert est <= 1e-8
    fine = integrate(prepare(A, CASE20, st), 4 * n, parallel=False)[0, :, 0]
    err = np.linalg.norm(rec.yp - fine) / np.linalg.norm(fine - fine.mean())
    assert err / 2 < est < 2 * err, (est, err)
    with caplog.at_level(logging.WARNING, logger="gearbench.dynamics.simulate"):
        rec = simulate(A, CASE20, st.replace(substeps=2))[0]
    assert rec.provenance["substeps"] == 2
    assert "exceeds rtol" in caplog.text


@pytest.mark.parametrize("model", MODELS)
def test_static_deflection_constant_km(model):
    """With Km constant and μ = 0, starting from rest at q = 0, the settled mesh deflection is
    δ = Tg/(rg·Km) = Tp/(rp·Km) > 0 within 0.1 % (acceptance 2).  Damped transient: the slowest
    mode decays e-fold in < 6 ms, the last 2000 samples start after 90 ms (> 15 time constants)."""
    km = 2.5e8
    rec = simulate(A.with_(friction_coef=0.0), None, S(model=model, revolutions=4, km_constant=km, initial="zero"),
                   dofs=True)[0]
    s = rec.states
    rp, rg = A.pinion.base_radius, A.gear.base_radius
    delta = rp * s["thp"] - rg * s["thg"] - (s["yp"] - s["yg"])
    expected = A.load_torque / (rg * km)
    assert expected > 0
    assert abs(delta[-2000:].mean() / expected - 1) < 1e-3
    # pinion pushed along +y by N = Km·δ through its bearing: yp = N/Ky
    assert abs(s["yp"][-2000:].mean() / (km * expected / A.bearing_stiffness_p) - 1) < 1e-3


def test_static_state_at_t0_is_an_equilibrium():
    """static_state solves the projected static equations: started there with Km held constant
    and μ = 0, nothing moves (every DOF constant to 1e-9 relative over one revolution); with the
    load removed the state is zero."""
    km = 2.5e8
    rec = simulate(A.with_(friction_coef=0.0), None,
                   S(model="8dof", revolutions=1.2, drop_revolutions=0.2, km_constant=km), dofs=True)[0]
    for d, x in rec.states.items():
        assert np.ptp(x) <= 1e-9 * max(np.max(np.abs(x)), 1e-12), d
    mdl = assemble(A.with_(load_torque=0.0), "8dof")
    assert np.all(static_state(mdl, km) == 0.0)


def test_no_rigid_body_drift_with_friction():
    """Friction takes power out of the rigid rotation; the speed-control projection keeps the
    vibratory rotations bounded: θp stays within 5× its static value over 4 revolutions and the
    rigid-mode momentum Ip·θ̇p/rp + Ig·θ̇g/rg is zero to round-off (checked on the state via a
    finite difference of the rigid coordinate)."""
    rec = simulate(A, CASE20, S(revolutions=4), dofs=True)[0]
    th_p, th_g = rec.states["thp"], rec.states["thg"]
    rp, rg = A.pinion.base_radius, A.gear.base_radius
    prob = prepare(A, [CASE20], S())
    th_static = abs(prob.y0s[0, prob.model.index("thp")])
    assert np.max(np.abs(th_p)) < 5 * th_static
    rigid = A.inertia_p * th_p / rp + A.inertia_g * th_g / rg      # uᵀM q, zero at t = 0
    # round-off bound: 1e-8 of the static rigid momentum scale (th_static shrank with the stiffer
    # Km of SIMULATOR_VERSION 3 while the round-off stayed at ~2e-15)
    assert np.max(np.abs(rigid)) < 1e-8 * A.inertia_p * th_static / rp


def test_model2_without_friction_equals_model3():
    """Model 2 with μ = 0 equals model 3 (x drops out) to round-off (acceptance 2), set B."""
    st = S(revolutions=2, substeps=2, accuracy_check="none")
    r2 = simulate(B.with_(friction_coef=0.0), [None, gb.Crack(depth=1.2e-3)], st.replace(model="8dof"))
    r3 = simulate(B, [None, gb.Crack(depth=1.2e-3)], st.replace(model="8to6dof"))
    for a, b in zip(r2, r3, strict=True):
        assert np.linalg.norm(a.yp - b.yp) / np.linalg.norm(b.yp) < 1e-12
    # and friction does change model 2 (the comparison is not vacuous)
    rf = simulate(B, None, st.replace(model="8dof"))[0]
    assert np.linalg.norm(rf.yp - r3[0].yp) / np.linalg.norm(r3[0].yp) > 1e-6


def test_model4_symmetric_equals_model2_and_asymmetric_differs():
    """Model 4 with a = b equals model 2 within 1e-6 relative (the coupling terms vanish; the
    gyroscopic terms only couple the tilts), same step; the asymmetric disc (a = 0.07, b = 0.03)
    moves yp by more than 1 % (acceptance 2, seed Paper IV)."""
    st = S(revolutions=2, substeps=4, accuracy_check="none")
    crack = gb.Crack(depth=1.2e-3)
    r2 = simulate(B, crack, st.replace(model="8dof"))[0]
    r4 = simulate(B.with_(support_a=0.05, support_b=0.05), crack, st.replace(model="12dof"))[0]
    r4a = simulate(B.with_(support_a=0.07, support_b=0.03), crack, st.replace(model="12dof"))[0]
    ac = np.linalg.norm(r2.yp - r2.yp.mean())
    assert np.linalg.norm(r4.yp - r2.yp) / np.linalg.norm(r2.yp) < 1e-6
    assert np.linalg.norm(r4a.yp - r2.yp) / ac > 1e-2


def test_campbell_flat_without_gyroscopic_terms():
    """Without the gyroscopic terms every Campbell line is flat (to 1e-9 relative); with them the
    tilt modes split with speed (the seed's fifth eigenfrequency varies) (acceptance 2)."""
    speeds = np.linspace(0.0, 10 * B.speed_p, 6)
    off = campbell(B, speeds, gyroscopic=False, km=2.5e8)
    on = campbell(B, speeds, gyroscopic=True, km=2.5e8)
    assert np.all(np.ptp(off.frequencies, axis=0) <= 1e-9 * off.frequencies.max())
    var = np.ptp(on.frequencies, axis=0)
    assert var.max() > 1.0                                  # Hz
    assert var[4] > 1.0                                     # the fifth line moves
    np.testing.assert_allclose(on.frequencies[0], off.frequencies[0], rtol=1e-9)


@pytest.mark.parametrize("km", [3.55e8, 1.99e8])
def test_frf_peaks_at_eigenfrequencies(km):
    """The receptance (direct solve of K − ω²M + iωC) peaks at the damped eigenfrequencies from
    numpy.linalg.eig of the state matrix (within 1.5 %, the light-damping shift of a peak of
    receptance from ωd is below ζ² ≈ 0.4 %; grid 2.5 Hz); set A 6 DOF shows three peaks, the modes
    with a y component at the pinion (acceptance 2, 3)."""
    f, h = frf(A, "6dof", km, np.linspace(10.0, 20e3, 8000))
    peaks = peak_frequencies(f, h)
    md = modes(A, "6dof", km)
    visible = md.frequencies[np.abs(md.shapes[md.dofs.index("yp")]) > 1e-6]
    assert peaks.size == 3 == visible.size
    np.testing.assert_allclose(np.sort(peaks), np.sort(visible), rtol=1.5e-2)


def test_third_peak_moves_most_with_km():
    """Seed Paper II Figs. 16–17 / Paper V: of the three FRF peaks (set A, 6 DOF) the third moves
    most between Km = 3.55e8 and 1.99e8 N/m."""
    fr = np.linspace(10.0, 20e3, 8000)
    p1 = peak_frequencies(*frf(A, "6dof", 3.55e8, fr))
    p2 = peak_frequencies(*frf(A, "6dof", 1.99e8, fr))
    shift = np.abs(p1 - p2)
    assert np.argmax(shift) == 2
    assert shift[2] > 5 * max(shift[:2])


def test_eigenfrequencies_match_hand_values():
    """Physical check of the assembly: the gear-x mode of model 1 (uncoupled with μ = 0) is
    sqrt(Kb/mg)/2π, and the damped frequencies are below the undamped ones."""
    md = modes(A, "6dof", 3.0e8, friction=(0.0, 0.0, 0.0))
    fx_g = math.sqrt(A.bearing_stiffness_g / A.mass_g) / (2 * math.pi)
    fx_p = math.sqrt(A.bearing_stiffness_p / A.mass_p) / (2 * math.pi)
    und = modes(A, "6dof", 3.0e8, damped=False).natural_frequencies
    assert np.min(np.abs(und - fx_g)) < 1e-6 * fx_g
    assert np.min(np.abs(und - fx_p)) < 1e-6 * fx_p
    assert np.all(md.frequencies <= md.natural_frequencies + 1e-9)


def test_noise_snr_and_determinism():
    """simulate's noise is gearbench.signals.add_noise drawn from default_rng([seed, case]) (the same
    bytes), reproducible, different per case, and independent of the parallel split (serial ==
    parallel bytes)."""
    st = S(revolutions=1.5, drop_revolutions=0.5)
    cr = [None, CASE20, None]
    a = simulate(A, cr, st, snr_db=20.0, seed=7)
    b = simulate(A, cr, st, snr_db=20.0, seed=7, parallel=False)
    for ra, rb in zip(a, b, strict=True):
        assert np.array_equal(ra.yp, rb.yp)
    assert not np.array_equal(a[0].yp, a[2].yp)               # same signal, different noise
    c = simulate(A, cr, st, snr_db=20.0, seed=8)
    assert not np.array_equal(a[0].yp, c[0].yp)
    clean = simulate(A, cr, st, seed=7)
    for c in range(3):
        assert np.array_equal(a[c].yp, add_noise(clean[c].yp, 20.0, np.random.default_rng([7, c])))


def test_record_contents():
    """Record fields: 15 000 samples for 4 revolutions at 200 kHz with the first dropped (set A),
    angle = ωp·t (one read-only array shared by the records), states of every DOF, provenance with
    the version and the step."""
    recs = simulate(A, [None, CASE20], S(model="8dof"), dofs=True)
    assert recs[0].angle is recs[1].angle
    assert not recs[0].angle.flags.writeable
    rec = recs[1]
    assert rec.yp.dtype == np.float64
    assert rec.yp.size == 15000
    assert set(rec.states) == set(assemble(A, "8dof").dofs)
    np.testing.assert_array_equal(rec.states["yp"], rec.yp)
    assert rec.angle[0] == pytest.approx(2 * math.pi, rel=1e-12)
    np.testing.assert_allclose(np.diff(rec.angle), A.speed_p / 200e3, rtol=1e-9)
    assert rec.provenance["version"] == gb.__version__
    assert rec.provenance["substeps"] >= 1
    assert rec.crack is CASE20
    assert rec.model == "8dof"
    assert rec.fs == 200e3


@pytest.mark.parametrize(("build", "field"), [
    (lambda: simulate(A, None, S(fs=20e3)), "fs"),
    (lambda: S(revolutions=0), "revolutions"),
    (lambda: S(revolutions=-1.0), "revolutions"),
    (lambda: S(model="7dof"), "model"),
    (lambda: A.with_(friction_coef=float("nan")), "friction_coef"),
    (lambda: A.with_(mass_p=float("nan")), "mass_p"),
    (lambda: S(drop_revolutions=4), "drop_revolutions"),
    (lambda: simulate(A, None, snr_db=float("nan")), "snr_db"),
    (lambda: S(km_constant=-1.0), "km_constant"),
    (lambda: S(method=5), "method"),
    (lambda: simulate(A, None, seed=-1), "seed"),
])
def test_bad_input_refused(build, field):
    """Bad input raises ValueError naming the field (acceptance 5)."""
    with pytest.raises(ValueError, match=field):
        build()


def test_settings_identity():
    """The settings digest changes with every field and with nothing else; replace() validates."""
    base = S()
    assert S().digest() == base.digest()
    for change in ({"model": "8dof"}, {"fs": 100e3}, {"points_per_mesh": 50}, {"rtol": 1e-4},
                   {"steady_state_tol": None}, {"accuracy_check": "all"}):
        assert base.replace(**change).digest() != base.digest()
    with pytest.raises(ValueError, match="n_slices"):
        base.replace(n_slices=0)
    with pytest.raises(TypeError, match="no field"):
        base.replace(speed=3)
    with pytest.raises(TypeError, match="settings"):
        simulate(A, None, {"model": "6dof"})


def test_fs_message_names_range():
    fmax = highest_frequency(A, "6dof", 3.7e8)
    with pytest.raises(ValueError, match=r"fs = 20000.0 Hz is outside the allowed range \[2"):
        simulate(A, None, S(fs=20e3))
    assert 2 * fmax > 20e3


def test_divergence_raises():
    """RK4 at one step per sample with fs just above 2·f_max is unstable for the top mode
    (ω·h ≈ 3.06 > 2.83, RK4's limit on the imaginary axis; DP5's limit is above π, so the
    default integrator cannot be pushed there at a valid fs): the run must raise, not return
    NaNs (acceptance 5).  The same run at 4 substeps is fine (the failure is the instability)."""
    fs = 2.05 * highest_frequency(A, "12dof", 3.7e8)
    st = S(model="12dof", fs=fs, revolutions=2, accuracy_check="none", integrator="rk4")
    with pytest.raises(DivergenceError, match="diverged"):
        simulate(A, None, st.replace(substeps=1))
    assert np.all(np.isfinite(simulate(A, None, st.replace(substeps=4))[0].yp))


def test_proportional_mesh_damping_used_for_set_b():
    """Set B has mesh_damping None: Cm = 2ξ·sqrt(Km·me) (Paper IV).  The seed's two values, 1147 N s/m
    with two pairs and 869 with one, are one ξ only if Km(double)/Km(single) = (1147/869)² = 1.742:
    with our mean zone stiffnesses the Cm ratio must match 1147/869 within 5 % (the seed gives no
    set-B Km; achieved 2 %), and the preset ξ must give the two-pair value within 10 % (achieved 5 %)."""
    m = assemble(B, "8dof")
    assert m.cm_const == 0.0
    assert m.cm_sqrt > 0
    ms = gb.mesh_stiffness(B, None, FINE_GRID)
    c_double, c_single = m.mesh_damping(ms.double_zone().mean()), m.mesh_damping(ms.single_zone().mean())
    assert c_double / c_single == pytest.approx(1147.0 / 869.0, rel=0.05)
    assert c_double == pytest.approx(1147.0, rel=0.10)


def test_compilation_is_announced_once_and_not_on_a_cache_hit(tmp_path):
    """The first run that compiles a gearbench kernel logs "compiling numba kernels (first run
    only…)" at INFO, once however many kernels compile; a run that loads them from numba's cache
    logs nothing.  Real compilations in fresh processes (two tiny kernels of a module named
    gearbench_probe, cached in tmp_path)."""
    import os
    import subprocess
    import sys

    probe = tmp_path / "gearbench_probe.py"
    probe.write_text(
        "import logging, sys\n"
        "logging.basicConfig(level=logging.INFO, stream=sys.stdout, format='%(message)s')\n"
        "import numba\n"
        "from gearbench._jit import announce_compilation\n"
        "announce_compilation()\n"
        "@numba.njit(cache=True)\n"
        "def one(x):\n    return x + 1\n"
        "@numba.njit(cache=True)\n"
        "def two(x):\n    return x * 2\n"
        "print(one(1) + two(2))\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.getcwd()]),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = [subprocess.run([sys.executable, "-c", "import gearbench_probe"], env=env, capture_output=True,
                           text=True, check=True, cwd=tmp_path).stdout for _ in range(2)]
    assert runs[0].count("compiling numba kernels (first run only") == 1
    assert runs[0].strip().endswith("6")
    assert "compiling" not in runs[1]
    assert runs[1].strip() == "6"
