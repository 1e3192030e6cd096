"""Batch simulation of a case series.

Km of every case in one ``mesh_stiffness`` call, then all cases in one parallel numba kernel.

Time integration (see :mod:`._kernels`): event-aligned fixed-step Dormand–Prince 5 (default) or
classical RK4, at most h = 1/(fs·substeps) per step, every mesh event (contact entry, exit, pitch
crossing: the breakpoints of :class:`gearbench.stiffness.MeshGrid`) a step boundary.  Mesh stiffness
and the friction weights are the quintic splines between the breakpoints, looked up at the
**nominal** pinion angle φ = ωp·t (``angle_feedback=True``: at ωp·t + θp, with the crossing times
located by Newton iterations to round-off; the events are then where the *perturbed* angle meets
the geometric breakpoints, which is exact for that model).  Pinion tooth 0 (the cracked one)
enters mesh at t = 0.

Initial state: the static equilibrium under load at t = 0, K_s·q = F with Km(0⁺) and the friction
weights (velocities 0), the rigid-body rotation fixed by uᵀM·q = 0; the short transient that remains
is dropped with the first ``drop_revolutions`` (default 1).

Periodic steady state: Km, the friction tables and the loads repeat every pinion revolution, so
after the transient the response is periodic.  With an integer number of samples per revolution
and ``steady_state_tol`` set, the kernel compares the whole state at each revolution boundary with
the one a revolution before; once they agree to ``steady_state_tol`` (relative to each component's
peak-to-peak over the revolution) the remaining revolutions are copies of the last one.

Accuracy control (Richardson).  Before the batch, one case (``accuracy_check="representative"``:
the case with the lowest Km, the strongest excitation; "first": case 0; "all": every case) is
integrated at the step h and at 2h (on every second output sample; at h/2 when 2h would be
outside the comfortable stability range), and the relative error of its yp at h is estimated as

    err = ||yp_2h − yp_h||₂ / max(||yp_h − mean||₂, 0.01·||yp_h||₂) / (2^p − 1)

(p = 5 for DP5, 4 for RK4; relative to the vibration, the mean-removed signal, stricter than
relative to yp).  If ``substeps`` is automatic and err > ``rtol`` the step is refined to the one the
estimate predicts for rtol/2, n ← max(n + 1, ⌈n·(2·err/rtol)^(1/p)⌉), and checked against the
previous run (e ≈ ||y_n − y_prev|| / ((n/n_prev)^p − 1)) until err ≤ rtol (at most 4 times); then
the remaining cases run in parallel at that step; the checked case's run is part of the result.
The estimate is stored in the provenance.  Automatic ``substeps``: the smallest n with
|λ|max·h ≤ 1.0 (DP5; 0.3 for RK4), |λ|max the largest eigenvalue modulus of the damped system at the
largest Km (at least 2π·f_max, f_max the highest undamped eigenfrequency; above it for an over-damped
mode), well inside the stability limits (3.3, 2.83).

Sizes: the output is estimated before anything is allocated and refused above ``max_bytes``
(default :data:`MAX_BYTES`); the mesh frequency must lie below the Nyquist frequency fs/2.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, fields

import numpy as np

from .. import _settings as T
from .. import _validate as v
from ..crack import as_cases
from ..presets import GearSystem
from ..stiffness import MeshGrid, MeshStiffness, mesh_stiffness
from . import _codegen, _generated, _kernels
from .modal import highest_frequency, modes
from .models import Model, assemble, friction_tables
from .records import Record
from .settings import SIMULATOR_VERSION, SNR_DB_RANGE, SimulationSettings

log = logging.getLogger(__name__)

#: largest ω·h of the automatic step per integrator (stability limits on the imaginary axis:
#: RK4 2.83, DP5 3.3)
OMEGA_H = {"rk4": 0.3, "dp5": 1.0}
#: largest ω·(2h) at which the error check integrates at 2h (else at h/2)
OMEGA_2H = {"rk4": 1.2, "dp5": 2.0}
#: a state is "absurd" when |q_i| exceeds this many static deflections (plus the static value)
DIVERGENCE_FACTOR = 1e3
#: the error estimate is relative to max(||yp − mean||, AC_FLOOR·||yp||) (a nearly constant yp,
#: e.g. with Km held constant, must not ask for an absurd accuracy of its vanishing vibration)
AC_FLOOR = 1e-2
#: default limit of the memory a simulation may allocate for its output (bytes)
MAX_BYTES = 2 * 2 ** 30
#: step refinements of the automatic accuracy control, and the fraction of rtol they aim at
MAX_REFINEMENTS = 4
SAFETY = 0.5


class DivergenceError(FloatingPointError):
    """The integration produced a non-finite or absurd state."""


@dataclass(frozen=True)
class DynamicProblem:
    """The dynamic model of a case series prepared once: what the kernel (and the SciPy oracle) needs.

    tabs : (n_cases, n_nodes, 4) columns Km (N/m), f0, f1 (m), f2 (m) at the nodes of ``grid``
    coef : (n_cases, n_cells, 6, 4) their spline coefficients (see :mod:`gearbench.stiffness.spline`)
    y0s : (n_cases, 2n) initial [q, q̇];  bounds : (n_cases, n) divergence bounds
    params : packed coefficients of the generated right-hand side (``_codegen.pack``)
    fmax : highest undamped eigenfrequency at the largest Km (Hz)
    samples_per_rev : samples per pinion revolution when an integer, else 0
    """

    model: Model
    mats: tuple
    tabs: np.ndarray
    coef: np.ndarray
    grid: MeshGrid
    omega: float
    y0s: np.ndarray
    bounds: np.ndarray
    dt: float
    n_total: int
    n_skip: int
    angle_feedback: bool
    stiffness: MeshStiffness | None
    params: np.ndarray
    fmax: float
    samples_per_rev: int

    @property
    def n_cases(self) -> int:
        """Number of crack cases of the batch."""
        return int(self.tabs.shape[0])

    def event_times(self, t_end: float):
        """Times (s) at which the nominal angle crosses a breakpoint, and the segment that starts at each.

        Times (s) in (0, t_end) at which the nominal angle ωp·t crosses a breakpoint, and the
        segment that starts at each.
        """
        g = self.grid
        n_rev = math.ceil(self.omega * t_end / (2 * math.pi)) + 1
        starts = g.breakpoints[:-1]
        ang = (starts[None, :] + 2 * math.pi * np.arange(n_rev)[:, None]).ravel()
        seg = np.tile(np.arange(g.n_segments), n_rev)
        t = ang / self.omega
        keep = (t > 0) & (t < t_end)
        return t[keep], seg[keep]

    def rhs(self, case: int = 0, segment: int | None = None):
        """A NumPy right-hand side f(t, y) of case ``case`` from the assembled matrices (slow, for oracles).

        ``segment`` fixes the stiffness segment (one-sided values at its ends), else it is found
        from the lookup angle.
        """
        import bisect

        ak, ac, b, am, ax, ap, ag = self.mats
        mdl = self.model
        n, mu = mdl.n, mdl.friction_coef
        ith = mdl.index("thp")
        lin = np.hstack([ak, ac])                        # q̈ = b − [AK AC]·y − N·am + μN(f·a)
        gg = np.concatenate([mdl.g, np.zeros(n)])        # δ = gg·y
        fric = mu * np.stack([ax, ap, ag], axis=1)       # μ·(f0·ax + f1·ap + f2·ag) = fric @ (f0, f1, f2)
        grid = self.grid
        bps = [float(x) for x in grid.breakpoints]
        two_pi = 2 * math.pi
        coef = self.coef[case]

        def f(t, y):
            phi = self.omega * t + (y[ith] if self.angle_feedback else 0.0)
            a = phi % two_pi
            s = min(bisect.bisect_right(bps, a) - 1, grid.n_segments - 1) if segment is None else segment
            nc = int(grid.n_cells[s])
            x = ((a - bps[s] + math.pi) % two_pi - math.pi) * nc / (bps[s + 1] - bps[s])
            i = min(max(math.floor(x), 0), nc - 1)
            r = x - i - 0.5
            row = np.array([1.0, r, r * r, r ** 3, r ** 4, r ** 5]) @ coef[grid.cell0[s] + i]   # Km, f0, f1, f2
            km = float(row[0])
            cm = mdl.cm_const + mdl.cm_sqrt * math.sqrt(max(km, 0.0))
            force = km * float(gg @ y) + cm * float(gg[:n] @ y[n:])
            out = np.empty_like(y)
            out[:n] = y[n:]
            out[n:] = b - lin @ y - force * (am - fric @ row[1:])
            return out

        return f


def _settings(settings) -> SimulationSettings:
    if settings is None:
        return SimulationSettings()
    if not isinstance(settings, SimulationSettings):
        raise TypeError(f"settings must be a SimulationSettings, got {type(settings).__name__} {settings!r}")
    return settings


def static_state(model: Model, km: float, f=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Static equilibrium q (m, rad) at mesh stiffness ``km`` with friction weights ``f``.

    Solves P·M⁻¹(K_s·q − F0) = 0 with uᵀM·q = 0 fixing the rigid-body rotation (P the projection of
    :meth:`Model.acceleration_form`: with friction the torques do not balance on the rigid mode,
    which the speed control takes up).
    """
    ak, _ac, b, am, ax, ap, ag = model.acceleration_form()
    fr = model.friction_coef * (f[0] * ax + f[1] * ap + f[2] * ag)
    ks = ak + km * np.outer(am - fr, model.g)
    a = np.vstack([ks, (model.mass * model.u)[None]])
    rhs = np.concatenate([b, [0.0]])
    q, *_ = np.linalg.lstsq(a, rhs, rcond=None)
    res = math.sqrt(float(np.sum((a @ q - rhs) ** 2)) / max(float(np.sum(rhs ** 2)), 1e-300))
    if res > 1e-8:
        raise FloatingPointError(f"static equilibrium not found (relative residual {res:.2e})")
    return q


def _check_bytes(n_bytes: float, what: str, max_bytes) -> None:
    limit = MAX_BYTES if max_bytes is None else v.positive("max_bytes", max_bytes)
    if n_bytes > limit:
        raise ValueError(f"simulation output of {n_bytes / 2 ** 20:.6g} MiB ({what}) is above the limit "
                         f"max_bytes = {limit / 2 ** 20:.6g} MiB: shorten revolutions, lower fs, simulate "
                         "fewer cases at once, or raise max_bytes")


def prepare(system: GearSystem, cracks=None, settings: SimulationSettings | None = None, *,
            stiffness: MeshStiffness | None = None, check_fs: bool = True, max_bytes=None) -> DynamicProblem:
    """Validate the inputs and build the :class:`DynamicProblem` (see :func:`simulate` for the arguments)."""
    if not isinstance(system, GearSystem):
        raise TypeError(f"system must be a GearSystem, got {type(system).__name__} {system!r}")
    st = _settings(settings)
    model, revolutions, fs, drop = st.model, st.revolutions, st.fs, st.drop_revolutions
    cases = as_cases(cracks)
    fp = system.speed_p / (2 * math.pi)
    if system.mesh_frequency >= fs / 2:
        raise ValueError(f"speed_p = {system.speed_p!r} rad/s gives the mesh frequency "
                         f"{system.mesh_frequency:.6g} Hz, above the Nyquist frequency fs/2 = {fs / 2:.6g} Hz: "
                         f"the allowed range at fs = {fs:g} Hz is speed_p < {math.pi * fs / system.pinion.n_teeth:.6g} "
                         "rad/s (or raise fs)")
    n_total = round(float(revolutions * fs / fp))
    n_skip = round(float(drop * fs / fp))
    _check_bytes(8.0 * len(cases) * (n_total - n_skip), f"{len(cases)} case(s) × {n_total - n_skip} samples "
                 "× 8 B", max_bytes)
    if n_total - n_skip < 2:
        raise ValueError(f"revolutions = {revolutions!r} at fs = {fs!r} Hz gives {n_total - n_skip} "
                         "samples after the drop; need at least 2")
    mdl = assemble(system, model, gyroscopic=st.gyroscopic)
    if stiffness is None:
        stiffness = mesh_stiffness(system, cases, st.stiffness)
    elif not isinstance(stiffness, MeshStiffness) or stiffness.grid is None:
        raise TypeError(f"stiffness must be a MeshStiffness of gearbench.mesh_stiffness, got "
                        f"{type(stiffness).__name__}")
    elif stiffness.km.shape[0] != len(cases):
        raise ValueError(f"stiffness has {stiffness.km.shape[0]} cases, cracks {len(cases)}")
    ms = stiffness
    tabs = np.empty((len(cases), ms.angle.size, 4))
    tabs[..., 0] = ms.km if st.km_constant is None else st.km_constant
    tabs[..., 1:] = friction_tables(mdl, ms)
    if not np.all(np.isfinite(tabs)):
        raise ValueError("mesh stiffness table has non-finite values")
    coef = np.ascontiguousarray(np.moveaxis(ms.grid.coefficients(np.moveaxis(tabs, 2, 1)), 1, 3))
    fmax = highest_frequency(system, mdl, float(tabs[..., 0].max()))
    if check_fs and fs < 2 * fmax:
        raise ValueError(f"fs = {fs!r} Hz is outside the allowed range [{2 * fmax:.6g}, inf): "
                         f"below twice the highest eigenfrequency {fmax:.6g} Hz of model {model}")
    n = mdl.n
    y0s = np.zeros((len(cases), 2 * n))
    bounds = np.empty((len(cases), n))
    rp = system.pinion.base_radius
    rmin = min(rp, system.gear.base_radius, system.support_a, system.support_b)
    rot = np.array([d.startswith(("th", "phi", "psi")) for d in mdl.dofs])
    for c in range(len(cases)):
        qs = static_state(mdl, float(tabs[c, 0, 0]), tuple(tabs[c, 0, 1:]))
        if st.initial == "static":
            y0s[c, :n] = qs
        ds = max(abs(float(mdl.g @ qs)), 1e-6)
        bounds[c] = DIVERGENCE_FACTOR * (np.abs(qs) + np.where(rot, ds / rmin, ds))
    spr = fs / fp
    spr_int = round(float(spr)) if abs(spr - round(spr)) <= 1e-9 * spr else 0
    return DynamicProblem(model=mdl, mats=mdl.acceleration_form(), tabs=tabs, coef=coef, grid=ms.grid,
                   omega=system.speed_p, y0s=y0s, bounds=bounds, dt=1.0 / fs, n_total=n_total, n_skip=n_skip,
                   angle_feedback=st.angle_feedback, stiffness=ms, params=_codegen.pack(mdl), fmax=fmax,
                   samples_per_rev=spr_int)


def auto_substeps(prob: DynamicProblem, integrator: str | None = None) -> int:
    """The automatic substep count: the damped system's stability bound (:func:`stable_substeps`)."""
    return stable_substeps(prob, integrator)


def damped_rate(prob: DynamicProblem) -> float:
    """Largest |λ|/2π (Hz) of the damped first-order system at the largest Km, at least ``prob.fmax``.

    Above ``fmax`` when a mode is over-damped (a stiff, heavily damped bearing): then the explicit step
    is bounded by stability, not by the undamped frequencies.  One eigenvalue problem of the 2n-state
    system (n ≤ 12), negligible against the integration.
    """
    km = float(prob.tabs[..., 0].max())
    return max(prob.fmax, float(modes(None, prob.model, km, damped=True).natural_frequencies.max()))


def stable_substeps(prob: DynamicProblem, integrator: str | None = None) -> int:
    """Smallest substep count with |λ|max·h ≤ OMEGA_H[integrator], λ the damped system's eigenvalues.

    Above the undamped bound 2π·f_max·h ≤ OMEGA_H when a mode is over-damped: a real eigenvalue −|λ| far
    beyond the undamped frequencies (8-DOF models of set A: 32 kHz against 13.8 kHz), for which an explicit
    step of the undamped bound lies outside the method's stability region.
    """
    integrator = T.default("integrator") if integrator is None else integrator
    return max(1, math.ceil(2 * math.pi * damped_rate(prob) * prob.dt / OMEGA_H[integrator]))


def integrate(prob: DynamicProblem, substeps: int, store: str | list = "yp", cases=None, parallel: bool = True,
              integrator: str | None = None, *, stride: int = 1, steady_state_tol: float | None = None) -> np.ndarray:
    """Run the kernel: the stored DOFs of every case at the output samples.

    Run the kernel: returns (n_cases, n_keep, n_store) of the stored DOFs at the output samples
    k·stride (k·stride ≥ n_skip).  Raises :class:`DivergenceError` when a case diverges.
    """
    mdl = prob.model
    names = [store] if isinstance(store, str) else list(store)
    idx = np.array([mdl.index(d) for d in names], dtype=np.int64)
    sel = np.arange(prob.n_cases) if cases is None else np.asarray(cases, dtype=np.int64)
    n_total = (prob.n_total - 1) // stride + 1
    n_skip = -(-prob.n_skip // stride)
    spr = prob.samples_per_rev // stride if prob.samples_per_rev % stride == 0 else 0
    if steady_state_tol is None:
        spr = 0
    ptol = 0.0 if steady_state_tol is None else float(steady_state_tol)
    out = np.empty((sel.size, n_total - n_skip, idx.size))
    status = np.zeros(sel.size, dtype=np.int64)
    g = prob.grid
    case_kernel, batch_kernel = _generated.KERNELS[mdl.name]
    integrator = T.default("integrator") if integrator is None else integrator
    method = _kernels.INTEGRATORS[integrator][0]
    fb = 1.0 if prob.angle_feedback else 0.0
    common = (g.breakpoints, g.n_cells, g.cell0, prob.omega, fb, mdl.index("thp"), method)
    tail = (prob.dt * stride, int(substeps), n_total, n_skip, idx)
    if parallel and sel.size > 1:
        coefs = prob.coef if cases is None else np.ascontiguousarray(prob.coef[sel])
        batch_kernel(prob.params, coefs, *common, np.ascontiguousarray(prob.y0s[sel]), *tail,
                                 np.ascontiguousarray(prob.bounds[sel]), spr, ptol, out, status)
    else:
        for c in range(sel.size):
            status[c] = case_kernel(prob.params, prob.coef[sel[c]], *common, prob.y0s[sel[c]], *tail,
                                    prob.bounds[sel[c]], spr, ptol, out[c])
    bad = np.flatnonzero(status)
    if bad.size:
        c = int(bad[0])
        k = int(status[c]) - 1
        raise DivergenceError(
            f"simulation diverged: case {int(sel[c])} has a non-finite or absurd state "
            f"(> {DIVERGENCE_FACTOR:g}× the static deflection) at t = {k * prob.dt * stride:.6g} s "
            f"(substeps = {substeps}); increase substeps or check the parameters")
    return out


def richardson_error(y_h: np.ndarray, y_ref: np.ndarray, order: int, ratio: float) -> float:
    """Relative error estimate of ``y_h`` from a run at ``ratio`` times its step on the same samples.

    ``ratio`` 2: twice as coarse, 0.5: twice as fine; e_h ≈ ||y_h − y_ref|| / |ratio^p − 1| (see
    module doc).
    """
    y_h = np.asarray(y_h, dtype=float)
    d = math.sqrt(float(np.sum((y_h - y_ref) ** 2)))
    ac = math.sqrt(float(np.sum((y_h - y_h.mean()) ** 2)))
    den = max(ac, AC_FLOOR * math.sqrt(float(np.sum(y_h ** 2))), 1e-300)
    return d / den / abs(ratio ** order - 1.0)


def _checked_run(prob: DynamicProblem, st: SimulationSettings, store, n_sub: int, auto: bool, check: list[int],
                 parallel: bool):
    """Integrate the cases of ``check`` with the accuracy control; returns (out, n_sub, errors).

    When the estimate exceeds rtol (automatic substeps) the next step is predicted from it,
    n ← max(n + 1, ⌈n·(err / (SAFETY·rtol))^(1/p)⌉), and checked against the previous run.
    """
    integ = st.integrator
    order = _kernels.INTEGRATORS[integ][1]
    iy = list(store).index("yp")
    tol = st.steady_state_tol
    par = parallel and len(check) > 1
    out = integrate(prob, n_sub, store, check, par, integ, steady_state_tol=tol)
    w2 = 2 * math.pi * prob.fmax * 2 * prob.dt / n_sub
    if w2 <= OMEGA_2H[integ]:           # the run at 2h on every second sample
        ref = integrate(prob, n_sub, "yp", check, par, integ, stride=2, steady_state_tol=tol)[:, :, 0]
        first = 2 * (-(-prob.n_skip // 2)) - prob.n_skip
        errors = [richardson_error(out[i, first::2, iy], ref[i], order, 2.0) for i in range(len(check))]
    else:                               # at h/2
        ref = integrate(prob, 2 * n_sub, "yp", check, par, integ, steady_state_tol=tol)[:, :, 0]
        errors = [richardson_error(out[i, :, iy], ref[i], order, 0.5) for i in range(len(check))]
    for _ in range(MAX_REFINEMENTS):
        if max(errors) <= st.rtol:
            break
        if not auto:
            log.warning("error estimate %.2e exceeds rtol %.2e at substeps = %d", max(errors), st.rtol, n_sub)
            break
        n_new = max(n_sub + 1, math.ceil(n_sub * (max(errors) / (SAFETY * st.rtol)) ** (1.0 / order)))
        log.info("error estimate %.2e > rtol %.2e: substeps %d -> %d", max(errors), st.rtol, n_sub, n_new)
        prev = out
        out = integrate(prob, n_new, store, check, par, integ, steady_state_tol=tol)
        errors = [richardson_error(out[i, :, iy], prev[i, :, iy], order, n_new / n_sub) for i in range(len(check))]
        n_sub = n_new
    else:
        if max(errors) > st.rtol:
            log.warning("error estimate %.2e still above rtol %.2e at substeps = %d", max(errors), st.rtol, n_sub)
    return out, n_sub, errors


def _run_cases(prob: DynamicProblem, st: SimulationSettings, store, n_sub: int, auto: bool, parallel: bool,
               n_cases: int, n_keep: int):
    """All cases at ``n_sub`` substeps with the accuracy check of ``st``: (out, n_sub, errors)."""
    errors: list[float] = []
    if st.accuracy_check == "none":
        out = integrate(prob, n_sub, store, None, parallel, st.integrator, steady_state_tol=st.steady_state_tol)
    elif st.accuracy_check == "all":
        out, n_sub, errors = _checked_run(prob, st, store, n_sub, auto, list(range(n_cases)), parallel)
    else:
        rep = 0 if st.accuracy_check == "first" else representative_case(prob)
        first, n_sub, errors = _checked_run(prob, st, store, n_sub, auto, [rep], parallel)
        others = [c for c in range(n_cases) if c != rep]
        out = np.empty((n_cases, n_keep, len(store)))
        out[rep] = first[0]
        if others:
            out[others] = integrate(prob, n_sub, store, others, parallel, st.integrator,
                                    steady_state_tol=st.steady_state_tol)
    return out, n_sub, errors


def representative_case(prob: DynamicProblem) -> int:
    """The case with the lowest Km anywhere (the strongest parametric excitation; first on ties)."""
    return int(np.argmin(prob.tabs[:, :, 0].min(axis=1)))


def _shallow(obj) -> dict:
    return {f.name: getattr(obj, f.name) for f in fields(obj)}


def _parameters(system: GearSystem) -> dict:
    out = {}
    for f in fields(system):
        val = getattr(system, f.name)
        if isinstance(val, (int, float, str)) or val is None:
            out[f.name] = val
    out["pair"] = {"pinion": _shallow(system.pinion), "gear": _shallow(system.gear), "driver": system.pair.driver}
    out["material"] = _shallow(system.material)
    return out


def simulate(system: GearSystem, cracks=None, settings: SimulationSettings | None = None, *,
             snr_db: float | None = None, seed: int = 0, dofs: bool = False,
             stiffness: MeshStiffness | None = None, parallel: bool = True, max_bytes=None) -> list[Record]:
    """Simulate the pinion response of every crack case of ``cracks`` (one batch).

    Parameters
    ----------
    system : GearSystem
        Every physical parameter comes from here (change some with ``system.with_(...)``).
    cracks : Crack, None or sequence of them
        The crack of pinion tooth 0 for each case (None = healthy).
    settings : SimulationSettings or None
        Model, duration, sampling rate, stiffness grid and integrator (default: ``SimulationSettings()``).
    snr_db : float or None
        White Gaussian measurement noise on yp (see :func:`gearbench.signals.add_noise`), from
        ``numpy.random.default_rng([seed, case_index])``; in ``SNR_DB_RANGE``.
    seed : int
        Seed of the measurement noise (≥ 0).
    dofs : bool
        Also return every DOF (``Record.states``).
    stiffness : MeshStiffness or None
        Precomputed Km for these cases (skips the stiffness computation).
    parallel : bool
        Parallel kernel over cases (results identical either way).
    max_bytes : int or None
        Refuse a simulation whose output would exceed this many bytes (default :data:`MAX_BYTES`).

    Returns
    -------
    list of Record, one per case, in order (``angle`` is one read-only array shared by all).
    """
    t_start = time.perf_counter()
    st = _settings(settings)
    if snr_db is not None:
        snr_db = v.real("snr_db", snr_db, lo=SNR_DB_RANGE[0], hi=SNR_DB_RANGE[1])
    seed = v.integer("seed", seed, lo=0)
    if not isinstance(dofs, bool):
        raise TypeError(f"dofs must be True or False, got {type(dofs).__name__} {dofs!r}")
    cases = as_cases(cracks)
    prob = prepare(system, cases, st, stiffness=stiffness, max_bytes=max_bytes)
    mdl = prob.model
    store = list(mdl.dofs) if dofs else ["yp"]
    n_keep = prob.n_total - prob.n_skip
    _check_bytes(8.0 * len(cases) * n_keep * (len(store) + (snr_db is not None)),
                 f"{len(cases)} case(s) × {n_keep} samples × {len(store) + (snr_db is not None)} arrays × 8 B",
                 max_bytes)
    iy = store.index("yp")
    auto = st.substeps is None
    n_sub = auto_substeps(prob, st.integrator) if auto else st.substeps
    out, n_sub, errors = _run_cases(prob, st, store, n_sub, auto, parallel, len(cases), n_keep)
    wall = time.perf_counter() - t_start
    from .. import __version__
    prov = {
        "package": "gearbench", "version": __version__, "simulator_version": SIMULATOR_VERSION,
        "system": _parameters(system), "settings": st.as_dict(), "settings_digest": st.digest(),
        "dofs": list(mdl.dofs), "substeps": int(n_sub), "step": prob.dt / n_sub,
        "integrator": f"{st.integrator} fixed step, event-aligned", "error_estimate": max(errors) if errors else None,
        "km_lookup": "nominal angle ωp·t" + (" + θp" if st.angle_feedback else ""),
        "mesh_damping": "constant" if system.mesh_damping is not None else "proportional",
        "wall_time_s": wall, "n_cases": len(cases),
    }
    angle = system.speed_p * np.arange(prob.n_skip, prob.n_total) * prob.dt
    angle.setflags(write=False)
    add_noise = None
    if snr_db is not None:
        from ..signals.noise import add_noise
    records = []
    for c, crack in enumerate(cases):
        yp = out[c, :, iy]
        if add_noise is not None:
            yp = add_noise(yp, snr_db, np.random.default_rng([seed, c]))
        states = {d: out[c, :, j] for j, d in enumerate(store)} if dofs else None
        records.append(Record(yp=yp, angle=angle, fs=float(st.fs), speed_p=system.speed_p,
                              load_torque=system.load_torque, crack=crack, model=st.model, method=st.method,
                              seed=seed, snr_db=snr_db, states=states, provenance=dict(prov), case_index=c))
    log.debug("simulated %d cases of %s in %.3f s (substeps %d, err %s)", len(cases), st.model, wall, n_sub,
              prov["error_estimate"])
    return records
