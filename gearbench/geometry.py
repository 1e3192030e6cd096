"""Involute spur-gear geometry: radii, tooth half-thickness, path of contact, load angles.

Conventions (SI units throughout):

* A tooth is described in its own frame: ``u`` is the coordinate along the tooth centre line
  measured from the gear centre (m), ``h`` the distance from the centre line (the half
  thickness, m).
* The line of action (LOA) coordinate ``s`` (m) is measured along the LOA from the tangent point
  T1 of the pinion base circle towards the tangent point T2 of the gear base circle; its length
  is ``T1T2 = a·sin(α0)``.  A contact point at ``s`` lies at radius ``sqrt(rb1² + s²)`` on the
  pinion and ``sqrt(rb2² + (T1T2 − s)²)`` on the gear.
* The pinion is the gear with fewer teeth.  ``driver`` says which one drives: when the pinion
  drives, a pinion tooth enters mesh at its root (``s = s_start``, the gear tip circle) and
  leaves at its tip (``s = s_end``); when the gear drives it is the other way round.

Involute point with roll parameter ``t = tan(αr)`` (αr the profile pressure angle at that point,
cos αr = rb/r) and half tooth angle at the base circle ``α2 = π/(2N) + inv α0``: its polar angle
from the centre line is ``θ = α2 − inv αr`` so ``h = r·sin θ``, ``u = r·cos θ``.  The load angle,
the angle between the contact force (along the LOA) and the normal to the centre line, is
``α1 = αr − θ = tan αr − α2`` (Yang & Lin 1987; Tian 2004).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validate as v


def inv(alpha):
    """Involute function inv α = tan α − α."""
    return np.tan(alpha) - alpha


@dataclass(frozen=True)
class Gear:
    """One involute spur gear cut by a standard rack.

    Parameters
    ----------
    n_teeth : int
        Number of teeth N (≥ 6).
    module : float
        Module m (m).
    pressure_angle : float
        Standard pressure angle α0 (rad), in (0, 45°).
    face_width : float
        Face width W (m).
    bore_radius : float
        Radius of the shaft bore r_int (m), used by the fillet-foundation term; must lie below the
        root circle.
    addendum_coef, dedendum_coef : float
        Addendum and dedendum in modules (standard 1.0 and 1.25).  The gear is cut by a rack
        cutter whose addendum is the gear's dedendum (no profile shift).
    cutter_tip_radius_coef : float
        Tip radius ρ of the rack cutter in modules (ISO 53 basic rack profile A: 0.38); it
        generates the trochoid root fillet (see :meth:`fillet_points`).
    """

    n_teeth: int
    module: float
    pressure_angle: float
    face_width: float
    bore_radius: float
    addendum_coef: float = 1.0
    dedendum_coef: float = 1.25
    cutter_tip_radius_coef: float = 0.38

    def __post_init__(self):
        v.integer("n_teeth", self.n_teeth, lo=6, hi=10000)
        v.positive("module", self.module)
        v.real("pressure_angle", self.pressure_angle, lo=0.0, hi=math.radians(45), lo_open=True,
               hi_open=True)
        v.positive("face_width", self.face_width)
        v.real("addendum_coef", self.addendum_coef, lo=0.0, hi=2.0, lo_open=True)
        v.real("dedendum_coef", self.dedendum_coef, lo=0.0, hi=2.5, lo_open=True)
        v.real("bore_radius", self.bore_radius, lo=0.0, hi=self.root_radius, lo_open=True,
               hi_open=True)
        a0 = self.pressure_angle
        # the two tip rounds of one cutter tooth must not overlap (x_c ≤ π·m/2) and the round must
        # end below the pitch line (its tangent point with the flank at depth hf − ρ(1 − sin α0) > 0)
        rho_max = min((math.pi / 4 - self.dedendum_coef * math.tan(a0))
                      / ((1 - math.sin(a0)) / math.cos(a0)), self.dedendum_coef / (1 - math.sin(a0)))
        v.real("cutter_tip_radius_coef", self.cutter_tip_radius_coef, lo=0.0, hi=rho_max,
               hi_open=True)

    # -- radii (m) ---------------------------------------------------------------------------
    @property
    def pitch_radius(self) -> float:
        """Pitch radius r = m·N/2 (m)."""
        return 0.5 * self.module * self.n_teeth

    @property
    def base_radius(self) -> float:
        """Base radius rb = r·cos α0 (m)."""
        return self.pitch_radius * math.cos(self.pressure_angle)

    @property
    def tip_radius(self) -> float:
        """Tip radius ra = r + ha*·m (m)."""
        return self.pitch_radius + self.addendum_coef * self.module

    @property
    def root_radius(self) -> float:
        """Root radius rf = r − hf*·m (m)."""
        return self.pitch_radius - self.dedendum_coef * self.module

    @property
    def base_half_angle(self) -> float:
        """α2 = π/(2N) + inv α0: half the angle the tooth spans at the base circle (rad)."""
        return math.pi / (2 * self.n_teeth) + float(inv(self.pressure_angle))

    @property
    def tip_pressure_angle(self) -> float:
        """αa = acos(rb/ra) (rad)."""
        return math.acos(self.base_radius / self.tip_radius)

    # -- tooth profile -----------------------------------------------------------------------
    def profile_point(self, r):
        """(h, u) of the involute flank at radius r, rb ≤ r ≤ ra (m)."""
        r = np.asarray(r, dtype=float)
        alpha_r = np.arccos(np.clip(self.base_radius / r, -1.0, 1.0))
        theta = self.base_half_angle - inv(alpha_r)
        return r * np.sin(theta), r * np.cos(theta)

    @property
    def base_half_thickness(self) -> float:
        """Half thickness at the base circle hb = rb·sin α2 (m)."""
        return self.base_radius * math.sin(self.base_half_angle)

    @property
    def tip_half_thickness(self) -> float:
        """Half thickness at the tip circle (m); must be > 0 (no pointed tooth)."""
        return float(self.profile_point(self.tip_radius)[0])

    # -- root fillet generated by the rack cutter -----------------------------------------------
    def _cutter_round(self):
        """Centre (x_c, y_c) and radius ρ of the cutter tip round that cuts this tooth's +h fillet.

        Rack frame: x along the pitch line (x = 0 on the tooth centre line at generation angle 0),
        y normal to it, y < 0 towards the gear centre.  The cutter flank that cuts the +h flank is
        x = π·m/4 − y·tan α0; its tip line is y = −hf (hf = dedendum_coef·m).  The round of radius ρ
        tangent to both has its centre at y_c = −hf + ρ and x_c = π·m/4 − y_c·tan α0 + ρ/cos α0.
        """
        m, a0 = self.module, self.pressure_angle
        rho = self.cutter_tip_radius_coef * m
        y_c = -self.dedendum_coef * m + rho
        x_c = math.pi * m / 4 - y_c * math.tan(a0) + rho / math.cos(a0)
        return x_c, y_c, rho

    def _check_no_undercut(self) -> None:
        m, a0 = self.module, self.pressure_angle
        depth = self.dedendum_coef * m - self.cutter_tip_radius_coef * m * (1 - math.sin(a0))
        limit = self.pitch_radius * math.sin(a0) ** 2
        if depth > limit * (1 + 1e-12):
            raise ValueError(f"n_teeth = {self.n_teeth}: the rack cutter undercuts the tooth (its flank "
                             f"works {depth:.4g} m below the pitch line, more than r·sin²α0 = {limit:.4g} m); "
                             "undercut teeth are not modelled")

    @property
    def root_half_angle(self) -> float:
        """θ_root = x_c/r: half the angle the tooth spans on the root circle (rad).

        The angle is measured to the points where the fillets meet the root circle.
        """
        return self._cutter_round()[0] / self.pitch_radius

    def fillet_points(self, n: int = 801):
        """(h, u, φ) of the +h root fillet from the root circle to the form circle, ``n`` points.

        Generation by a rack cutter rolling on the pitch circle (radius r) without slip (Litvin &
        Fuentes, *Gear Geometry and Applied Theory*, 2nd ed. 2004, ch. 10; basic rack ISO 53): at
        generation angle φ the gear has turned by −φ and the rack has moved by r·φ, so a rack point
        (x, y) lies at R(φ)·(x + r·φ, r + y) in the gear frame, R(φ) the rotation by φ.  The centre
        C of the tip round traces the trochoid (prolate involute) C(φ) = R(φ)·(x_c + r·φ, r + y_c);
        the fillet is its envelope, the curve parallel to it at distance ρ.  By the law of gearing
        the contact normal passes through the pitch point I (the instantaneous centre, at (0, r)
        before the rotation), so the fillet point is P = C + ρ·(C − I)/|C − I| (the side of the
        round facing away from I, the one in cut).  φ runs from φ_root = −x_c/r (C straight below
        I: P on the root circle) to φ_form = (y_c/tan α0 − x_c)/r (C − I along the cutter flank's
        normal: the round hands over to the straight flank, which generates the involute; P on the
        form circle).  The cutter's flat tip generates the root circle.
        """
        self._check_no_undercut()
        x_c, y_c, rho = self._cutter_round()
        r, a0 = self.pitch_radius, self.pressure_angle
        phi = np.linspace(-x_c / r, (y_c / math.tan(a0) - x_c) / r, int(n))
        cx, cy = x_c + r * phi, r + y_c
        dx, dy = cx, cy - r
        dist = np.hypot(dx, dy)
        px, py = cx + rho * dx / dist, cy + rho * dy / dist
        c, s = np.cos(phi), np.sin(phi)
        return c * px - s * py, s * px + c * py, phi

    @property
    def form_radius(self) -> float:
        """Radius where the fillet meets the involute (m): the involute flank runs from here to the tip."""
        h, u, _ = self.fillet_points(2)
        return float(math.hypot(h[-1], u[-1]))

    def load_angle(self, r):
        """Load angle α1 = tan αr − α2 at a contact point of radius r (rad)."""
        r = np.asarray(r, dtype=float)
        alpha_r = np.arccos(np.clip(self.base_radius / r, -1.0, 1.0))
        return np.tan(alpha_r) - self.base_half_angle


@dataclass(frozen=True)
class GearPair:
    """A pinion and a gear in mesh at the standard centre distance.

    Parameters
    ----------
    pinion, gear : Gear
        Pinion (fewer teeth) and gear; same module, pressure angle and face width.
    driver : {"pinion", "gear"}
        Which member drives.  Papers II–VI: the pinion; Paper I and the Table 3 validation of
        Paper II: the gear.
    """

    pinion: Gear
    gear: Gear
    driver: str = "pinion"

    def __post_init__(self):
        v.choice("driver", self.driver, {"pinion", "gear"})
        if self.pinion.n_teeth > self.gear.n_teeth:
            raise ValueError(f"pinion.n_teeth = {self.pinion.n_teeth} must not exceed "
                             f"gear.n_teeth = {self.gear.n_teeth} (the pinion is the smaller gear)")
        for field in ("module", "pressure_angle", "face_width"):
            a, b = getattr(self.pinion, field), getattr(self.gear, field)
            if not math.isclose(a, b, rel_tol=1e-12):
                raise ValueError(f"pinion.{field} = {a!r} and gear.{field} = {b!r} must be equal")
        if self.pinion.tip_half_thickness <= 0 or self.gear.tip_half_thickness <= 0:
            raise ValueError("tooth tip half thickness must be > 0: pointed teeth are not modelled")
        cr = self.contact_ratio
        if not (cr >= 1.0):
            raise ValueError(f"contact_ratio = {cr:.4f} is outside the allowed range [1, inf): "
                             "the gears would lose contact")

    @property
    def centre_distance(self) -> float:
        """Standard centre distance a = r1 + r2 (m)."""
        return self.pinion.pitch_radius + self.gear.pitch_radius

    @property
    def base_pitch(self) -> float:
        """Base pitch pb = π·m·cos α0 (m)."""
        return math.pi * self.pinion.module * math.cos(self.pinion.pressure_angle)

    @property
    def loa_length(self) -> float:
        """T1T2 = a·sin α0 (m)."""
        return self.centre_distance * math.sin(self.pinion.pressure_angle)

    @property
    def s_start(self) -> float:
        """LOA coordinate where the gear tip circle cuts the LOA (near the pinion root) (m)."""
        g = self.gear
        return self.loa_length - math.sqrt(g.tip_radius ** 2 - g.base_radius ** 2)

    @property
    def s_end(self) -> float:
        """LOA coordinate where the pinion tip circle cuts the LOA (m)."""
        p = self.pinion
        return math.sqrt(p.tip_radius ** 2 - p.base_radius ** 2)

    @property
    def s_pitch(self) -> float:
        """LOA coordinate of the pitch point, rb1·tan α0 (m)."""
        return self.pinion.base_radius * math.tan(self.pinion.pressure_angle)

    @property
    def path_of_contact(self) -> float:
        """Length of the path of contact (m)."""
        return self.s_end - self.s_start

    @property
    def contact_ratio(self) -> float:
        """CR = path of contact / base pitch."""
        return self.path_of_contact / self.base_pitch

    @property
    def mesh_angle(self) -> float:
        """Pinion rotation during one mesh cycle, 2π/N1 (rad)."""
        return 2 * math.pi / self.pinion.n_teeth

    @property
    def max_pairs(self) -> int:
        """Largest number of tooth pairs in contact at once, ceil(CR)."""
        return math.ceil(self.contact_ratio - 1e-12)

    def radii_at(self, s):
        """Contact radii (r_pinion, r_gear) of a contact point at LOA coordinate s (m)."""
        s = np.asarray(s, dtype=float)
        rp = np.sqrt(self.pinion.base_radius ** 2 + s ** 2)
        rg = np.sqrt(self.gear.base_radius ** 2 + (self.loa_length - s) ** 2)
        return rp, rg

    def load_angles_at(self, s):
        """Load angles (α1 of the pinion tooth, α1 of the gear tooth) at LOA coordinate s (rad)."""
        rp, rg = self.radii_at(s)
        return self.pinion.load_angle(rp), self.gear.load_angle(rg)

    def engagement_position(self, phase):
        """LOA coordinate of a pinion tooth that has turned ``phase`` (rad) since it entered mesh.

        Pinion driving: s = s_start + rb1·phase.  Gear driving: s = s_end − rb1·phase.
        """
        phase = np.asarray(phase, dtype=float)
        if self.driver == "pinion":
            return self.s_start + self.pinion.base_radius * phase
        return self.s_end - self.pinion.base_radius * phase

    @property
    def engagement_angle(self) -> float:
        """Pinion rotation from the entry to the exit of one tooth, CR·2π/N1 (rad)."""
        return self.path_of_contact / self.pinion.base_radius

    def contacts(self, pinion_angle):
        """Tooth pairs in contact over the pinion angles ``pinion_angle`` (rad).

        Pinion tooth 0 enters mesh at pinion angle 0; tooth j enters at j·2π/N1.  Slot k holds the
        pair that entered k mesh cycles ago.

        Returns
        -------
        phase : ndarray (n, max_pairs)
            Pinion rotation since that pair's tooth entered mesh (rad).
        tooth : ndarray of int (n, max_pairs)
            Index of the pinion tooth in that slot (0..N1−1).
        active : ndarray of bool (n, max_pairs)
            Whether the slot's pair is in contact.
        """
        theta = np.asarray(pinion_angle, dtype=float)
        n1 = self.pinion.n_teeth
        tm = self.mesh_angle
        theta = np.mod(theta, 2 * math.pi)
        cycle = np.floor(theta / tm + 1e-12).astype(np.int64)
        cycle = np.minimum(cycle, n1 - 1)
        within = theta - cycle * tm
        within = np.where(within < 0, 0.0, within)
        k = np.arange(self.max_pairs)
        phase = within[:, None] + k[None, :] * tm
        tooth = np.mod(cycle[:, None] - k[None, :], n1)
        active = phase <= self.engagement_angle * (1 + 1e-12)
        return phase, tooth, active
