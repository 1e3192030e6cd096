"""Field-tier dynamics: variable speed, transmission error and load factor against a SciPy oracle;
bearing forces; the constant-speed simulator unchanged.

Oracle (design rule 6): ``scipy.integrate.solve_ivp`` DOP853 at rtol 1e-10 on the matrix form of the
equations (the assembled matrices of ``DynamicProblem.mats``, not the generated right-hand sides), the
prescribed inputs as SciPy ``CubicHermiteSpline`` interpolants of the same samples (the definition of
the input, implemented independently of the kernel's Hermite code), integrated piecewise between the
output samples and the mesh events (found by ``PPoly.solve`` on the angle spline).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

import gearbench as gb
from gearbench.crack import paper2_cases
from gearbench.dynamics import _codegen, prepare, simulate
from gearbench.dynamics.field import Drive, bearing_forces, integrate_field, simulate_field
from gearbench.sensors import SpeedProfile, draw_pair, transmission_error

A = gb.presets.get("A")
CASE20 = paper2_cases("depth_and_length")[19]
ASYM = {"support_a": 0.07, "support_b": 0.03}
#: the constant-speed oracle tolerances of tests/test_dynamics.py (about 10× the error achieved there)
ORACLE_TOL = {"6dof": 4e-4, "8dof": 9e-5, "8to6dof": 9e-5, "12dof": 3e-6}


def _drive(system, prob, stiffness, seed=0):
    """A strong fluctuation: ±4 % speed at 9 Hz, a 6 %/s ramp, 10 % load at 13 Hz, grade-7 errors."""
    prof = SpeedProfile(omega0=system.speed_p, ramp=0.06, speed_amp=(0.04,), speed_freq=(9.0,), speed_phase=(0.5,),
                        slip=0.03, load_amp=(0.1,), load_freq=(13.0,), load_phase=(1.0,), phi0=0.3)
    t = np.arange(prob.n_total) * prob.dt
    ang = prof.angle(t)
    te = transmission_error(draw_pair(system, 7, np.random.default_rng(seed)), stiffness, ang)
    return Drive(angle=ang, speed=prof.speed(t), te=te, te_rate=np.gradient(te, prob.dt, axis=1), load=prof.load(t))


def _oracle(prob, drive, case=0):
    """DOP853 between output samples and mesh events on the matrix form (see module doc)."""
    ak, ac, b, am, ax, ap, ag = prob.mats
    mdl = prob.model
    n, mu = mdl.n, mdl.friction_coef
    lin = np.hstack([ak, ac])
    fric = mu * np.stack([ax, ap, ag], axis=1)
    t = np.arange(prob.n_total) * prob.dt
    phi = CubicHermiteSpline(t, drive.angle, drive.speed)
    te = CubicHermiteSpline(t, drive.te[case], drive.te_rate[case])
    ted = te.derivative()
    grid = prob.grid
    bps = grid.breakpoints
    coef = prob.coef[case]
    two_pi = 2 * math.pi
    revs = np.arange(math.floor(drive.angle[0] / two_pi), math.ceil(drive.angle[-1] / two_pi) + 1)
    targets = (bps[:-1][None, :] + two_pi * revs[:, None]).ravel()
    targets = targets[(targets > drive.angle[0]) & (targets < drive.angle[-1])]
    ev = np.array([phi.solve(x, extrapolate=False)[0] for x in targets])
    nodes = np.unique(np.concatenate([t, ev]))

    def rhs(seg, tt, y):
        a = float(phi(tt))
        rev = math.floor((a - bps[seg]) / two_pi + 0.5)
        nc = int(grid.n_cells[seg])
        x = (a - bps[seg] - rev * two_pi) * nc / (bps[seg + 1] - bps[seg])
        i = min(max(math.floor(x), 0), nc - 1)
        r = x - i - 0.5
        row = np.array([1.0, r, r * r, r ** 3, r ** 4, r ** 5]) @ coef[grid.cell0[seg] + i]
        km = float(row[0])
        lf = float(np.interp(tt, t, drive.load))
        cm = mdl.cm_const + mdl.cm_sqrt * math.sqrt(max(km, 0.0))
        force = km * (mdl.g @ y[:n] + float(te(tt))) + cm * (mdl.g @ y[n:] + float(ted(tt)))
        out = np.empty_like(y)
        out[:n] = y[n:]
        out[n:] = lf * b - lin @ y - force * (am - fric @ row[1:])
        return out

    y = prob.y0s[case].copy()
    out = np.empty((prob.n_total, y.size))
    out[0] = y
    j = 1
    for a, bb in itertools.pairwise(nodes):
        mid = float(phi(0.5 * (a + bb))) % two_pi
        seg = min(int(np.searchsorted(bps, mid, side="right")) - 1, grid.n_segments - 1)
        sol = solve_ivp(lambda tt, yy, s=seg: rhs(s, tt, yy), (a, bb), y, method="DOP853", rtol=1e-10, atol=1e-16)
        assert sol.success
        y = sol.y[:, -1]
        if j < prob.n_total and abs(bb - t[j]) <= 1e-15 * max(bb, 1.0):
            out[j] = y
            j += 1
    assert j == prob.n_total
    return out[prob.n_skip:]


CASES = [("6dof", {}, CASE20), ("8dof", {}, None), ("12dof", ASYM, CASE20)]


IDS = [f"{c[0]}-{'case20' if c[2] else 'healthy'}" for c in CASES]


@pytest.mark.parametrize(("model", "ov", "crack"), CASES, ids=IDS)
def test_variable_speed_matches_solve_ivp(model, ov, crack):
    """yp of a variable-speed run with transmission error and load fluctuation matches DOP853 (rtol
    1e-10) to the relative L2 error (of the vibration) of the constant-speed oracle test, ORACLE_TOL
    (required: "at the same accuracy as the constant-speed one"); automatic step, 0.35 revolution
    (the cracked tooth in mesh in the first 0.065; the oracle costs ~1 s per 1000 output samples).  Achieved:
    4.8e-5 (6 DOF), 6.9e-6 (8 DOF), 1.7e-7 (12 DOF), against 3.6e-5, 9.1e-6, 2.7e-7 at constant speed."""
    system = A.with_(**ov)
    st = gb.SimulationSettings(model=model, revolutions=0.35, drop_revolutions=0.02, steady_state_tol=None)
    prob = prepare(system, [crack], st)
    drive = _drive(system, prob, prob.stiffness)
    resp = integrate_field(prob, system, st.integrator, drive, store=["yp"])
    ref = _oracle(prob, drive)[:, prob.model.index("yp")]
    got = resp.y[0, :, 0]
    err = np.linalg.norm(got - ref) / np.linalg.norm(ref - ref.mean())
    assert err < ORACLE_TOL[model], err
    # the fluctuation is not negligible: the constant-speed response differs by far more than the tolerance
    const = simulate(system, [crack], st)[0].yp
    assert np.linalg.norm(const - ref) / np.linalg.norm(ref - ref.mean()) > 100 * ORACLE_TOL[model]


def test_constant_drive_reproduces_the_constant_speed_simulator():
    """Drive φ = ωp·t, e = 0, L = 1 through the field kernel equals the constant-speed kernel to round-off
    (8e-14 of the peak-to-peak achieved; 1e-11 allowed): the same equations, events and steps."""
    st = gb.SimulationSettings(revolutions=1.2, drop_revolutions=0.2, steady_state_tol=None)
    prob = prepare(A, [CASE20], st)
    r = simulate_field(A, [CASE20], st, Drive.constant(A.speed_p, prob.n_total, prob.dt), store=["yp"])
    ref = simulate(A, [CASE20], st)[0].yp
    assert np.max(np.abs(r.y[0, :, 0] - ref)) <= 1e-11 * np.ptp(ref)


@pytest.mark.parametrize("model", ["6dof", "8to6dof", "12dof"])
def test_bearing_forces_balance_the_mesh_force_statically(model):
    """Static equilibrium: the bearings carry the whole mesh force.  The mesh pushes the pinion with +N
    along y (the line of action) and the gear with −N, so the pinion bearing puts F_yp = N = Km·δ on
    the housing and F_yp + F_yg = 0 (1e-9; model 4: both supports and their tilt coupling together)."""
    from gearbench.dynamics import static_state
    from gearbench.dynamics.models import assemble

    system = A.with_(**ASYM) if model == "12dof" else A
    mdl = assemble(system, model)
    km = 3e8
    q = static_state(mdl, km)
    f = bearing_forces(mdl, q[None], np.zeros((1, mdl.n)))
    n_mesh = km * float(mdl.g @ q)
    assert f["yp"][0] == pytest.approx(n_mesh, rel=1e-9)
    assert f["yp"][0] + f["yg"][0] == pytest.approx(0.0, abs=1e-9 * abs(n_mesh))


def test_generated_field_kernels_are_current():
    """_generated_field.py is exactly what the generator writes (python -m gearbench.dynamics._codegen)."""
    assert _codegen.field_path().read_text() == _codegen.field_source()


def test_bad_drive_refused():
    with pytest.raises(ValueError, match="speed"):
        Drive(angle=np.arange(4.0), speed=np.array([1.0, 0.0, 1.0, 1.0]), te=np.zeros(4), te_rate=np.zeros(4),
              load=np.ones(4))
    with pytest.raises(ValueError, match="increasing"):
        Drive(angle=np.array([0.0, 1.0, 1.0, 2.0]), speed=np.ones(4), te=np.zeros(4), te_rate=np.zeros(4),
              load=np.ones(4))
    st = gb.SimulationSettings(revolutions=0.2, drop_revolutions=0.0)
    with pytest.raises(ValueError, match="samples"):
        simulate_field(A, None, st, Drive.constant(A.speed_p, 10, 1 / st.fs))


def test_half_revolution_drop_forgets_the_initial_state():
    """The field tier drops half a revolution (FIELD_DROP_REVOLUTIONS), starting from the exact static state
    at t = 0 (initial_states).  Upper bound of what remains: even a start from rest at q = 0 (a transient of
    the whole static deflection) differs from the static start by < 2e-5 of the vibration after half a
    revolution (set A, 6 DOF, 2400 rpm, fluctuating drive; achieved 1.6e-6), and the static start is an
    equilibrium of the field equations (its right-hand side's accelerations vanish to 1e-9 of the load terms)."""
    from gearbench.datasets.spec import FIELD_DROP_REVOLUTIONS
    from gearbench.dynamics.field import initial_states

    system = A.with_(speed_p=2400 * math.pi / 30)
    st = gb.SimulationSettings(revolutions=1.0, drop_revolutions=0.0, fs=102400.0, steady_state_tol=None)
    prob = prepare(system, [None], st)
    drive = _drive(system, prob, prob.stiffness)
    y0 = initial_states(prob, drive)
    a = integrate_field(prob, system, "dp5", drive, store=["yp"], y0s=y0).y[0, :, 0]
    b = integrate_field(prob, system, "dp5", drive, store=["yp"], y0s=0 * y0).y[0, :, 0]
    h = round(FIELD_DROP_REVOLUTIONS * prob.n_total)
    assert np.abs(a - b)[h:].max() < 2e-5 * np.std(a[h:])
    from gearbench.dynamics import _generated_field

    cc = np.moveaxis(prob.coef[0], 2, 0)
    row = prob.grid.evaluate(cc, [drive.angle[0] % (2 * math.pi)])[:, 0]
    dy = np.empty_like(y0[0])
    _generated_field.RHS["6dof"](y0[0], dy, prob.params, *row, drive.te[0, 0], 0.0, drive.load[0])
    assert np.max(np.abs(dy[prob.model.n:])) <= 1e-9 * np.max(np.abs(prob.mats[2]))
