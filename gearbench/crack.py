"""Tooth-root cracks: depth profile across the face width and the four propagation scenarios.

A straight crack starts at the root of the pinion tooth (on the loaded flank) and runs into the
tooth at the crack angle αc to the tooth centre line.  Its depth varies across the face width
z ∈ [0, W] (Chen & Shao 2011, used by every paper of the seed):

* crack of length Wc ≤ W (``length`` given):  q(z) = q0·sqrt((Wc − z)/Wc) for z ≤ Wc, 0 beyond;
  at Wc = W this is the through crack with q2 = 0 (the two formulas meet there);
* crack through the whole width (``length`` None): q(z) = sqrt(q0² − (q0² − q2²)·z/W);
* uniform: q2 = q0 (``length`` and ``end_depth`` None).

The depth at the far face z = W is ``q2`` in every case (:meth:`Crack.end_depth_at`): 0 for a
crack with a length, ``end_depth`` (None → q0) for a through crack.

Scenarios (thesis Fig. 1.3 and Fig. 2.1; seed numbers only the first three of Paper II):

``uniform``           q0 = q2 grows, Wc = W                              (Paper II "1st", Table 4)
``parabolic_depth``   Wc = W, q2 = 0, q0 grows                           (Paper II "2nd", Table 5)
``parabolic_length``  q0 fixed, Wc grows, q2 = 0                         (Chen & Shao's other case)
``depth_and_length``  Wc = 25·q0 until Wc = W, then q2 grows             (Paper I; II "3rd"; VI)

Decisions:
* ``parabolic_length`` has no table in the seed.  Its crack has the fixed depth
  ``PARABOLIC_LENGTH_DEPTH`` = 1.0 mm (set A; scaled by W/20 mm) and a growing length.  Its
  *progress parameter* p (the argument ``depth`` of :func:`along`, in m like the other scenarios'
  q0, so that one depth grid orders every scenario by severity) maps to the length linearly,
  Wc = W·p/p_full, with the fixed p_full = ``PARABOLIC_LENGTH_PROGRESS`` = 1.8 mm (the largest q0
  of Paper II): the meaning of p never depends on the grid it comes from.  At p = p_full the
  crack spans the face width with q2 = 0 (not a uniform crack).  The named series
  ``paper2_parabolic_length`` is p = 0 … 1.8 mm in 19 equal steps (Wc = 0 … 20 mm).
* ``depth_and_length`` beyond Wc = W: the seed tabulates q2 (Paper II Table 6) from Fig. 8a; for
  any depth off that table q2 is interpolated linearly in q0 on the table of the seed, and beyond
  its last point (1.8 mm) extrapolated with the slope of its last segment (1.0775 mm/mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import _validate as v

SCENARIOS = ("uniform", "parabolic_depth", "parabolic_length", "depth_and_length")

#: Paper II Tables 4–6: q0 (mm) of the 20 cases.
PAPER2_Q0_MM = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4,
                1.5, 1.6, 1.7, 1.8)
#: Paper II Table 6: q2 (mm) of the depth_and_length cases 11–20 (Wc = W = 20 mm).
PAPER2_Q2_MM = {0.9: 0.23, 1.0: 0.45, 1.1: 0.575, 1.2: 0.7, 1.3: 0.8125, 1.4: 0.925, 1.5: 1.0325,
                1.6: 1.14, 1.7: 1.2475, 1.8: 1.355}
#: crack length per unit depth in the depth_and_length scenario, Wc = 25·q0 (Paper I).
LENGTH_PER_DEPTH = 25.0
#: crack angle of every scenario study of the seed (rad).
DEFAULT_ANGLE = math.radians(70.0)
#: depth q0 of the parabolic_length crack at W = 20 mm (m; scaled by W/20 mm).
PARABOLIC_LENGTH_DEPTH = 1.0e-3
#: progress parameter at which the parabolic_length crack spans the whole face width (m).
PARABOLIC_LENGTH_PROGRESS = 1.8e-3


@dataclass(frozen=True)
class Crack:
    """A straight tooth-root crack with a depth profile across the face width.

    Parameters
    ----------
    depth : float
        Maximum crack depth q0 at z = 0 (m), ≥ 0.
    angle : float
        Crack angle αc to the tooth centre line (rad), in (0, π/2).
    length : float or None
        Crack length across the face width Wc (m), parabolic profile q0·sqrt((Wc − z)/Wc) (q2 = 0,
        also at Wc = W); None → a through crack whose depth falls to ``end_depth`` at z = W.
    end_depth : float or None
        Depth q2 at z = W of a through crack (m), 0 ≤ q2 ≤ q0; None → q0 (uniform).  Only allowed
        for a through crack (or 0 with a length).

    The crack is checked against a particular tooth with :meth:`check_against`.
    """

    depth: float
    angle: float = DEFAULT_ANGLE
    length: float | None = None
    end_depth: float | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "depth", v.non_negative("depth", self.depth))
        set_(self, "angle", v.real("angle", self.angle, lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True))
        if self.length is not None:
            set_(self, "length", v.non_negative("length", self.length))
        if self.end_depth is not None:
            set_(self, "end_depth", v.real("end_depth", self.end_depth, lo=0.0, hi=self.depth))
            if self.length is not None and self.end_depth > 0:
                raise ValueError(f"end_depth = {self.end_depth!r} > 0 needs a through crack "
                                 f"(length = None), got length = {self.length!r}")

    @property
    def is_healthy(self) -> bool:
        """Whether the crack is absent: zero depth or zero length."""
        return self.depth == 0.0 or (self.length is not None and self.length == 0.0)

    def check_against(self, face_width: float, root_half_thickness: float) -> None:
        """Raise if the crack does not fit the tooth.

        The crack length must not exceed the face width, and the crack tip must not pass the
        tooth centre line (q0·sin αc < hc): the potential-energy model of Chen & Shao reduces the
        section from one side only and is not defined beyond that.
        """
        if self.length is not None and self.length > face_width * (1 + 1e-12):
            raise ValueError(f"length = {self.length!r} m is outside the allowed range "
                             f"[0, {face_width:g}] m (the face width)")
        limit = root_half_thickness / math.sin(self.angle)
        if self.depth * math.sin(self.angle) >= root_half_thickness:
            raise ValueError(f"depth = {self.depth!r} m is outside the allowed range "
                             f"[0, {limit:.6g}) m: the crack tip would cross the tooth centre "
                             f"line (q0·sin αc must stay below hc = {root_half_thickness:.6g} m)")

    def depth_profile(self, z, face_width: float):
        """Crack depth q(z) at positions z across the face width (m) (Chen & Shao 2011, module doc)."""
        z = np.asarray(z, dtype=float)
        q0 = self.depth
        if q0 == 0.0:
            return np.zeros_like(z)
        if self.length is not None:
            wc = min(self.length, face_width)
            if wc == 0.0:
                return np.zeros_like(z)
            return np.where(z <= wc, q0 * np.sqrt(np.clip((wc - z) / wc, 0.0, 1.0)), 0.0)
        q2 = q0 if self.end_depth is None else self.end_depth
        return np.sqrt(q0 ** 2 - (q0 ** 2 - q2 ** 2) * np.clip(z / face_width, 0.0, 1.0))

    def length_at(self, face_width: float) -> float:
        """Crack length Wc across the face width (m): ``length``, or W for a through crack."""
        return float(face_width) if self.length is None else min(self.length, float(face_width))

    def end_depth_at(self, face_width: float) -> float:
        """Depth q2 at the far face z = W (m): 0 for a crack with a length, else ``end_depth`` (None: q0)."""
        return float(self.depth_profile(float(face_width), face_width))

    def level(self, reference_thickness: float) -> float:
        """Crack level CL = q0 / reference thickness × 100 (%)."""
        return 100.0 * self.depth / reference_thickness

    def describe(self) -> str:
        """Short text of the crack (depth, angle, length and end depth in mm and degrees)."""
        parts = [f"q0={self.depth * 1e3:.4g} mm", f"angle={math.degrees(self.angle):.4g} deg"]
        if self.length is not None:
            parts.append(f"Wc={self.length * 1e3:.4g} mm")
        if self.end_depth is not None:
            parts.append(f"q2={self.end_depth * 1e3:.4g} mm")
        return "Crack(" + ", ".join(parts) + ")"


def as_cases(cracks, name: str = "cracks") -> list:
    """The cases of a ``cracks`` argument as a list: a :class:`Crack` or None (healthy), or a non-empty sequence.

    ``name``: the argument's name in the ``TypeError`` / ``ValueError`` messages.
    """
    if cracks is None or isinstance(cracks, Crack):
        return [cracks]
    if isinstance(cracks, (str, bytes)) or not hasattr(cracks, "__iter__"):
        raise TypeError(f"{name} must be a Crack, None or a sequence of them, got {type(cracks).__name__} {cracks!r}")
    cases = list(cracks)
    for i, c in enumerate(cases):
        if c is not None and not isinstance(c, Crack):
            raise TypeError(f"{name}[{i}] must be a Crack or None, got {type(c).__name__} {c!r}")
    if not cases:
        raise ValueError(f"{name} = [] : give at least one case (None for healthy)")
    return cases


def _depth_and_length_q2(q0_mm: float, face_width_mm: float, length_per_depth: float = LENGTH_PER_DEPTH) -> float:
    """q2 (mm) of the depth_and_length scenario at depth q0 once Wc = W (interpolated, see doc)."""
    threshold = face_width_mm / length_per_depth
    keys = np.array([threshold, *sorted(PAPER2_Q2_MM)])
    vals = np.array([0.0] + [PAPER2_Q2_MM[k] for k in sorted(PAPER2_Q2_MM)])
    if face_width_mm != 20.0:
        # The table belongs to W = 20 mm; for another width scale depths by W/20.
        scale = face_width_mm / 20.0
        keys = np.concatenate([[threshold], np.array(sorted(PAPER2_Q2_MM)) * scale])
        vals = np.concatenate([[0.0], np.array([PAPER2_Q2_MM[k] for k in sorted(PAPER2_Q2_MM)]) * scale])
    keep = np.concatenate([[True], keys[1:] > threshold])     # a longer crack per depth spans W sooner
    keys, vals = keys[keep], vals[keep]
    if q0_mm <= keys[-1]:
        return float(np.interp(q0_mm, keys, vals))
    slope = (vals[-1] - vals[-2]) / (keys[-1] - keys[-2])
    return float(min(vals[-1] + slope * (q0_mm - keys[-1]), q0_mm))


def along(scenario: str, depth: float, *, face_width: float = 20e-3,
          angle: float = DEFAULT_ANGLE, max_depth: float = PARABOLIC_LENGTH_PROGRESS,
          length_per_depth: float = LENGTH_PER_DEPTH) -> Crack:
    """The crack of ``scenario`` at progress ``depth`` (m).

    The maximum depth q0 for ``uniform``, ``parabolic_depth`` and ``depth_and_length``; for
    ``parabolic_length`` the progress parameter p with Wc = W·p/``max_depth`` (default the fixed
    p_full, see module doc).  ``length_per_depth``: Wc/q0 of the ``depth_and_length`` crack until it
    spans the face width (Paper I: 25; a unit of a dataset draws its own).
    """
    v.choice("scenario", scenario, set(SCENARIOS))
    v.non_negative("depth", depth)
    v.positive("face_width", face_width)
    if depth == 0.0:
        return Crack(depth=0.0, angle=angle)
    if scenario == "uniform":
        return Crack(depth=depth, angle=angle)
    if scenario == "parabolic_depth":
        return Crack(depth=depth, angle=angle, end_depth=0.0)
    if scenario == "parabolic_length":
        v.positive("max_depth", max_depth)
        if depth > max_depth * (1 + 1e-9):       # (1.8 · 1e-3 mm → m is 1.8000000000000002e-3)
            raise ValueError(f"depth = {depth!r} is outside the allowed range [0, {max_depth!r}] "
                             "of the parabolic_length series (depth maps to the crack length)")
        q0 = PARABOLIC_LENGTH_DEPTH * face_width / 20e-3
        return Crack(depth=q0, angle=angle, length=min(face_width * depth / max_depth, face_width))
    # depth_and_length
    v.positive("length_per_depth", length_per_depth)
    wc = length_per_depth * depth
    if wc < face_width:
        return Crack(depth=depth, angle=angle, length=wc)
    q2 = _depth_and_length_q2(depth * 1e3, face_width * 1e3, length_per_depth) * 1e-3
    return Crack(depth=depth, angle=angle, end_depth=min(q2, depth))


def paper2_cases(scenario: str) -> list[Crack]:
    """The 20 cases of Paper II Tables 4 (uniform), 5 (parabolic_depth), 6 (depth_and_length).

    ``parabolic_length`` (no table in the seed): q0 = 1 mm, Wc = 0, 1.05, …, 20 mm (20 cases; the
    last spans the face width with q2 = 0).
    """
    v.choice("scenario", scenario, set(SCENARIOS))
    if scenario == "parabolic_length":
        return [along(scenario, d) for d in np.linspace(0.0, PARABOLIC_LENGTH_PROGRESS, 20)]
    cracks = []
    for q0 in PAPER2_Q0_MM:
        if scenario == "depth_and_length" and q0 in PAPER2_Q2_MM:
            cracks.append(Crack(depth=q0 * 1e-3, end_depth=PAPER2_Q2_MM[q0] * 1e-3))
        else:
            cracks.append(along(scenario, q0 * 1e-3))
    return cracks


def _grid(scenario: str, q0_mm) -> list[Crack]:
    return [along(scenario, q * 1e-3) for q in q0_mm]


#: Named case series of the seed: name -> (scenario, preset, function returning the cracks).
SERIES = {
    "paper2_uniform": ("uniform", "A", lambda: paper2_cases("uniform")),
    "paper2_parabolic_depth": ("parabolic_depth", "A", lambda: paper2_cases("parabolic_depth")),
    "paper2_depth_and_length": ("depth_and_length", "A", lambda: paper2_cases("depth_and_length")),
    "paper2_parabolic_length": ("parabolic_length", "A", lambda: paper2_cases("parabolic_length")),
    # Paper III Table 3 = Paper II uniform cases; A, B, C, D = cases 1, 8, 14, 20.
    "paper3": ("uniform", "A", lambda: paper2_cases("uniform")),
    "paper3_ABCD": ("uniform", "A", lambda: [paper2_cases("uniform")[i] for i in (0, 7, 13, 19)]),
    # Paper VI Table 1: depth_and_length, q0 = 0, 0.1, ..., 1.0 mm.
    "paper6": ("depth_and_length", "A", lambda: _grid("depth_and_length", np.round(np.arange(11) * 0.1, 10))),
    # Paper IV Table 3: uniform on set B, q0 = 0 ... 1.2 mm step 0.1 (13 cases).
    "paper4": ("uniform", "B", lambda: [along("uniform", q * 1e-3, face_width=15e-3)
                                        for q in np.round(np.arange(13) * 0.1, 10)]),
    # Paper V Table 2: uniform, q0 = 0, 0.3, ..., 1.8 mm (7 cases).
    "paper5": ("uniform", "A", lambda: _grid("uniform", np.round(np.arange(7) * 0.3, 10))),
    # Paper I Table II: depth_and_length, q0 = 0 ... 1.6 mm step 0.2.
    "paper1": ("depth_and_length", "A", lambda: _grid("depth_and_length", np.round(np.arange(9) * 0.2, 10))),
}


def series(name: str) -> list[Crack]:
    """A named case series of the seed (see ``SERIES``)."""
    if name not in SERIES:
        raise ValueError(f"series = {name!r} is not one of {sorted(SERIES)}")
    return SERIES[name][2]()


def grid(scenario: str, depths, *, face_width: float = 20e-3, angle: float = DEFAULT_ANGLE,
         max_depth: float = PARABOLIC_LENGTH_PROGRESS) -> list[Crack]:
    """Cracks along ``scenario`` at each progress value of ``depths`` (m) (see :func:`along`)."""
    return [along(scenario, float(d), face_width=face_width, angle=angle, max_depth=max_depth)
            for d in depths]


def case_series(scenario: str, system) -> list[Crack]:
    """The seed's case series of ``scenario`` for a gear system: the one table every command numbers cases by.

    Set A: the Paper II cases (:func:`paper2_cases`, 20 cases, case 1 healthy).  Set B: the Paper IV
    grid, q0 = 0, 0.1, …, 1.2 mm (13 cases), on set B's face width.
    """
    if getattr(system, "name", None) == "B":
        return grid(scenario, np.round(np.arange(13) * 0.1, 10) * 1e-3, face_width=system.pinion.face_width,
                    max_depth=1.2e-3)
    return paper2_cases(scenario)


def parse_case_numbers(text: str, n: int) -> list[int]:
    """1-based case numbers from ``'1,10,20'``, ``'1-5,20'`` or ``'all'`` for a series of ``n`` cases.

    Raises ValueError naming the text and the allowed range for anything else: an empty list, a
    non-integer, a descending range (``'20-1'``), a case outside [1, n] or a case given twice.
    """
    if not isinstance(text, str):
        raise TypeError(f"cases must be a string such as '1,10,20' or '1-5', got {type(text).__name__}")
    if text.strip() == "all":
        return list(range(1, n + 1))
    out = []
    for part in (p.strip() for p in text.split(",")):
        try:
            a, b = (int(x) for x in part.split("-")) if "-" in part else (int(part), int(part))
        except ValueError as exc:
            raise ValueError(f"cases = {text!r}: expected 1-based case numbers and ranges such as "
                             f"'1,10,20', '1-5,20' or 'all'") from exc
        if b < a:
            raise ValueError(f"cases = {text!r}: range {part!r} runs backwards (write {b}-{a})")
        out.extend(range(a, b + 1))
    for c in out:
        if not 1 <= c <= n:
            raise ValueError(f"cases = {text!r}: case {c} is outside the allowed range [1, {n}]")
    if len(set(out)) != len(out):
        raise ValueError(f"cases = {text!r}: a case is given twice")
    return out


# -- where the crack lies in the tooth -------------------------------------------------------------
#: named crack-start rules on the loaded (+h) fillet (a float is a fillet tangent angle τ, rad):
#: ``"iso30"`` the point whose tangent makes 30° with the tooth centre line (the critical section of
#: ISO 6336-3:2019 for external gears), ``"base"`` the fillet point on the base circle, ``"root"`` the
#: point where the fillet meets the root circle (a 70° crack from it starts in the tooth gap: refused)
CRACK_STARTS = ("iso30", "base", "root")
#: fillet tangent angle of the ISO 6336-3 critical section of an external gear (rad)
ISO_TANGENT = math.radians(30.0)
#: samples of the fillet and of the crack path used by the geometry checks
_N_FILLET = 4001
_N_PATH = 1601


@dataclass(frozen=True)
class CrackMouth:
    """The point of the loaded fillet where a crack starts, in the tooth frame (h, u) (m).

    ``tangent`` is the angle τ (rad) between the fillet's tangent there (pointing up the tooth) and the
    tooth centre line; ``rule`` the start rule that named it.
    """

    h: float
    u: float
    radius: float
    tangent: float
    rule: str


@dataclass(frozen=True)
class CrackPath:
    """A straight crack in the tooth frame: mouth on the fillet, tip at q0 along (−sin αc, cos αc).

    Built by :func:`crack_path`, which checks that the whole path lies in the metal, so ``depth`` (q0)
    is the length of the crack in the metal.
    """

    mouth: CrackMouth
    tip_h: float
    tip_u: float
    angle: float
    depth: float

    @property
    def crosses_centre_line(self) -> bool:
        """Whether the tip lies beyond the tooth centre line (h < 0): methods 1–3 cannot take that crack."""
        return self.tip_h < 0.0


@lru_cache(maxsize=256)
def _fillet_table(gear):
    """(h, u, τ) of the +h fillet from the root circle to the form circle (τ decreasing), cached per gear."""
    h, u, _ = gear.fillet_points(_N_FILLET)
    tau = np.arctan2(-np.gradient(h), np.gradient(u))   # the samples run up the fillet, root to form
    for a in (h, u, tau):
        a.setflags(write=False)
    return h, u, tau


def start_rule(start) -> str:
    """Text of a crack-start rule: its name, or ``"tangent 27.5 deg"`` for a tangent angle (rad)."""
    if isinstance(start, str):
        v.choice("crack_start", start, set(CRACK_STARTS))
        return start
    tau = v.real("crack_start", start, lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True)
    return f"tangent {math.degrees(tau):.6g} deg"


@lru_cache(maxsize=1024)
def crack_mouth(gear, start="iso30") -> CrackMouth:
    """The crack mouth on ``gear``'s loaded fillet under a start rule (see ``CRACK_STARTS``).

    ``start`` is a rule name or a fillet tangent angle τ (rad): the fillet point whose tangent makes τ with
    the centre line (ISO 6336-3's critical section is τ = 30°, ``"iso30"``).
    """
    rule = start_rule(start)
    h, u, tau = _fillet_table(gear)
    r = np.hypot(h, u)
    if start == "root":
        k = 0
        return CrackMouth(float(h[k]), float(u[k]), float(r[k]), float(tau[k]), rule)
    if start == "base":
        rb = gear.base_radius
        if not (r[0] < rb < r[-1]):
            raise ValueError(f"crack_start = 'base': the base circle (r = {rb:.6g} m) is outside the allowed range "
                             f"({r[0]:.6g}, {r[-1]:.6g}) m, the fillet of the {gear.n_teeth}-tooth gear")
        x = rb
        key = r
    else:
        x = ISO_TANGENT if start == "iso30" else float(start)
        if not (tau[-1] < x < tau[0]):
            raise ValueError(f"crack_start = {rule!r} is outside the allowed range ({math.degrees(tau[-1]):.4g}, "
                             f"{math.degrees(tau[0]):.4g}) deg: the tangent angles of the {gear.n_teeth}-tooth "
                             "gear's fillet")
        key = tau
    order = np.argsort(key)
    pick = [float(np.interp(x, key[order], a[order])) for a in (h, u, tau)]
    return CrackMouth(pick[0], pick[1], math.hypot(pick[0], pick[1]), pick[2], rule)


@lru_cache(maxsize=256)
def tooth_profile(gear):
    """(u, hx) of the tooth's half thickness along its centre line (m): fillet, then involute to the tip."""
    hf, uf, _ = _fillet_table(gear)
    rr = np.linspace(gear.form_radius, gear.tip_radius, _N_FILLET)
    hi, ui = gear.profile_point(rr)
    pu, ph = np.concatenate([uf, ui[1:]]), np.concatenate([hf, hi[1:]])
    pu.setflags(write=False)
    ph.setflags(write=False)
    return pu, ph


def in_metal(gear, h, u, tol: float = 1e-9):
    """Mask of tooth-frame points (h, u) (m) that lie in the gear's metal.

    The body inside the root circle, or the tooth between its flanks (|h| ≤ half thickness) below the tip.
    """
    h, u = np.asarray(h, dtype=float), np.asarray(u, dtype=float)
    pu, ph = tooth_profile(gear)
    inside_tooth = (u >= pu[0]) & (u <= pu[-1]) & (np.abs(h) <= np.interp(u, pu, ph) + tol)
    return (np.hypot(h, u) <= gear.root_radius + tol) | inside_tooth


def crack_path(gear, crack: Crack, start="iso30") -> CrackPath:
    """The straight crack ``crack`` (q0, αc) from the mouth of ``start`` on ``gear``, checked to lie in metal.

    Raises ValueError naming the crack, the start and the reason when the path leaves the metal: a crack
    angle αc not above the fillet's tangent angle τ at the mouth starts into the tooth gap; a deep crack
    can run out through the other flank.
    """
    mouth = crack_mouth(gear, start)
    a = crack.angle
    if crack.depth == 0.0:
        return CrackPath(mouth, mouth.h, mouth.u, a, 0.0)
    t = np.linspace(0.0, crack.depth, _N_PATH)[1:]
    ph, pu = mouth.h - t * math.sin(a), mouth.u + t * math.cos(a)
    ok = in_metal(gear, ph, pu)
    if not ok.all():
        outside = float(np.count_nonzero(~ok) * crack.depth / t.size)
        head = (f"crack = {crack.describe()} from the {mouth.rule!r} point (r = {mouth.radius * 1e3:.4f} mm) is not in "
                f"the metal: about {outside * 1e3:.3f} mm of its path lies outside the tooth")
        if a <= mouth.tangent:
            raise ValueError(f"{head}; angle = {math.degrees(a):.4g} deg is outside the allowed range "
                             f"({math.degrees(mouth.tangent):.4g}, 90) deg at this start: it must exceed the fillet's "
                             "tangent angle τ there, else the crack starts into the tooth gap")
        q_max = float(t[np.argmin(ok)] - t[0])
        raise ValueError(f"{head} (it leaves the tooth through its other flank or tip); depth = {crack.depth!r} m is "
                         f"outside the allowed range [0, {q_max:.4g}] m at this start and angle")
    return CrackPath(mouth, float(ph[-1]), float(pu[-1]), a, crack.depth)
