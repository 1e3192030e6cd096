"""Field-tier dynamics: a prescribed fluctuating speed, a transmission-error excitation, a varying load.

:func:`simulate_field` integrates the models of :mod:`.models` with the nominal pinion angle φ(t) =
∫ω dt of a :class:`Drive` instead of ωp·t, the transmission error e(t) added to the mesh deflection
and the load factor L(t) on the external torques (equations in :mod:`._field_kernels`).  The mesh
events are where φ(t) meets the breakpoints of the stiffness grid, found by inverting φ(t) inside
each output interval.  The constant-speed simulator (:func:`gearbench.simulate`) is not changed.

:func:`bearing_forces` gives the force every shaft puts on the housing through its bearings,
F = K_b·q + C_b·q̇ (the bearing rows of K0 and C0, for model 4 the two supports together, tilt
coupling included), the input of the housing transfer path of :mod:`gearbench.sensors.transfer`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _kernels
from .models import Model
from .settings import SimulationSettings
from .simulate import DivergenceError, DynamicProblem, auto_substeps, prepare

#: translational bearing DOFs, in the order of :func:`bearing_forces` (those a model has)
BEARING_DOFS = ("xp", "yp", "xg", "yg")


@dataclass(frozen=True)
class Drive:
    """Prescribed inputs at the output samples t_k = k/fs, k = 0 … n_total − 1.

    Parameters
    ----------
    angle : ndarray (n_total,)
        Nominal pinion angle φ(t_k) (rad), increasing.
    speed : ndarray (n_total,)
        Its rate ω(t_k) = dφ/dt (rad/s), > 0.
    te, te_rate : ndarray (n_total,) or (n_cases, n_total)
        Transmission-error excitation e(t_k) along the line of action (m) and de/dt (m/s).
    load : ndarray (n_total,)
        Load factor L(t_k) on the driving and load torques (−), > 0.
    """

    angle: np.ndarray
    speed: np.ndarray
    te: np.ndarray
    te_rate: np.ndarray
    load: np.ndarray

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ("angle", "speed", "te", "te_rate", "load"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if not np.all(np.isfinite(a)):
                raise ValueError(f"Drive.{name} has non-finite values")
            set_(self, name, a)
        n = self.angle.shape[0]
        if self.angle.ndim != 1 or n < 2:
            raise ValueError(f"Drive.angle must be 1-D with at least 2 samples, got shape {self.angle.shape}")
        for name in ("speed", "load"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"Drive.{name} has shape {getattr(self, name).shape}, expected ({n},)")
        if np.any(self.speed <= 0):
            raise ValueError(f"Drive.speed must be > 0 rad/s, got min {self.speed.min()!r}")
        if np.any(np.diff(self.angle) <= 0):
            raise ValueError("Drive.angle must be strictly increasing")
        if np.any(self.load <= 0):
            raise ValueError(f"Drive.load must be > 0, got min {self.load.min()!r}")
        if self.te.shape != self.te_rate.shape or self.te.shape[-1] != n or self.te.ndim > 2:
            raise ValueError(f"Drive.te {self.te.shape} and te_rate {self.te_rate.shape} must both be ({n},) "
                             f"or (n_cases, {n})")

    @classmethod
    def constant(cls, omega: float, n_total: int, dt: float) -> Drive:
        """The constant-speed drive φ = ω·t, no transmission error, nominal load (a check of the kernel)."""
        t = np.arange(n_total) * dt
        z = np.zeros(n_total)
        return cls(angle=omega * t, speed=np.full(n_total, float(omega)), te=z, te_rate=z, load=np.ones(n_total))


@dataclass(frozen=True)
class FieldResponse:
    """States of a field-tier run: ``y[c, k, j]`` = state ``names[j]`` of case c at kept sample k.

    ``names`` are DOF names (m, rad) and their rates with a trailing ``_dot`` (m/s, rad/s).
    """

    model: Model
    names: tuple
    y: np.ndarray
    substeps: int
    n_skip: int

    def state(self, name: str) -> np.ndarray:
        """(n_cases, n_keep) of one stored state."""
        return self.y[:, :, self.names.index(name)]


def bearing_forces(model: Model, q: np.ndarray, qd: np.ndarray) -> dict:
    """Force each shaft puts on the housing through its bearings (N): F = K_b·q + C_b·q̇.

    ``q``, ``qd``: (..., n) positions and rates of every DOF.  Returns {dof: (...,)} for the
    translational bearing DOFs of the model (:data:`BEARING_DOFS`): the rows of K0 and C0 of those
    DOFs hold only the bearing terms (model 4: both supports and their tilt coupling; the mesh and
    friction forces are separate in the model), so this is the reaction the housing carries.
    """
    return state_bearing_forces(model, np.concatenate([np.asarray(q, float), np.asarray(qd, float)], axis=-1))


def state_bearing_forces(model: Model, y: np.ndarray) -> dict:
    """:func:`bearing_forces` of full states ``y`` (..., 2n) = [q, q̇] (one matrix product)."""
    names = [d for d in BEARING_DOFS if d in model.dofs]
    w = np.stack([np.concatenate([model.k0[model.index(d)], model.c0[model.index(d)]]) for d in names], axis=1)
    f = np.asarray(y, dtype=float) @ w
    return {d: np.ascontiguousarray(f[..., j]) for j, d in enumerate(names)}


def initial_states(prob: DynamicProblem, drive: Drive) -> np.ndarray:
    """Static equilibrium of every case at t = 0 of the drive: Km and friction at φ(0), load L(0), error e(0).

    Solves AK·q + Km·(g·q + e)·(am − μ(f·a)) = L·b with uᵀM·q = 0 (the static form of the field
    equations, as :func:`gearbench.dynamics.static_state` at constant speed); velocities 0.
    Returns (n_cases, 2n).
    """
    mdl = prob.model
    ak, _ac, b, am, ax, ap, ag = prob.mats
    g = prob.grid
    cc = np.moveaxis(prob.coef, 3, 1)             # (cases, 4, cells, 6) → evaluate per column
    a0 = float(drive.angle[0]) % (2 * math.pi)
    te0 = np.broadcast_to(drive.te, (prob.n_cases, drive.angle.shape[0]))[:, 0]
    out = np.zeros((prob.n_cases, 2 * mdl.n))
    for c in range(prob.n_cases):
        km, f0, f1, f2 = (float(x) for x in g.evaluate(cc[c], [a0])[:, 0])
        fr = mdl.friction_coef * (f0 * ax + f1 * ap + f2 * ag)
        ks = ak + km * np.outer(am - fr, mdl.g)
        a = np.vstack([ks, (mdl.mass * mdl.u)[None]])
        rhs = np.concatenate([drive.load[0] * b - km * te0[c] * (am - fr), [0.0]])
        out[c, :mdl.n] = np.linalg.lstsq(a, rhs, rcond=None)[0]
    return out


def _check_drive(prob: DynamicProblem, drive: Drive, system) -> None:
    if drive.angle.shape[0] != prob.n_total:
        raise ValueError(f"Drive has {drive.angle.shape[0]} samples, the simulation {prob.n_total} "
                         f"(revolutions·fs/shaft frequency at the nominal speed)")
    if drive.te.ndim == 2 and drive.te.shape[0] != prob.n_cases:
        raise ValueError(f"Drive.te has {drive.te.shape[0]} cases, the simulation {prob.n_cases}")
    fm = float(drive.speed.max()) / (2 * math.pi) * system.pinion.n_teeth
    if fm >= 0.5 / prob.dt:
        raise ValueError(f"Drive.speed reaches {drive.speed.max():.6g} rad/s: mesh frequency {fm:.6g} Hz above "
                         f"the Nyquist frequency {0.5 / prob.dt:.6g} Hz")


def simulate_field(system, cracks, settings: SimulationSettings, drive: Drive, *, stiffness=None,
                   store=None, substeps: int | None = None, parallel: bool = True) -> FieldResponse:
    """Integrate every crack case at the prescribed drive (see module doc).

    Parameters
    ----------
    system, cracks, settings, stiffness
        As for :func:`gearbench.simulate`; the sample count comes from ``settings`` at the nominal
        speed ``system.speed_p``.  ``angle_feedback`` is refused (the angle is prescribed).
    drive : Drive
        φ, ω, e, ė and L at the output samples.
    store : list of str or None
        States to keep (DOF names, and ``<dof>_dot`` for rates); default: every DOF and rate.
    substeps : int or None
        Steps per output sample, at most (None: the automatic bound of the constant-speed
        simulator, 2π·f_max·h ≤ 1 for DP5).
    parallel : bool
        Parallel kernel over cases (the results are the same either way).
    """
    if settings.angle_feedback:
        raise ValueError("angle_feedback = True is not available with a prescribed angle (field tier)")
    prob = prepare(system, cracks, settings, stiffness=stiffness)
    return integrate_field(prob, system, settings.integrator, drive, store=store, substeps=substeps,
                           parallel=parallel)


def integrate_field(prob: DynamicProblem, system, integrator: str, drive: Drive, *, store=None, substeps=None,
                    parallel: bool = True, y0s: np.ndarray | None = None) -> FieldResponse:
    """Run the field kernel on a prepared :class:`DynamicProblem` (see :func:`simulate_field`).

    ``y0s``: initial states (n_cases, 2n); default the problem's (the static state at angle 0).
    """
    from . import _generated_field

    _check_drive(prob, drive, system)
    y0s = prob.y0s if y0s is None else np.ascontiguousarray(y0s, dtype=np.float64)
    if y0s.shape != prob.y0s.shape:
        raise ValueError(f"y0s has shape {y0s.shape}, expected {prob.y0s.shape}")
    mdl = prob.model
    names = [*mdl.dofs, *(d + "_dot" for d in mdl.dofs)] if store is None else list(store)
    allnames = [*mdl.dofs, *(d + "_dot" for d in mdl.dofs)]
    unknown = [s for s in names if s not in allnames]
    if unknown:
        raise ValueError(f"store: {unknown} are not states of model {mdl.name}; allowed: {allnames}")
    idx = np.array([allnames.index(s) for s in names], dtype=np.int64)
    n_sub = auto_substeps(prob, integrator) if substeps is None else int(substeps)
    if n_sub < 1:
        raise ValueError(f"substeps = {substeps!r} must be >= 1")
    method = _kernels.INTEGRATORS[integrator][0]
    nc = prob.n_cases
    te = np.ascontiguousarray(np.broadcast_to(drive.te, (nc, prob.n_total)))
    ter = np.ascontiguousarray(np.broadcast_to(drive.te_rate, (nc, prob.n_total)))
    out = np.empty((nc, prob.n_total - prob.n_skip, idx.size))
    status = np.zeros(nc, dtype=np.int64)
    g = prob.grid
    case_k, batch_k = _generated_field.KERNELS[mdl.name]
    common = (g.breakpoints, g.n_cells, g.cell0, drive.angle, drive.speed)
    if parallel and nc > 1:
        batch_k(prob.params, prob.coef, *common, te, ter, drive.load, method, y0s, prob.dt, n_sub,
                prob.n_total, prob.n_skip, idx, prob.bounds, out, status)
    else:
        for c in range(nc):
            status[c] = case_k(prob.params, prob.coef[c], *common, te[c], ter[c], drive.load, method,
                               y0s[c], prob.dt, n_sub, prob.n_total, prob.n_skip, idx, prob.bounds[c], out[c])
    bad = np.flatnonzero(status)
    if bad.size:
        c = int(bad[0])
        raise DivergenceError(f"field simulation diverged: case {c} at sample {int(status[c]) - 1} "
                              f"(substeps = {n_sub}); increase substeps or check the drive")
    return FieldResponse(model=mdl, names=tuple(names), y=out, substeps=n_sub, n_skip=prob.n_skip)
