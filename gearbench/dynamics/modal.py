"""Modal analysis of the linearised models at a fixed mesh stiffness.

Eigenfrequencies, mode shapes, frequency response (receptance) and the Campbell diagram of model 4.

Linearised model at fixed Km (friction ignored unless friction weights are given, see
:meth:`gearbench.dynamics.models.Model.stiffness`):

    M q̈ + C q̇ + K q = F,   K = K0 + Km·g·gᵀ,   C = C0 + Cm(Km)·g·gᵀ   (C0 holds the gyroscopic terms)

* Eigenfrequencies: state matrix A = [[0, I], [−M⁻¹K, −M⁻¹C]]; λ = −ζωn ± iωd.  The rigid-body
  rotation (λ = 0) is dropped.  ``damped=False`` uses C = G (gyroscopic only).
* Receptance: H(ω) = [K − ω²M + iωC]⁻¹ (m/N), entry (out, in); by default yp per unit force at
  the pinion centre in y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _settings as T
from .. import _validate as v
from ..presets import GearSystem
from ..stiffness.settings import StiffnessSettings
from .models import Model, assemble

#: the model of a Campbell diagram by default: model 4, the one with gyroscopic terms
GYROSCOPIC_MODEL = "12dof"
#: the grid of :func:`mean_km` (the mean of Km converges on a coarser grid than its curve)
MEAN_KM_GRID = StiffnessSettings(points_per_mesh=50, n_slices=20)

#: relative threshold under which an eigenvalue is the rigid-body mode
_RIGID_TOL = 1e-6


@dataclass(frozen=True)
class Modes:
    """Modes of the linearised model, sorted by frequency (rigid-body mode removed).

    frequencies : (m,) damped natural frequencies ωd/2π (Hz) (undamped ωn/2π when damped=False)
    natural_frequencies : (m,) |λ|/2π (Hz)
    damping_ratios : (m,) ζ = −Re λ/|λ|
    shapes : (n, m) complex mode shapes (displacement part), normalised to max |·| = 1
    dofs : tuple of str
    km : float (N/m)
    """

    frequencies: np.ndarray
    natural_frequencies: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    dofs: tuple
    km: float


def _model(system, model, gyroscopic=None, speed_p=None):
    if isinstance(model, Model):
        return model
    return assemble(system, model, gyroscopic=gyroscopic, speed_p=speed_p)


def mean_km(system: GearSystem, settings=None) -> float:
    """Mean healthy mesh stiffness over one revolution (N/m).

    ``settings``: the :class:`~gearbench.stiffness.StiffnessSettings` of the Km (None:
    :data:`MEAN_KM_GRID`, a mean converges on a coarser grid than the curve).
    """
    from ..stiffness import mesh_stiffness
    return float(mesh_stiffness(system, None, MEAN_KM_GRID if settings is None else settings).km.mean())


def modes(system: GearSystem, model=None, km: float | None = None, *, damped: bool = True,
          gyroscopic: bool | None = None, speed_p: float | None = None, friction=(0.0, 0.0, 0.0)) -> Modes:
    """Eigenfrequencies and mode shapes of ``model`` at mesh stiffness ``km`` (N/m; default the mean healthy Km).

    ``numpy.linalg.eig`` of the first-order state matrix.
    """
    mdl = _model(system, model, gyroscopic, speed_p)
    km = mean_km(system) if km is None else v.positive("km", km)
    n = mdl.n
    k = mdl.stiffness(km, friction)
    c = mdl.damping(km, friction) if damped else (mdl.c0 - mdl.c0.T) / 2.0   # gyroscopic part only
    minv = 1.0 / mdl.mass
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv[:, None] * k
    a[n:, n:] = -minv[:, None] * c
    lam, vec = np.linalg.eig(a)
    scale = max(np.abs(lam).max(), 1.0)
    keep = (lam.imag > _RIGID_TOL * scale) | ((np.abs(lam.imag) <= _RIGID_TOL * scale)
                                               & (np.abs(lam) > _RIGID_TOL * scale))
    # complex pairs: keep Im > 0; over-damped real modes are kept once each
    lam, vec = lam[keep], vec[:n, keep]
    wd = np.abs(lam.imag)
    order = np.argsort(np.where(wd > 0, wd, np.abs(lam)))
    lam, vec = lam[order], vec[:, order]
    shapes = vec / np.abs(vec).max(axis=0, keepdims=True)
    two_pi = 2 * math.pi
    return Modes(frequencies=np.abs(lam.imag) / two_pi, natural_frequencies=np.abs(lam) / two_pi,
                 damping_ratios=-lam.real / np.abs(lam), shapes=shapes, dofs=mdl.dofs, km=km)


def highest_frequency(system: GearSystem, model=None, km: float | None = None, **kw) -> float:
    """Highest undamped natural frequency (Hz) at ``km``."""
    return float(modes(system, model, km, damped=False, **kw).natural_frequencies.max())


def frf(system: GearSystem, model=None, km: float | None = None, freqs=None, *,
        out: str = "yp", inp: str = "yp", gyroscopic: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Receptance H(f) = q_out / F_in (m/N) of the linearised model at ``km`` over ``freqs`` (Hz).

    Default: yp per unit force in y at the pinion centre, 10 Hz … 20 kHz (4000 points).
    Returns (freqs, H complex).
    """
    mdl = _model(system, model, gyroscopic)
    km = mean_km(system) if km is None else v.positive("km", km)
    freqs = np.linspace(10.0, 20e3, 4000) if freqs is None else np.asarray(freqs, dtype=float)
    if freqs.ndim != 1 or freqs.size == 0 or not np.all(np.isfinite(freqs)) or np.any(freqs <= 0):
        raise ValueError("freqs must be a non-empty 1-D array of finite frequencies > 0 (Hz)")
    for name, d in (("out", out), ("inp", inp)):
        v.choice(name, d, set(mdl.dofs))
    io, ii = mdl.index(out), mdl.index(inp)
    k, c, m = mdl.stiffness(km), mdl.damping(km), np.diag(mdl.mass)
    rhs = np.zeros(mdl.n, dtype=complex)
    rhs[ii] = 1.0
    h = np.empty(freqs.size, dtype=complex)
    for i, f in enumerate(freqs):
        w = 2 * math.pi * f
        h[i] = np.linalg.solve(k - w * w * m + 1j * w * c, rhs)[io]
    return freqs, h


def peak_frequencies(freqs, h, prominence: float = 0.05) -> np.ndarray:
    """Frequencies (Hz) of the local maxima of |h|, refined by a parabola.

    Frequencies of the local maxima of |h| (those above ``prominence``·max|h| of a neighbour
    minimum ratio), refined by a parabola through the three points around each maximum (Hz).
    """
    a = np.abs(np.asarray(h))
    f = np.asarray(freqs, dtype=float)
    idx = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
    out = []
    for i in idx:
        lo = a[:i].min() if i > 0 else a[i]
        hi = a[i + 1:].min() if i + 1 < a.size else a[i]
        if a[i] - max(lo, hi) < prominence * a[i] and a[i] < prominence * a.max():
            continue
        y0, y1, y2 = np.log(a[i - 1:i + 2])
        den = y0 - 2 * y1 + y2
        dx = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        out.append(f[i] + dx * (f[i + 1] - f[i]))
    return np.array(out)


@dataclass(frozen=True)
class Campbell:
    """Eigenfrequencies (Hz) against pinion speed.

    ``frequencies[i, j]`` mode j at ``speeds[i]`` (rad/s), modes sorted by frequency at each speed.
    """

    speeds: np.ndarray
    frequencies: np.ndarray
    gyroscopic: bool
    km: float


def campbell(system: GearSystem, speeds=None, *, model: str | None = None, km: float | None = None,
             gyroscopic: bool | None = None, damped: bool = False) -> Campbell:
    """Campbell diagram of ``model`` (default model 4) at constant ``km`` (default mean healthy Km).

    ``speeds`` pinion speeds (rad/s), default 0 … 10× the system speed (41 points).  The
    gyroscopic terms Ip·ωp, Ig·ωg scale with the speed; ``gyroscopic=False`` removes them (the
    lines are then flat).
    """
    model = GYROSCOPIC_MODEL if model is None else model
    gyroscopic = T.default("gyroscopic") if gyroscopic is None else gyroscopic
    km = mean_km(system) if km is None else v.positive("km", km)
    speeds = (np.linspace(0.0, 10 * system.speed_p, 41) if speeds is None
              else np.asarray(speeds, dtype=float))
    if speeds.ndim != 1 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
        raise ValueError("speeds must be a 1-D array of finite speeds >= 0 (rad/s)")
    rows = []
    for w in speeds:
        mdl = assemble(system, model, gyroscopic=gyroscopic, speed_p=float(w) if w > 0 else 0.0)
        rows.append(modes(system, mdl, km, damped=damped).frequencies)
    m = min(len(r) for r in rows)
    return Campbell(speeds=speeds, frequencies=np.array([r[:m] for r in rows]), gyroscopic=gyroscopic,
                    km=km)
