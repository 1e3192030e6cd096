"""Parameter sets A and B of the seed as named, documented presets.

``get("A")`` returns the gear system of Papers I, II, III, V and VI (Chaari et al. 2009 / Chen &
Shao 2011: 25/30 teeth, module 2 mm); ``get("B")`` the LTU test rig of Paper IV (36/90 teeth,
module 1.5 mm).  Every value the seed gives is used as given (converted to SI); every value it
does not give is chosen **here, in one place**, with its reason:

Chosen for both sets (the potential-energy modelling choices, settled against our finite-element
reference ``gearbench.fem``, not against the seed; ``experiments/fem_validation.py`` prints the
comparison of every variant, ``docs/fem/validation.md``):

* ``bore_radius`` — the seed gives none (its masses and inertias are those of solid discs of the
  pitch radius, which Sainsot's fillet formula cannot take).  Each bore is the shaft that carries
  the gear's static torque at a torsional shear stress of 40 MPa, d = (16·T/(π·τ))^(1/3)
  (:func:`shaft_diameter`), rounded up to the next metric bearing bore (5 mm steps): set A 50 / 60 N m
  → 18.5 / 19.7 mm → 20 mm shafts, r_int = 10 mm for both; set B 50 / 125 N m → 18.5 / 25.2 mm →
  20 / 30 mm, r_int = 10 / 15 mm.  The FEM fixes the same bore.
* ``root_model = "trochoid"`` — the tooth beam is the rack-generated tooth (ISO 53 profile A,
  cutter tip radius 0.38 modules): involute above the form circle, the trochoid fillet below, fixed on the
  root circle where the fillets meet it.  ``"parallel"`` (lines parallel to the centre line below
  the base circle) and ``"base"`` (fixed at the base circle) remain for study.
* ``fillet_angle = "root"`` and ``fillet_distance = "contact"`` — Sainsot's θf is the half angle
  of the tooth root on the root circle (from the generated fillet) and u_f is measured from the
  root circle to the contact point's projection on the centre line.
* ``crack_start = "iso30"`` — the crack starts on the loaded fillet at the point whose tangent makes 30°
  with the tooth centre line (the critical section of ISO 6336-3:2019 for external gears); the PEM, the
  FEM table and the dataset labels share that geometry (:func:`gearbench.crack.crack_path`).

With these, the healthy single-pair stiffness is within 5 % of the FEM (plane strain, whole gear,
bore fixed) at every contact point for both sets, and among the variants it is the closest.  It is
partly a compensation: the PEM's Hertz term 4(1 − ν²)/(πEW) is about a quarter of the local contact
deformation the FEM finds between the flank and the tooth centre line, while its tooth + foundation
terms are softer than the FEM's.  The crack-induced change is not within 3 percentage points of the
FEM at every depth for any variant: the PEM has no crack closure (the crack faces touch when the
contact is low on the flank), no local flexibility of the material between the contact and the
crack, and its thinning of the cracked side is a geometric rule (see the README).  Against the
seed's own numbers these choices give a healthy Km about 20 % above its 1.99–2.02 / 3.55–3.68e8
N/m (``experiments/stiffness_validation.py``, a held-out check).

Set A, chosen:
* Motor / load inertias for the 8- and 12-DOF models and shaft stiffness: the seed uses set A only
  with the 6-DOF model; for completeness we give set A the set-B shaft (kt = 1e4 N m/rad,
  ct = 10 N m s/rad) and motor/load inertias equal to the disc inertias.

Set B, chosen:
* Disc inertias — not given: solid discs of the pitch radius, I = ½·m·r² with the seed's masses.
* Diametral inertias (12 DOF): thin solid discs, Id = I/2 (Id = m r²/4, the face width being
  small against the radius).
* Motor and load inertias Im, Ib: not given; 1e-3 and 5e-3 kg m² (a small servo motor and a
  brake-side disc; Paper I notes they are small).  Exposed as parameters.

Mesh damping: set A uses the constant Cm = 67 N s/m of the seed; set B ``mesh_damping_ratio``
ξ with Cm = 2ξ·sqrt(Km·mp·mg/(mp+mg)) (Paper IV).  ξ = 0.0643 was chosen so that the seed's
1147 N s/m with two pairs in contact was matched at the seed's mean double-zone Km.  With the
current Km the same ξ gives about 1090 / 810 N s/m for two / one pairs (seed 1147 / 869); the
ratio of the seed's two values, which fixes Km(double)/Km(single) if they are one ξ, is matched
within 2 % (tests/test_dynamics.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from . import _validate as v
from .geometry import Gear, GearPair


@dataclass(frozen=True)
class Material:
    """Linear elastic material: E (Pa), Poisson ratio ν (−), density ρ (kg/m³)."""

    youngs_modulus: float = 2.0e11
    poisson_ratio: float = 0.3
    density: float = 7850.0

    def __post_init__(self):
        v.positive("youngs_modulus", self.youngs_modulus)
        v.real("poisson_ratio", self.poisson_ratio, lo=0.0, hi=0.5, hi_open=True)
        v.positive("density", self.density)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2(1 + ν)) (Pa)."""
        return self.youngs_modulus / (2 * (1 + self.poisson_ratio))


#: allowed pinion speed (rad/s), about 9.5 … 95 000 rpm: below it a simulation of a few revolutions
#: has absurdly many samples, above it the lumped model (and the mesh-frequency sampling) stop making sense
SPEED_RANGE = (1.0, 1.0e4)

#: static allowable Hertzian contact stress of case-hardened steel (Pa): ISO 6336-5 σ_Hlim = 1500 MPa
#: (quality MQ) times the life factor Z_NT = 1.6 of ISO 6336-2 at static load (≤ 1e5 cycles)
CONTACT_STRESS_MAX = 1.6 * 1500e6


def hertz_torque_limit(pair: GearPair, material: Material, sigma_h: float = CONTACT_STRESS_MAX) -> float:
    """Torque on the driven gear (N m) at which the nominal Hertzian contact stress reaches ``sigma_h``.

    ISO 6336-2 for a spur pair without profile shift, Z_ε = 1 and unit load factors:
    σ_H = Z_H Z_E sqrt(F_t (u + 1) / (d_1 b u)), with Z_H = sqrt(2 / (cos α sin α)),
    Z_E = sqrt(1 / (π · 2 (1 − ν²) / E)) (both members of ``material``), F_t = T_g / r_2.
    Set A: 433 N m, set B: 1033 N m (7 and 8 times the presets' loads).
    """
    a = pair.pinion.pressure_angle
    z_h = math.sqrt(2.0 / (math.cos(a) * math.sin(a)))
    z_e = math.sqrt(1.0 / (math.pi * 2.0 * (1.0 - material.poisson_ratio ** 2) / material.youngs_modulus))
    u = pair.gear.n_teeth / pair.pinion.n_teeth
    f_t = (sigma_h / (z_h * z_e)) ** 2 * 2.0 * pair.pinion.pitch_radius * pair.pinion.face_width * u / (u + 1.0)
    return f_t * pair.gear.pitch_radius


def check_load_torque(name: str, value, pair: GearPair, material: Material) -> float:
    """``value`` (N m, on the driven gear) if finite, >= 0 and under :func:`hertz_torque_limit`, else ``ValueError``."""
    t = v.non_negative(name, value)
    limit = hertz_torque_limit(pair, material)
    if t > limit:
        raise ValueError(f"{name} = {t:g} N m is above {limit:.0f} N m, the torque at which the Hertzian contact "
                         f"stress of this gear pair reaches {CONTACT_STRESS_MAX / 1e6:.0f} MPa (ISO 6336 static "
                         "limit of case-hardened steel); give a load the gears can carry")
    return t


#: yield strength of a through-hardened gear steel (Pa), e.g. 42CrMo4 quenched and tempered (EN 10083-3:
#: R_e >= 900 MPa at up to 16 mm); with the density it bounds the rim speed
YIELD_STRENGTH = 900e6


def rim_speed_limit(material: Material, yield_strength: float = YIELD_STRENGTH) -> float:
    """Tip speed (m/s) at which a thin rotating ring of ``material`` yields: hoop stress ρ v² = R_e.

    v = sqrt(R_e / ρ): 339 m/s for steel (900 MPa, 7850 kg/m³).  A solid disc is stressed less
    ((3 + ν)/8 ρ v² at its centre), so this is an upper bound on any rim of the material.
    """
    return math.sqrt(yield_strength / material.density)


def check_speed(name: str, speed_p: float, pair: GearPair, material: Material) -> float:
    """Pinion speed (rad/s) whose tip speed (the pinion's, the faster) is under :func:`rim_speed_limit`."""
    tip = speed_p * pair.pinion.tip_radius  # the gear's tip runs at (r2 + m)·z1/z2·ω < (r1 + m)·ω
    limit = rim_speed_limit(material)
    if tip > limit:
        raise ValueError(f"{name} = {speed_p:g} rad/s gives a tip speed of {tip:.0f} m/s, above {limit:.0f} m/s, the "
                         f"speed at which a steel rim yields (hoop stress rho v^2 = {YIELD_STRENGTH / 1e6:.0f} MPa); "
                         "give a lower speed")
    return speed_p


def check_loads(name: str, loads, system, peak_factor: float = 1.0) -> tuple:
    """A non-empty tuple of load torques (N m), each > 0 and, times ``peak_factor``, within the Hertz limit."""
    if isinstance(loads, (str, bytes)) or not hasattr(loads, "__iter__"):
        raise TypeError(f"{name} = {loads!r} must be a sequence of load torques (N m)")
    out = []
    for t in loads:
        t = v.non_negative(name, t)
        if t == 0.0:
            raise ValueError(f"{name}: a load of 0 N m leaves the teeth unloaded (no mesh force, no crack "
                             "growth, no signal); give torques > 0 N m")
        check_load_torque(f"{name} ({t:g} N m) x peak factor {peak_factor:g}" if peak_factor != 1.0 else name,
                          t * peak_factor, system.pair, system.material)
        out.append(t)
    if not out:
        raise ValueError(f"{name} = () must hold at least one load torque")
    return tuple(out)


@dataclass(frozen=True)
class GearSystem:
    """Geometry, material and every dynamic parameter of a one-stage spur-gear transmission (SI).

    Parameters (p: pinion, g: gear)
    ----------
    pair : GearPair
    material : Material
    mass_p, mass_g : float
        Disc masses (kg).
    inertia_p, inertia_g : float
        Polar mass moments of inertia (kg m²).
    bearing_stiffness_p, bearing_stiffness_g : float
        Radial bearing stiffness in x and y (N/m).
    bearing_damping_p, bearing_damping_g : float
        Radial bearing damping in x and y (N s/m).
    mesh_damping : float or None
        Constant mesh damping Cm (N s/m); None → proportional, Cm = 2ξ·sqrt(Km·me).
    mesh_damping_ratio : float
        ξ for the proportional mesh damping (−).
    friction_coef : float
        Tooth friction coefficient μ (−).
    speed_p : float
        Pinion speed (rad/s), in ``SPEED_RANGE``.
    load_torque : float
        Torque on the driven member Tg (N m); the driving torque is Tg·rb1/rb2 (static balance).
    shaft_stiffness, shaft_damping : float
        Torsional stiffness (N m/rad) and damping (N m s/rad) of the motor and load shafts.
    inertia_m, inertia_b : float
        Motor and load (brake) inertias (kg m²).
    diametral_inertia_p, diametral_inertia_g : float
        Diametral (tilt) inertias Id (kg m²) for the 12-DOF model.
    support_a, support_b : float
        Distances of the disc from the two supports (m) for the 12-DOF model.
    crack_reference_thickness : float
        Tooth thickness at the crack initiation point that defines the crack level (m).
    root_model : {"parallel", "base", "trochoid"}
        How the tooth below its involute is modelled (see :mod:`gearbench.stiffness.tooth`).
    crack_start : {"iso30", "base", "root"} or float
        Where the crack starts on the loaded fillet (:func:`gearbench.crack.crack_mouth`): the ISO 6336-3
        30° tangent point, the base circle, the root circle, or the fillet point of that tangent angle (rad).
        One rule for the PEM, the FEM and the labels.
    fillet_angle : {"base", "root"}
        θf of Sainsot's fillet-foundation formula (:func:`gearbench.stiffness.fillet.fillet_angle`).
    fillet_distance : {"crossing", "contact"}
        u_f of Sainsot's formula (:func:`gearbench.stiffness.fillet.fillet_compliance`).
    name : str
    """

    pair: GearPair
    material: Material
    mass_p: float
    mass_g: float
    inertia_p: float
    inertia_g: float
    bearing_stiffness_p: float
    bearing_stiffness_g: float
    bearing_damping_p: float
    bearing_damping_g: float
    mesh_damping: float | None
    mesh_damping_ratio: float
    friction_coef: float
    speed_p: float
    load_torque: float
    shaft_stiffness: float
    shaft_damping: float
    inertia_m: float
    inertia_b: float
    diametral_inertia_p: float
    diametral_inertia_g: float
    support_a: float
    support_b: float
    crack_reference_thickness: float
    root_model: str = "parallel"
    crack_start: str | float = "iso30"
    fillet_angle: str = "base"
    fillet_distance: str = "crossing"
    name: str = "custom"
    notes: dict = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self):
        if not isinstance(self.pair, GearPair):
            raise TypeError(f"pair must be a GearPair, got {type(self.pair).__name__} {self.pair!r}")
        if not isinstance(self.material, Material):
            raise TypeError(f"material must be a Material, got {type(self.material).__name__} {self.material!r}")
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a string, got {type(self.name).__name__} {self.name!r}")
        if not isinstance(self.notes, dict):
            raise TypeError(f"notes must be a dict, got {type(self.notes).__name__}")
        v.real("speed_p", self.speed_p, lo=SPEED_RANGE[0], hi=SPEED_RANGE[1])
        for f in ("mass_p", "mass_g", "inertia_p", "inertia_g", "bearing_stiffness_p",
                  "bearing_stiffness_g", "speed_p", "shaft_stiffness", "inertia_m", "inertia_b",
                  "diametral_inertia_p", "diametral_inertia_g", "support_a", "support_b",
                  "crack_reference_thickness"):
            v.positive(f, getattr(self, f))
        for f in ("bearing_damping_p", "bearing_damping_g", "shaft_damping"):
            v.non_negative(f, getattr(self, f))
        check_load_torque("load_torque", self.load_torque, self.pair, self.material)
        check_speed("speed_p", self.speed_p, self.pair, self.material)
        if self.mesh_damping is not None:
            v.non_negative("mesh_damping", self.mesh_damping)
        v.real("mesh_damping_ratio", self.mesh_damping_ratio, lo=0.0, hi=1.0)
        v.real("friction_coef", self.friction_coef, lo=0.0, hi=0.5)
        v.choice("root_model", self.root_model, {"parallel", "base", "trochoid"})
        from .crack import start_rule

        start_rule(self.crack_start)
        v.choice("fillet_angle", self.fillet_angle, {"base", "root"})
        v.choice("fillet_distance", self.fillet_distance, {"crossing", "contact"})

    @property
    def pinion(self) -> Gear:
        """The pinion (driving gear) of the pair."""
        return self.pair.pinion

    @property
    def gear(self) -> Gear:
        """The driven gear of the pair."""
        return self.pair.gear

    @property
    def speed_g(self) -> float:
        """Gear speed (rad/s)."""
        return self.speed_p * self.pinion.n_teeth / self.gear.n_teeth

    @property
    def driving_torque(self) -> float:
        """Torque on the driving member balancing ``load_torque`` statically (N m)."""
        return self.load_torque * self.pinion.base_radius / self.gear.base_radius

    @property
    def mesh_frequency(self) -> float:
        """Gear mesh frequency N1·f_pinion (Hz)."""
        return self.pinion.n_teeth * self.speed_p / (2 * math.pi)

    @property
    def pinion_frequency(self) -> float:
        """Pinion shaft frequency (Hz)."""
        return self.speed_p / (2 * math.pi)

    @property
    def equivalent_mass(self) -> float:
        """Equivalent mass me = mp·mg/(mp + mg) (kg)."""
        return self.mass_p * self.mass_g / (self.mass_p + self.mass_g)

    def with_(self, **changes) -> GearSystem:
        """A copy with some parameters changed (validated again)."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise TypeError(f"GearSystem has no parameter(s) {unknown}; parameters: {sorted(names)}")
        return replace(self, **changes)


#: Bore radii (m): shafts sized for the static torque at a torsional shear stress of 40 MPa,
#: d = (16·T/(π·τ))^(1/3), rounded up to a standard diameter (see the module doc).
BORE_A = 10e-3
BORE_B = (10e-3, 15e-3)
#: Potential-energy modelling choices closest to the FEM reference (see the module doc).
PEM_CHOICES = {"root_model": "trochoid", "crack_start": "iso30", "fillet_angle": "root", "fillet_distance": "contact"}


def shaft_diameter(torque: float, shear_stress: float = 40e6) -> float:
    """Diameter d = (16·T/(π·τ))^(1/3) (m) of a solid shaft of torsional shear stress τ (Pa) under T (N m)."""
    return (16 * torque / (math.pi * shear_stress)) ** (1 / 3)


def _set_a() -> GearSystem:
    mm = 1e-3
    deg = math.pi / 180
    common = {"module": 2 * mm, "pressure_angle": 20 * deg, "face_width": 20 * mm, "bore_radius": BORE_A}
    pair = GearPair(Gear(n_teeth=25, **common), Gear(n_teeth=30, **common), driver="pinion")
    inertia_p, inertia_g = 0.96e-4, 2.0e-4
    return GearSystem(
        pair=pair, material=Material(2.0e11, 0.3, 7850.0),
        mass_p=0.3083, mass_g=0.4439, inertia_p=inertia_p, inertia_g=inertia_g,
        bearing_stiffness_p=6.56e8, bearing_stiffness_g=6.56e8,
        bearing_damping_p=1.8e3, bearing_damping_g=1.8e3,
        mesh_damping=67.0, mesh_damping_ratio=0.0,
        friction_coef=0.06, speed_p=2400 * 2 * math.pi / 60, load_torque=60.0,
        shaft_stiffness=1.0e4, shaft_damping=10.0,
        inertia_m=inertia_p, inertia_b=inertia_g,
        diametral_inertia_p=inertia_p / 2, diametral_inertia_g=inertia_g / 2,
        support_a=0.05, support_b=0.05,
        crack_reference_thickness=3.72 * mm, name="A", **PEM_CHOICES,
        notes={"source": "Paper II Tables 2, 5; Paper III Tables 2, 5 (Chaari 2009, Chen & Shao 2011)",
               "chosen": "bore_radius 10 mm (shaft for the torque), PEM choices closest to our FEM, "
                         "shaft and motor/load values"},
    )


def _set_b() -> GearSystem:
    mm = 1e-3
    deg = math.pi / 180
    common = {"module": 1.5 * mm, "pressure_angle": 20 * deg, "face_width": 15 * mm}
    pair = GearPair(Gear(n_teeth=36, bore_radius=BORE_B[0], **common),
                    Gear(n_teeth=90, bore_radius=BORE_B[1], **common), driver="pinion")
    mass_p, mass_g = 0.289, 1.789
    inertia_p = 0.5 * mass_p * pair.pinion.pitch_radius ** 2
    inertia_g = 0.5 * mass_g * pair.gear.pitch_radius ** 2
    return GearSystem(
        pair=pair, material=Material(2.0e11, 0.3, 7850.0),
        mass_p=mass_p, mass_g=mass_g, inertia_p=inertia_p, inertia_g=inertia_g,
        bearing_stiffness_p=6.0e8, bearing_stiffness_g=6.0e8,
        bearing_damping_p=1.8e3, bearing_damping_g=1.8e3,
        mesh_damping=None, mesh_damping_ratio=0.0643,
        friction_coef=0.06, speed_p=55.55 * 2 * math.pi, load_torque=125.0,
        shaft_stiffness=1.0e4, shaft_damping=10.0,
        inertia_m=1.0e-3, inertia_b=5.0e-3,
        diametral_inertia_p=inertia_p / 2, diametral_inertia_g=inertia_g / 2,
        support_a=0.05, support_b=0.05,
        crack_reference_thickness=2.96 * mm, name="B", **PEM_CHOICES,
        notes={"source": "Paper IV Tables 1-2 (LTU test rig)",
               "chosen": "inertias as solid discs, Im, Ib, bores (shafts for the torque), PEM choices closest to "
                         "our FEM, mesh damping ratio"},
    )


_PRESETS = {"A": _set_a, "B": _set_b}


def names() -> list[str]:
    """Names of the available presets."""
    return sorted(_PRESETS)


def get(name: str) -> GearSystem:
    """The preset gear system ``name`` ("A" or "B")."""
    if not isinstance(name, str):
        raise TypeError(f"preset name must be a string, one of {names()}, got {type(name).__name__} {name!r}")
    if name not in _PRESETS:
        raise ValueError(f"preset = {name!r} is not one of {names()}")
    return _PRESETS[name]()
