"""Tooth-root crack growth of the cracked pinion tooth: a Weibull initiation time, then threshold-aware Paris growth.

Model
-----
1. **Initiation.**  A new pinion carries no crack for a random number of operating hours
   T_init ~ Weibull(shape k, scale λ) (``initiation_shape``, ``initiation_scale_hours``; λ = 0
   disables it: the initial flaw is present from the first hour).  High-cycle tooth-root fatigue
   spends most of its life in initiation (Glodež, Šraml & Kramberger 2002, "A computational model
   for determination of service life of gears", Int. J. Fatigue 24: the propagation period is a
   small fraction of the total life); the Weibull form is the usual life distribution of gears
   (ISO 6336-6 / Bertsche 2008).  λ and k are *modelling choices* of this benchmark, not fitted
   numbers.
2. **Initial flaw.**  At initiation a crack of depth a_i appears, log-normal with median
   ``initial_depth_median`` and log-standard deviation ``initial_depth_log_std`` (microstructural
   short cracks of case-hardened gear steels are of the order of the grain / inclusion size,
   10–100 µm).  A flaw too small for the stress does **not** grow (see 3): it is a non-propagating
   crack until the load rises.
3. **Propagation** with a threshold (Klesnil & Lukáš 1972, "Influence of strength and stress history
   on growth and stabilisation of fatigue cracks", Eng. Fract. Mech. 4: da/dN = C·(ΔK^m − ΔK_th^m))
   and the short-crack correction of El Haddad, Topper & Smith (1979, "Prediction of non propagating
   cracks", Eng. Fract. Mech. 11):

       da/dN = C·[ΔK_eff^m − ΔK_th^m]   if ΔK_eff > ΔK_th, else 0,
       ΔK_eff = F(α)·Δσ·sqrt(π·(a + a_EH)),   a_EH = (1/π)·(ΔK_th / (F(0)·Δσ_e))²,

   with a the crack depth q0 along its path (m), ΔK in MPa·√m, da/dN in m/cycle, Δσ = σ_root (R = 0:
   the tooth is loaded once per pinion revolution in one direction and unloaded out of mesh).
   a_EH is El Haddad's intrinsic crack length (written for an edge crack, F(0) = 1.122, so that a
   vanishing crack has the threshold stress Δσ_e, the endurance limit, and a long crack the
   threshold ΔK_th: the Kitagawa–Takahashi diagram).  Short cracks thus grow below the long-crack
   threshold, long cracks follow Paris' law; a crack at a stress below its threshold is arrested.
   ``threshold_sif_range`` = 0 gives plain Paris growth (a_EH = 0).

   * ΔK_th (``threshold_sif_range``) = 6.0 MPa√m: Barsom & Rolfe (Fracture and Fatigue Control in
     Structures, 3rd ed. 1999), lower bound of the threshold of martensitic and ferrite–pearlite
     steels for R ≤ 0.1, 5.5 ksi√in.
   * Δσ_e (``fatigue_limit_range``) = 1000 MPa: the pulsating (R = 0) bending endurance limit of
     un-notched case-hardened wrought steel, σ_FE = Y_ST·σ_Flim = 2 × 500 MPa (ISO 6336-5, quality
     MQ).  The root stress below already carries the fillet's stress concentration, like ISO's σ_F,
     so it is compared with the un-notched limit.  a_EH = 9.1 µm with these values.
   * C log-normal, median ``paris_c_median`` = 5e-12 (m/cycle)/(MPa·√m)^m, log-std
     ``paris_c_log_std`` = 0.3 (assumed scatter).  Barsom & Rolfe give C = 6.9e-12, m = 3.0 for
     ferrite–pearlite steels and C = 1.35e-10, m = 2.25 for martensitic steels in the same units;
     gear-steel models (e.g. Glodež et al. 2002) use values of the order of 1e-12…1e-11 with m ≈ 3.
     The median was chosen inside that range, not fitted to a particular steel.
   * m = ``paris_m`` = 3.0, the same for every pinion: C and m of one steel are strongly correlated
     (the rate at a reference ΔK scatters far less than C or m alone), so the scatter of the rate
     is carried by C only.
   * Geometry factor F(α): single-edge-cracked strip in pure bending, Tada's closed form (Tada,
     Paris & Irwin, The Stress Analysis of Cracks Handbook, 3rd ed. 2000, p. 2.13; quoted e.g. by
     Dowling, Mechanical Behavior of Materials, Fig. 8.13; "better than 0.5 % for any α"):

         F(α) = sqrt(tan(πα/2)/(πα/2)) · [0.923 + 0.199·(1 − sin(πα/2))⁴] / cos(πα/2),

     with the relative depth α = a·sin αc / (2·hc): the part of the root section (thickness 2·hc)
     the crack projected perpendicular to the tooth centre line cuts.  α ≤ 0.5 inside the model's
     limit (q0·sin αc < hc).  The inclined crack is treated as mode I through the whole face width
     (mode-II share and the crack-front shape neglected: documented simplifications).
   * Root stress σ_root: Lewis (1892), σ = K_f·F_t/(b·m_n·Y_L), with F_t = T_g / r_pitch,g the
     tangential force at the pitch circle (the load torque acts on the driven gear), b the face
     width, m_n the module, Y_L the Lewis form factor of the pinion (20° full-depth teeth,
     interpolated in the tooth number from Shigley's Mechanical Engineering Design, 10th ed.,
     Table 14-2; 0.3415 for 25 teeth), and K_f the fillet stress-concentration factor
     (``stress_concentration`` = 1.5; Dolan & Broghamer 1942 give 1.4–1.7 for 20° teeth).
     Set A: 3.66 MPa per N m of load torque.
   * Load cycles: one per pinion revolution (the cracked tooth meshes once per revolution):
     N = 60·rpm_p·hours.
4. **Failure** (tooth breakage) when the depth reaches ``critical_depth`` (m) or when
   K_max = F(α)·σ·sqrt(π·a) ≥ K_IC (``fracture_toughness`` = 60 MPa·√m, an assumed value in the range
   commonly quoted for the core of case-carburised gear steels, roughly 50–100 MPa·√m).  The
   critical depth must lie below the mesh-stiffness model's limit hc/sin αc (``ValueError``
   otherwise); the default, 2.6 mm, is 90 % of that limit for set A (hc from the trochoid root beam),
   so that the crack reaches the depths where the monitored features show it
   at 10 dB (``python experiments/degradation_life.py`` gives the warning time left) before it breaks
   the tooth.

How much of the life the threshold removes at the default loads, and why the environment's loads
are what they are: ``python experiments/degradation_life.py`` (docs/policies/life.md).

Integration
-----------
Separating the variables, dN = da / (C·f_σ(a)) with f_σ(a) = [ΔK_eff^m − ΔK_th^m]₊ at root stress σ.
For every stress of the environment a :class:`GrowthTable` holds G_σ(a) = ∫_{a_fail}^{a} da'/f_σ(a')
(≤ 0; trapezoid rule) on ``n_grid`` (1000) depths between the arrest depth a_th(σ) (f_σ(a_th) = 0) and the
failure depth, spaced geometrically in a − a_th so that the logarithmic singularity of 1/f_σ at
a_th is resolved.  A step of N cycles at stress σ is G(a_new) = G(a) + C·N, inverted by linear
interpolation; failure when G reaches 0.  This is exact for a stress that is constant within a
step (the operating point changes only between steps) and costs two ``numpy.interp`` calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..crack import DEFAULT_ANGLE, SCENARIOS, along
from ._kernels import table_advance

#: Lewis form factor Y_L (20° full depth, load at the tip) against the tooth number (Shigley Table 14-2).
LEWIS_TEETH = (12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 24, 26, 28, 30, 34, 38, 43, 50, 60, 75, 100,
               150, 300, 400)
LEWIS_Y = (0.245, 0.261, 0.277, 0.290, 0.296, 0.303, 0.309, 0.314, 0.322, 0.328, 0.331, 0.337, 0.346,
           0.353, 0.359, 0.371, 0.384, 0.397, 0.409, 0.422, 0.435, 0.447, 0.460, 0.472, 0.480)
#: Offset of the first grid depth above the arrest depth, relative to the span of the table.
_ARREST_OFFSET = 1e-7


def lewis_form_factor(n_teeth: int) -> float:
    """Lewis form factor Y_L of a 20° full-depth tooth (−).

    Linear in the tooth number between the entries of Shigley Table 14-2 (12 ≤ n_teeth ≤ 400).
    """
    n = v.integer("n_teeth", n_teeth, lo=LEWIS_TEETH[0], hi=LEWIS_TEETH[-1])
    return float(np.interp(n, LEWIS_TEETH, LEWIS_Y))


def geometry_factor(alpha):
    """F(α) of an edge crack in a strip under pure bending, Tada's closed form (see module doc).

    ``alpha`` = relative depth a/b in [0, 1) (scalar or array); F(0) = 1.122 (the limit α → 0).
    """
    a = np.asarray(alpha, dtype=float)
    if np.any(~np.isfinite(a)) or np.any(a < 0.0) or np.any(a >= 1.0):
        raise ValueError(f"alpha = {alpha!r} is outside the allowed range [0, 1)")
    x = 0.5 * np.pi * a
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(x > 0.0, np.tan(x) / np.where(x > 0.0, x, 1.0), 1.0)
    f = np.sqrt(ratio) * (0.923 + 0.199 * (1.0 - np.sin(x)) ** 4) / np.cos(x)
    return float(f) if f.ndim == 0 else f


def root_stress(system, load_torque: float | None = None, stress_concentration: float = 1.5) -> float:
    """Tooth-root bending stress of the pinion (MPa) by Lewis' formula (see module doc).

    ``load_torque`` (N m) on the driven gear; None → ``system.load_torque``.
    """
    t = system.load_torque if load_torque is None else v.non_negative("load_torque", load_torque)
    kf = v.real("stress_concentration", stress_concentration, lo=1.0)
    p = system.pinion
    ft = t / system.gear.pitch_radius
    return kf * ft / (p.face_width * p.module * lewis_form_factor(p.n_teeth)) / 1e6


def crack_model_limit(system, angle: float = DEFAULT_ANGLE) -> tuple[float, float]:
    """(hc, hc/sin αc) in m: crack-initiation half thickness and largest depth of the model.

    hc is the crack-initiation half thickness of the pinion, hc/sin αc the largest depth the
    mesh-stiffness model allows (the crack tip may not cross the tooth centre line).
    """
    from ..stiffness.tooth import ToothBeam

    hc = ToothBeam.of(system.pinion, system.root_model).h_fix
    return hc, hc / math.sin(angle)


@dataclass(frozen=True)
class EpisodeMaterial:
    """The random draws of one pinion's life: C ((m/cycle)/(MPa √m)^m), a_i (m), T_init (h)."""

    paris_c: float
    initial_depth: float
    initiation_hours: float


@dataclass(frozen=True)
class GrowthTable:
    """Growth integral of one root stress (see module doc "Integration").

    ``depths`` (m, increasing) and ``g`` (cycles × C, increasing to 0 at ``failure_depth``);
    ``arrest_depth`` (m): depths at or below it do not grow at this stress (0 without threshold);
    ``grows``: False when the arrest depth is beyond the failure depth (nothing grows at all).
    """

    stress: float
    depths: np.ndarray
    g: np.ndarray
    arrest_depth: float
    failure_depth: float
    grows: bool

    def advance(self, depth: float, c_cycles: float) -> tuple[float, float]:
        """New depth after C·N = ``c_cycles``, and the share of ``c_cycles`` used up to failure.

        The share is 1.0 when the crack survives the step; < 1 when it breaks: the new depth is then
        the failure depth.
        """
        # the kernel of the batched episodes too: the same numbers
        return table_advance(self.depths, self.g, self.depths.size, self.arrest_depth, self.failure_depth,
                             self.grows, float(depth), float(c_cycles))

    def advance_many(self, depths: np.ndarray, c_cycles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`advance`: (new depths, failed mask) for arrays of depths and C·N."""
        depths = np.asarray(depths, dtype=float)
        failed = depths >= self.failure_depth
        if not self.grows:
            return np.where(failed, self.failure_depth, depths), failed
        d, g = self.depths, self.g
        live = (depths > self.arrest_depth) & ~failed
        g_now = np.interp(np.maximum(depths, d[0]), d, g)
        g_new = g_now + c_cycles
        broke = live & (g_new >= 0.0)
        new = np.where(live, np.interp(np.minimum(g_new, 0.0), g, d), depths)
        failed = failed | broke
        return np.where(failed, self.failure_depth, new), failed


@dataclass(frozen=True)
class CrackGrowth:
    """Crack initiation and threshold-aware Paris growth of the pinion tooth.

    See the module doc for every constant and its source.

    Parameters
    ----------
    root_half_thickness : float
        hc, crack-initiation half thickness of the tooth (m).
    critical_depth : float
        Depth at which the tooth breaks (m), in (initial_depth_median, hc/sin αc).
    angle : float
        Crack angle αc (rad).
    fracture_toughness : float
        K_IC (MPa √m), > 0.
    paris_c_median, paris_c_log_std : float
        Median ((m/cycle)/(MPa √m)^m) and log-standard deviation (−) of C.
    paris_m : float
        Paris exponent m (−), in [1, 8].
    threshold_sif_range : float
        Long-crack threshold ΔK_th (MPa √m), ≥ 0 (0: no threshold, plain Paris growth).
    fatigue_limit_range : float
        Endurance limit Δσ_e (MPa) of El Haddad's intrinsic crack length, > 0.
    initial_depth_median, initial_depth_log_std : float
        Median (m) and log-standard deviation (−) of the initial flaw depth.
    initiation_scale_hours, initiation_shape : float
        Weibull scale λ (operating hours, 0 = no initiation phase) and shape k (−).
    scenario : str
        Propagation scenario of :func:`gearbench.crack.along` (the growing "depth").
    face_width : float
        Face width for the scenario's crack (m).
    n_grid : int
        Points of the depth grid of each growth table.
    """

    root_half_thickness: float
    critical_depth: float = 2.6e-3
    angle: float = DEFAULT_ANGLE
    fracture_toughness: float = 60.0
    paris_c_median: float = 5.0e-12
    paris_c_log_std: float = 0.3
    paris_m: float = 3.0
    threshold_sif_range: float = 6.0
    fatigue_limit_range: float = 1000.0
    initial_depth_median: float = 50e-6
    initial_depth_log_std: float = 0.4
    initiation_scale_hours: float = 300.0
    initiation_shape: float = 2.0
    scenario: str = "depth_and_length"
    face_width: float = 20e-3
    n_grid: int = 1000

    def __post_init__(self):
        hc = v.positive("root_half_thickness", self.root_half_thickness)
        v.real("angle", self.angle, lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True)
        limit = hc / math.sin(self.angle)
        v.positive("initial_depth_median", self.initial_depth_median)
        v.real("critical_depth", self.critical_depth, lo=self.initial_depth_median, hi=limit, lo_open=True,
               hi_open=True)
        v.positive("fracture_toughness", self.fracture_toughness)
        v.positive("paris_c_median", self.paris_c_median)
        v.real("paris_m", self.paris_m, lo=1.0, hi=8.0)
        v.non_negative("threshold_sif_range", self.threshold_sif_range)
        v.positive("fatigue_limit_range", self.fatigue_limit_range)
        for f in ("paris_c_log_std", "initial_depth_log_std", "initiation_scale_hours"):
            v.non_negative(f, getattr(self, f))
        v.real("paris_c_log_std", self.paris_c_log_std, lo=0.0, hi=2.0)
        v.real("initial_depth_log_std", self.initial_depth_log_std, lo=0.0, hi=2.0)
        v.positive("initiation_shape", self.initiation_shape)
        v.choice("scenario", self.scenario, set(SCENARIOS))
        v.positive("face_width", self.face_width)
        v.integer("n_grid", self.n_grid, lo=20, hi=100_000)

    @classmethod
    def for_system(cls, system, **params) -> CrackGrowth:
        """The growth model of the pinion of ``system`` (hc and face width from its geometry)."""
        angle = params.get("angle", DEFAULT_ANGLE)
        hc, _ = crack_model_limit(system, angle)
        return cls(root_half_thickness=hc, face_width=system.pinion.face_width, **params)

    # ------------------------------------------------------------------ geometry and K
    @property
    def depth_limit(self) -> float:
        """The model's largest depth hc / sin αc (m)."""
        return self.root_half_thickness / math.sin(self.angle)

    @property
    def a_min(self) -> float:
        """Smallest depth of the growth grid (m): well below any initial flaw drawn."""
        return self.initial_depth_median * math.exp(-6.0 * max(self.initial_depth_log_std, 0.05))

    @property
    def intrinsic_crack_length(self) -> float:
        """El Haddad's a_EH = (1/π)·(ΔK_th/(F(0)·Δσ_e))² (m); 0 without threshold."""
        return (self.threshold_sif_range / (geometry_factor(0.0) * self.fatigue_limit_range)) ** 2 / math.pi

    def relative_depth(self, a):
        """α = a·sin αc / (2 hc) (−) of depth(s) a (m)."""
        return np.asarray(a, dtype=float) * math.sin(self.angle) / (2.0 * self.root_half_thickness)

    def k_per_stress(self, a):
        """K_max / σ = F(α)·sqrt(π a) (√m) at depth(s) a (m): the long-crack stress intensity."""
        a = np.asarray(a, dtype=float)
        return geometry_factor(self.relative_depth(a)) * np.sqrt(math.pi * a)

    def effective_k_per_stress(self, a):
        """ΔK_eff / Δσ = F(α)·sqrt(π (a + a_EH)) (√m) at depth(s) a (m)."""
        a = np.asarray(a, dtype=float)
        return geometry_factor(self.relative_depth(a)) * np.sqrt(math.pi * (a + self.intrinsic_crack_length))

    def rate_per_c(self, a, stress: float):
        """da/dN / C = [ΔK_eff^m − ΔK_th^m]₊ ((MPa √m)^m) at depth(s) a (m) and root stress (MPa)."""
        k = self.effective_k_per_stress(a) * stress
        return np.maximum(k ** self.paris_m - self.threshold_sif_range ** self.paris_m, 0.0)

    def arrest_depth(self, stress: float) -> float:
        """Depth a_th (m) below which a crack does not grow at root stress ``stress`` (MPa).

        ΔK_eff = ΔK_th (0 when every depth grows, ``inf`` when none below the model's limit does).
        """
        if self.threshold_sif_range == 0.0:
            return 0.0
        if stress <= 0.0:
            return math.inf
        target = self.threshold_sif_range / stress
        hi = self.depth_limit * (1 - 1e-9)
        if self.effective_k_per_stress(0.0) >= target:
            return 0.0
        if self.effective_k_per_stress(hi) < target:
            return math.inf
        lo = 0.0  # ΔK_eff increases with depth (see tests): bisection
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.effective_k_per_stress(mid) < target:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-15:
                break
        return hi

    def failure_depth(self, stress: float) -> float:
        """Depth (m) at which the tooth breaks at root stress ``stress`` (MPa).

        The smaller of the critical depth and the depth where K_max = K_IC.
        """
        if stress <= 0:
            return self.critical_depth
        a = np.geomspace(self.a_min, self.critical_depth, self.n_grid)
        kps = self.k_per_stress(a)
        target = self.fracture_toughness / stress
        if kps[-1] < target:
            return self.critical_depth
        return float(np.interp(target, kps, a))

    # ------------------------------------------------------------------ tables and draws
    def table(self, stress: float) -> GrowthTable:
        """The :class:`GrowthTable` of root stress ``stress`` (MPa)."""
        stress = v.non_negative("stress", stress)
        a_fail = self.failure_depth(stress)
        a_th = self.arrest_depth(stress)
        if a_th >= a_fail or stress == 0.0:
            d = np.array([0.0, a_fail])
            return GrowthTable(stress, d, np.array([-np.inf, 0.0]), min(a_th, a_fail), a_fail, False)
        if a_th < self.a_min:
            d = np.geomspace(self.a_min, a_fail, self.n_grid)
        else:
            span = a_fail - a_th
            d = a_th + np.geomspace(_ARREST_OFFSET * span, span, self.n_grid)
        integrand = 1.0 / self.rate_per_c(d, stress)
        seg = 0.5 * (integrand[1:] + integrand[:-1]) * np.diff(d)
        g = -np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
        return GrowthTable(stress, d, g, a_th, a_fail, True)

    def sample(self, rng: np.random.Generator) -> EpisodeMaterial:
        """Draw C, a_i and the initiation time of one pinion from ``rng``."""
        c = self.paris_c_median * math.exp(self.paris_c_log_std * rng.standard_normal())
        a0 = self.initial_depth_median * math.exp(self.initial_depth_log_std * rng.standard_normal())
        a0 = min(max(a0, self.a_min), 0.5 * self.critical_depth)  # draws beyond ±6σ (never in practice)
        t = (self.initiation_scale_hours * rng.weibull(self.initiation_shape)
             if self.initiation_scale_hours > 0 else 0.0)
        return EpisodeMaterial(c, a0, float(t))

    def crack(self, depth: float):
        """The :class:`gearbench.crack.Crack` of the scenario at ``depth`` (m)."""
        return along(self.scenario, float(depth), face_width=self.face_width, angle=self.angle,
                     max_depth=self.critical_depth)

    def cycles_to_failure(self, material: EpisodeMaterial, stress: float) -> float:
        """Load cycles from a_i to failure at a constant root stress (MPa); ``inf`` for an arrested crack."""
        t = self.table(stress)
        a = material.initial_depth
        if a >= t.failure_depth:
            return 0.0
        if not t.grows or a <= t.arrest_depth:
            return math.inf
        g = float(np.interp(a, t.depths, t.g)) if a > t.depths[0] else float(t.g[0])
        return -g / material.paris_c


class CrackState:
    """Mutable crack of one pinion: advance it step by step (fast scalar code for the environment).

    ``tables`` maps a root stress (MPa) to its :class:`GrowthTable` (built on demand and shared
    between the pinions of one environment).
    """

    __slots__ = ("age_hours", "depth", "material", "model", "tables")

    def __init__(self, model: CrackGrowth, material: EpisodeMaterial, tables: dict | None = None):
        self.model = model
        self.material = material
        self.depth = 0.0          # current depth q0 (m); 0 before initiation
        self.age_hours = 0.0      # operating hours of this pinion
        self.tables = {} if tables is None else tables

    def table(self, stress: float) -> GrowthTable:
        """The growth table at root stress ``stress`` (MPa), built on first use and shared."""
        t = self.tables.get(stress)
        if t is None:
            t = self.tables[stress] = self.model.table(stress)
        return t

    def advance(self, hours: float, cycles_per_hour: float, stress: float) -> tuple[bool, float]:
        """Run ``hours`` at ``cycles_per_hour`` and root stress ``stress`` (MPa).

        Returns (failed, hours run): on failure the hours up to the breakage.
        """
        t_init = self.material.initiation_hours
        run = 0.0
        if self.depth == 0.0:
            if self.age_hours + hours <= t_init:
                self.age_hours += hours
                return False, hours
            run = max(t_init - self.age_hours, 0.0)
            self.depth = self.material.initial_depth
        remaining = hours - run
        c_cycles = self.material.paris_c * cycles_per_hour * remaining
        self.depth, used = self.table(stress).advance(self.depth, c_cycles)
        if used < 1.0:
            dt = used * remaining
            self.age_hours += run + dt
            return True, run + dt
        self.age_hours += hours
        return False, hours
