"""Assembly of the four lumped-parameter gear models of the seed (Paper IV; Papers II/III use the first).

All four are written in one form, which the kernels integrate without knowing the model:

    M q̈ + C0 q̇ + K0 q = F0 − N·g + μ·N·(f0·hx + f1·hp + f2·hg) + M·u·λ(t)

* q : the DOFs of the model (names in ``Model.dofs``), SI: m for translations, rad for rotations.
* M : diagonal mass/inertia matrix; K0, C0 : the constant bearing, shaft and (12 DOF) tilt-coupling
  stiffness/damping, plus the gyroscopic matrix (12 DOF) in C0.
* Mesh (sign convention of this package, **positive N = compression**):

      δ = (rp·θp − rg·θg) − (yp − yg) = g·q          mesh deflection along the line of action (m)
      N = Km(φ)·δ + Cm·δ̇                             total mesh force (N),  g = ∂δ/∂q

  rp, rg are the base radii; θp is positive in the pinion's running sense, θg in the gear's.  The
  force on the DOFs is −N·g: +N on yp, −N on yg, −rp·N on θp, +rg·N on θg.  This is the seed's set
  of equations (Paper IV eqs. for models 1–4) with the seed's N replaced by −N: the seed writes
  N = Km[(yp − yg) − (rp θp − rg θg)], which is negative under load.  Here the static deflection
  under the load torque Tg is positive, δ = Tg/(rg·Km), and yp (the output) is the same as the seed's.
* Mesh damping: Cm = cm_const + cm_sqrt·sqrt(Km): constant (GearSystem.mesh_damping) or
  proportional Cm = 2ξ·sqrt(Km·me), me = mp·mg/(mp + mg) (mesh_damping = None).
* Friction (models 1, 2, 4; x perpendicular to the line of action, along the direction the pinion
  surface moves): pair k carries Nk = (Kk/Km)·N (damping shared like stiffness) and the friction force
  on the pinion Fpk = μ·σk·Nk, on the gear −Fpk, σk = sign(sk − s_pitch) (the sliding velocity
  ωp·s − ωg·(L − s) changes sign at the pitch point).  The arms from the contact point to the disc
  centres are sk (pinion, from its base tangent point) and L − sk (gear), L = T1T2:
  Mp = −Σ sk·Fpk, Mg = +Σ (L − sk)·Fpk (in the running senses of θp, θg).  With
  f0 = Σσk·Kk/Km, f1 = Σσk·sk·Kk/Km, f2 = Σσk·(L − sk)·Kk/Km (tables over the pinion angle) this is
  the term μN(f0·hx + f1·hp + f2·hg), hx = e_xp − e_xg, hp = −e_θp, hg = +e_θg.
  Below the pitch point σ = −1 and the friction moment drives the (slower) pinion surface; summed
  over both discs friction always takes power out of the rigid-body rotation.

Rigid-body rotation.  θ is the vibratory rotation around the nominal rotation ωp·t (ωg·t).  The
rotations have one free rigid-body mode u (rp·θp = rg·θg, motor/load turning with their discs) with
no stiffness and no damping: K0·u = C0·u = g·u = 0.  The external torques balance statically
(Tp = Tg·rp/rg), but the friction loss does not, so left alone the rigid mode would decelerate and
θ would drift quadratically (tens of radians in 0.1 s with μ = 0.06).  We model an ideal speed
control: the term M·u·λ(t) (λ chosen so that uᵀM q̈ = 0) holds the mean rotation at the nominal
speed.  Because the forces do not depend on the rigid coordinate and M·u is M-orthogonal to every
flexible mode, this changes nothing but the rigid coordinate: δ, yp and all flexible motion are
exactly those of the unprojected equations, and θ stays a bounded vibration.  Numerically the
projection P = I − u·uᵀM/(uᵀMu) is folded into the constant matrices (``acceleration_form``).

Model 4 (12 DOF) supports: each shaft sits on two supports at distances a (K1) and b (K2) from the
disc.  Decision: K1 = K2 = K_bearing/2 (and the same split of the bearing damping), so that the
translational stiffness T = K1 + K2 equals the radial bearing stiffness of models 1–3 and model 4
with a = b reduces exactly to model 2 (the seed's statement).  R = a²K1 + b²K2;
C = a·K1 − b·K2 (pinion), −a·K1 + b·K2 (gear).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import _settings as T
from .._settings import MODELS
from ..presets import GearSystem

#: DOF names of each model, in state order
DOFS = {
    "6dof": ("xp", "yp", "thp", "xg", "yg", "thg"),
    "8dof": ("xp", "yp", "thp", "xg", "yg", "thg", "thm", "thb"),
    "8to6dof": ("yp", "thp", "yg", "thg", "thm", "thb"),
    "12dof": ("xp", "yp", "thp", "xg", "yg", "thg", "thm", "thb", "phip", "psip", "phig", "psig"),
}


def check_model(model: str) -> str:
    """Return ``model`` if it is one of :data:`MODELS`, else raise ``ValueError``."""
    if model not in MODELS:
        raise ValueError(f"model = {model!r} is not one of {list(MODELS)}")
    return model


@dataclass(frozen=True)
class Model:
    """Constant matrices of one model (see module doc for the equation).

    Attributes
    ----------
    name : str
    dofs : tuple of str
    mass : ndarray (n,)  diagonal of M (kg, kg m²)
    k0, c0 : ndarray (n, n)  constant stiffness (N/m, N, N m/rad) and damping + gyroscopic matrices
    f0 : ndarray (n,)  external forces/torques (N, N m)
    g : ndarray (n,)  mesh direction, δ = g·q
    hx, hp, hg : ndarray (n,)  friction directions (see module doc)
    u : ndarray (n,)  rigid-body rotation mode
    friction_coef : float  μ used (0 for "8to6dof")
    cm_const, cm_sqrt : float  Cm = cm_const + cm_sqrt·sqrt(Km) (N s/m)
    loa_length, s_pitch : float  (m)
    """

    name: str
    dofs: tuple
    mass: np.ndarray
    k0: np.ndarray
    c0: np.ndarray
    f0: np.ndarray
    g: np.ndarray
    hx: np.ndarray
    hp: np.ndarray
    hg: np.ndarray
    u: np.ndarray
    friction_coef: float
    cm_const: float
    cm_sqrt: float
    loa_length: float
    s_pitch: float

    @property
    def n(self) -> int:
        """Number of degrees of freedom."""
        return len(self.dofs)

    def index(self, dof: str) -> int:
        """Index of degree of freedom ``dof`` in the state."""
        return self.dofs.index(dof)

    def mesh_damping(self, km):
        """Cm at mesh stiffness ``km`` (N s/m)."""
        return self.cm_const + self.cm_sqrt * np.sqrt(km)

    def stiffness(self, km, f=(0.0, 0.0, 0.0)):
        """Linearised stiffness at fixed Km.

        K0 + Km·(g − μ·(f0·hx + f1·hp + f2·hg))·gᵀ (the force −N·g + μN(…) with N = Km·g·q moved to
        the left-hand side; not symmetric with friction).

        ``f`` = (f0, f1, f2) friction weights (0 → friction ignored, the default for modal work).
        """
        fr = self.friction_coef * (f[0] * self.hx + f[1] * self.hp + f[2] * self.hg)
        return self.k0 + km * np.outer(self.g - fr, self.g)

    def damping(self, km, f=(0.0, 0.0, 0.0)):
        """Linearised damping at fixed Km: C0 (incl. gyroscopic) + Cm(Km)·(g − μ·(…))·gᵀ."""
        fr = self.friction_coef * (f[0] * self.hx + f[1] * self.hp + f[2] * self.hg)
        return self.c0 + self.mesh_damping(km) * np.outer(self.g - fr, self.g)

    def acceleration_form(self):
        """Matrices of q̈ = b − AK·q − AC·q̇ − N·am + μN(f0·ax + f1·ap + f2·ag), projection folded in.

        Returns (ak, ac, b, am, ax, ap, ag), all float64, C-contiguous, read-only (computed once).
        """
        return self._acceleration_form

    @cached_property
    def _acceleration_form(self):
        n = self.n
        minv = 1.0 / self.mass
        u = self.u
        umu = float(u @ (self.mass * u))
        proj = np.eye(n) - np.outer(u, u * self.mass) / umu if umu > 0 else np.eye(n)

        def acc(v):
            return proj @ (minv[:, None] * v) if v.ndim == 2 else proj @ (minv * v)

        out = tuple(np.ascontiguousarray(acc(a), dtype=np.float64)
                    for a in (self.k0, self.c0, self.f0, self.g, self.hx, self.hp, self.hg))
        for a in out:
            a.setflags(write=False)
        return out


def assemble(system: GearSystem, model: str | None = None, *, gyroscopic: bool | None = None,
             speed_p: float | None = None) -> Model:
    """The constant matrices of ``model`` for ``system`` (all parameters from the GearSystem).

    ``gyroscopic`` switches the Ip·ω terms of model 4; ``speed_p`` (rad/s) overrides the running
    speed used in them (Campbell diagram).  ``model``, ``gyroscopic``: None is the settings table's
    default (:data:`gearbench._settings.TABLE`).
    """
    model = T.default("model") if model is None else model
    gyroscopic = T.default("gyroscopic") if gyroscopic is None else gyroscopic
    check_model(model)
    dofs = DOFS[model]
    n = len(dofs)
    ix = {d: i for i, d in enumerate(dofs)}
    pair = system.pair
    rp, rg = system.pinion.base_radius, system.gear.base_radius
    mass = np.zeros(n)
    k0 = np.zeros((n, n))
    c0 = np.zeros((n, n))
    f0 = np.zeros(n)
    g = np.zeros(n)
    hx, hp, hg, u = (np.zeros(n) for _ in range(4))

    def put(d, m, k=0.0, c=0.0):
        if d in ix:
            i = ix[d]
            mass[i] = m
            k0[i, i] += k
            c0[i, i] += c

    kbp, kbg = system.bearing_stiffness_p, system.bearing_stiffness_g
    cbp, cbg = system.bearing_damping_p, system.bearing_damping_g
    put("xp", system.mass_p, kbp, cbp)
    put("yp", system.mass_p, kbp, cbp)
    put("xg", system.mass_g, kbg, cbg)
    put("yg", system.mass_g, kbg, cbg)
    put("thp", system.inertia_p)
    put("thg", system.inertia_g)
    g[ix["yp"]], g[ix["yg"]], g[ix["thp"]], g[ix["thg"]] = -1.0, 1.0, rp, -rg
    u[ix["thp"]], u[ix["thg"]] = 1.0 / rp, 1.0 / rg
    hp[ix["thp"]], hg[ix["thg"]] = -1.0, 1.0
    mu = 0.0 if model == "8to6dof" else system.friction_coef
    if "xp" in ix:
        hx[ix["xp"]], hx[ix["xg"]] = 1.0, -1.0
    if model == "6dof":
        f0[ix["thp"]] = system.driving_torque
        f0[ix["thg"]] = -system.load_torque
    else:
        put("thm", system.inertia_m)
        put("thb", system.inertia_b)
        kt, ct = system.shaft_stiffness, system.shaft_damping
        for a, b in (("thp", "thm"), ("thg", "thb")):
            i, j = ix[a], ix[b]
            for mat, val in ((k0, kt), (c0, ct)):
                mat[i, i] += val
                mat[j, j] += val
                mat[i, j] -= val
                mat[j, i] -= val
        f0[ix["thm"]] = system.driving_torque
        f0[ix["thb"]] = -system.load_torque
        u[ix["thm"]], u[ix["thb"]] = 1.0 / rp, 1.0 / rg
    if model == "12dof":
        a, b = system.support_a, system.support_b
        wp = system.speed_p if speed_p is None else speed_p
        wg = wp * system.pinion.n_teeth / system.gear.n_teeth
        put("phip", system.diametral_inertia_p)
        put("psip", system.diametral_inertia_p)
        put("phig", system.diametral_inertia_g)
        put("psig", system.diametral_inertia_g)
        for sfx, kb, cb, sign, ip, w, gs in (("p", kbp, cbp, 1.0, system.inertia_p, wp, 1.0),
                                             ("g", kbg, cbg, -1.0, system.inertia_g, wg, -1.0)):
            for mat, tot in ((k0, kb), (c0, cb)):
                k1 = k2 = tot / 2.0                     # decision: K1 = K2 = K_bearing / 2
                t_, r_ = k1 + k2, a * a * k1 + b * b * k2
                c_ = sign * (a * k1 - b * k2)           # pinion aK1 − bK2, gear −aK1 + bK2
                x, y, phi, psi = (ix[d + sfx] for d in ("x", "y", "phi", "psi"))
                # T already on x, y from the radial bearing (T = K1 + K2 = K_bearing)
                assert math.isclose(t_, tot)
                mat[phi, phi] += r_
                mat[psi, psi] += r_
                mat[x, psi] += c_                      # m ẍ = … − C ψ ;  Id ψ̈ = … − C x
                mat[psi, x] += c_
                mat[y, phi] -= c_                      # m ÿ = … + C φ ;  Id φ̈ = … + C y
                mat[phi, y] -= c_
            if gyroscopic:
                phi, psi = ix["phi" + sfx], ix["psi" + sfx]
                # pinion: Id φ̈ = +Ip ω ψ̇, Id ψ̈ = −Ip ω φ̇; gear (opposite rotation): signs flipped
                c0[phi, psi] -= gs * ip * w
                c0[psi, phi] += gs * ip * w
    if system.mesh_damping is not None:
        cm_const, cm_sqrt = float(system.mesh_damping), 0.0
    else:
        cm_const, cm_sqrt = 0.0, 2.0 * system.mesh_damping_ratio * math.sqrt(system.equivalent_mass)
    return Model(name=model, dofs=dofs, mass=mass, k0=k0, c0=c0, f0=f0, g=g, hx=hx, hp=hp, hg=hg,
                 u=u, friction_coef=float(mu), cm_const=cm_const, cm_sqrt=cm_sqrt,
                 loa_length=pair.loa_length, s_pitch=pair.s_pitch)


def friction_tables(model: Model, stiffness) -> np.ndarray:
    """Per-node friction weights f0, f1, f2 (see module doc) from the pair data of a MeshStiffness.

    The sliding direction σ of each contact is the segment's (``MeshStiffness.sliding_sign``,
    constant between the pitch-point crossings), not re-derived from a node's coordinate, so the
    weights jump exactly at the pitch point.  Returns (n_cases, n_nodes, 3).
    """
    kk = np.where(stiffness.active[None], stiffness.pair_stiffness, 0.0)
    km = kk.sum(axis=2)
    w = stiffness.sliding_sign[None] * kk / np.where(km > 0, km, 1.0)[..., None]
    s = stiffness.contact_s[None]
    return np.stack([w.sum(axis=2), (w * s).sum(axis=2), (w * (model.loa_length - s)).sum(axis=2)],
                    axis=-1)
