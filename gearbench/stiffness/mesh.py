"""Time-varying mesh stiffness Km over one pinion revolution, following the cracked tooth.

One tooth pair (seed Paper II eq. 13), the pinion tooth and the gear tooth in series with the
fillet foundations and the Hertzian contact:

    1/Kpair = 1/Kh + 1/Ktp + 1/Kfp + 1/Ktg + 1/Kfg

Pairs in contact act in parallel (eq. 14): Km = Σ Kpair.  Pinion tooth 0 carries the crack and
enters mesh at pinion angle 0; tooth j enters at j·θm (θm = 2π/N1, the mesh angle), so the crack
changes Km only during the first CR mesh cycles of the revolution (one affected pair at a time).

Mesh events, exactly.  Km is piecewise smooth: it jumps when a pair enters (pinion angle j·θm)
or leaves (j·θm + θe, θe = CR·θm the engagement angle) and the friction tables of the dynamics jump
when a contact crosses the pitch point (j·θm + θp, θp the engagement phase at s = s_pitch).  These
three angles per tooth follow from the geometry alone (:class:`MeshGrid`); they are the segment
boundaries.  Each segment has its own uniform node grid whose ends are the breakpoints (a node
at a breakpoint appears twice, once with the contact set of each side), with
``points_per_mesh``·(segment length)/θm cells (at least ``spline.MIN_CELLS``).  Between the nodes Km
is the not-a-knot quintic spline of the node values (:mod:`.spline`); it is never evaluated across
a breakpoint.  The pair stiffness at a node is computed at that node's exact engagement phase (no
snapping to a grid).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import _settings as T
from .. import _validate as v
from ..crack import as_cases
from ..presets import GearSystem
from . import spline
from .fillet import fillet_compliance, hertz_compliance
from .settings import FIELDS as _STIFFNESS_FIELDS
from .settings import StiffnessSettings
from .tooth import ToothBeam, tooth_terms

log = logging.getLogger(__name__)

METHODS = T.METHODS
#: Default: ``"fem"`` (the settings table's row ``method``), the tooth compliances tabulated from our
#: finite-element model with crack-face contact (:mod:`.fem_table`), per width slice where methods 1–3 use
#: their cracked-tooth terms; its crack-induced change of the pair stiffness and each healthy term are checked
#: against held-out FEM solutions (``experiments/fem_validation.py``, ``docs/fem/validation.md``).  Methods 1–3
#: (the thickness-reduction rules of Paper III, with Sainsot's foundation and the Hertz term) stay for the
#: seed's studies.
DEFAULT_METHOD = T.default("method")


def parse_method(text) -> int | str:
    """A ``--method`` argument: ``"fem"`` or the integer 1, 2, 3 (ValueError naming the allowed values)."""
    t = str(text).strip()
    if t == "fem":
        return "fem"
    if t in ("1", "2", "3"):
        return int(t)
    raise ValueError(f"method = {text!r} is not one of {list(METHODS)}")


#: breakpoints of one mesh cycle closer than this fraction of θm are merged
_MERGE = 1e-9


@dataclass(frozen=True)
class MeshGrid:
    """Segments of one pinion revolution between the mesh events and their node grids.

    Attributes
    ----------
    breakpoints : ndarray (n_seg + 1,)
        Pinion angles (rad) of the segment boundaries, 0 … 2π (segment s is
        [breakpoints[s], breakpoints[s + 1])).
    n_cells : ndarray of int (n_seg,)
        Cells of each segment's uniform grid.
    cycle_offsets : tuple of float
        The breakpoints of one mesh cycle, offsets from its start (rad), ascending from 0.
    cycle_events : tuple of str
        What happens at each of them: a combination of "entry", "exit", "pitch".
    mesh_angle : float
        θm = 2π/N1 (rad).
    """

    breakpoints: np.ndarray
    n_cells: np.ndarray
    cycle_offsets: tuple
    cycle_events: tuple
    mesh_angle: float

    @classmethod
    def of(cls, pair, points_per_mesh: int) -> MeshGrid:
        """The event segments of ``pair`` (a GearPair) with about ``points_per_mesh`` cells per mesh cycle."""
        tm = pair.mesh_angle
        n1 = pair.pinion.n_teeth
        events = {0.0: ["entry"]}

        def add(offset, name):
            offset = math.fmod(offset, tm)
            for key in events:
                if abs(key - offset) <= _MERGE * tm or abs(key + tm - offset) <= _MERGE * tm:
                    events[key].append(name)
                    return
            events[offset] = [name]

        add(pair.engagement_angle, "exit")
        add(pitch_phase(pair), "pitch")
        offsets = sorted(events)
        ends = [*offsets[1:], tm]
        cells = [max(spline.MIN_CELLS, math.ceil(points_per_mesh * (b - a) / tm - 1e-9))
                 for a, b in zip(offsets, ends, strict=True)]
        bps = np.array([c * tm + o for c in range(n1) for o in offsets] + [2 * math.pi])
        return cls(breakpoints=bps, n_cells=np.array(cells * n1, dtype=np.int64), cycle_offsets=tuple(offsets),
                   cycle_events=tuple("+".join(events[o]) for o in offsets), mesh_angle=tm)

    # -- layout ---------------------------------------------------------------------------------
    @property
    def n_segments(self) -> int:
        """Number of stiffness segments."""
        return int(self.n_cells.size)

    @property
    def cycle_segments(self) -> int:
        """Segments per mesh cycle (the same in every cycle)."""
        return len(self.cycle_offsets)

    @cached_property
    def cell0(self) -> np.ndarray:
        """Index of each segment's first cell."""
        return np.concatenate([[0], np.cumsum(self.n_cells)[:-1]]).astype(np.int64)

    @cached_property
    def node0(self) -> np.ndarray:
        """Index of each segment's first node (segments hold n_cells + 1 nodes)."""
        return self.cell0 + np.arange(self.n_segments)

    @property
    def n_nodes(self) -> int:
        """Number of spline nodes: cells plus one per segment."""
        return int(self.n_cells.sum() + self.n_segments)

    @cached_property
    def segment(self) -> np.ndarray:
        """Segment of every node."""
        return np.repeat(np.arange(self.n_segments), self.n_cells + 1)

    @cached_property
    def local(self) -> np.ndarray:
        """Position of every node in its segment, in cells (0 … n_cells)."""
        return (np.arange(self.n_nodes) - self.node0[self.segment]).astype(float)

    @cached_property
    def angle(self) -> np.ndarray:
        """Pinion angle (rad) of every node: ascending, each breakpoint twice."""
        s = self.segment
        a, b = self.breakpoints[s], self.breakpoints[s + 1]
        return a + (b - a) * self.local / self.n_cells[s]

    def segment_of(self, angle) -> np.ndarray:
        """Segment holding each pinion angle (taken modulo 2π; a breakpoint belongs to the segment it starts)."""
        a = np.mod(np.asarray(angle, dtype=float), 2 * math.pi)
        return np.clip(np.searchsorted(self.breakpoints, a, side="right") - 1, 0, self.n_segments - 1)

    # -- the interpolant ------------------------------------------------------------------------
    def coefficients(self, values) -> np.ndarray:
        """Spline coefficients (..., n_cells_total, DEGREE + 1) of node values (..., n_nodes), each segment on its own.

        Segments whose values equal those of the first entry along the first axis (the cases: every
        mesh cycle the crack does not touch) are fitted once and copied.
        """
        values = np.asarray(values, dtype=float)
        lead = values.shape[:-1]
        v = values.reshape(lead[0] if lead else 1, -1, self.n_nodes)             # (cases, R, nodes)
        out = np.empty((*v.shape[:2], int(self.n_cells.sum()), spline.DEGREE + 1))
        m = self.cycle_segments
        for j in range(m):
            segs = np.arange(j, self.n_segments, m)
            n = int(self.n_cells[j])
            nodes = self.node0[segs][:, None] + np.arange(n + 1)[None, :]         # (n_cyc, n + 1)
            cells = self.cell0[segs][:, None] + np.arange(n)[None, :]
            blocks = v[:, :, nodes]                                                # (cases, R, n_cyc, n + 1)
            copy = np.all(blocks == blocks[:1], axis=-1)
            copy[0] = False
            coef = np.empty((*blocks.shape[:3], n, spline.DEGREE + 1))
            fit = spline.coefficients(blocks[~copy].T)                              # (n, 6, n_fit)
            coef[~copy] = np.moveaxis(fit, 2, 0)
            coef[:] = np.where(copy[..., None, None], coef[:1], coef)
            out[:, :, cells.ravel(), :] = coef.reshape(*blocks.shape[:2], -1, spline.DEGREE + 1)
        return out.reshape(*lead, -1, spline.DEGREE + 1)

    def evaluate(self, coef, angle, segment=None) -> np.ndarray:
        """Interpolated values (..., n_angles) at pinion angles ``angle`` (rad) from ``coef``.

        ``coef`` is (..., n_cells, DEGREE + 1); ``segment`` forces the segment of each angle (one-sided
        values at breakpoints).
        """
        angle = np.atleast_1d(np.asarray(angle, dtype=float))
        seg = self.segment_of(angle) if segment is None else np.broadcast_to(np.asarray(segment), angle.shape)
        start = self.breakpoints[seg]
        rel = np.mod(angle - start + math.pi, 2 * math.pi) - math.pi       # angle relative to the segment start
        x = rel / (self.breakpoints[seg + 1] - start) * self.n_cells[seg]
        i = np.clip(np.floor(x).astype(np.int64), 0, self.n_cells[seg] - 1)
        return spline.evaluate(coef[..., self.cell0[seg] + i, :], x - i - 0.5)


def pitch_phase(pair) -> float:
    """Engagement phase (rad of pinion rotation since entry) at which a contact crosses the pitch point."""
    rb1 = pair.pinion.base_radius
    if pair.driver == "pinion":
        return (pair.s_pitch - pair.s_start) / rb1
    return (pair.s_end - pair.s_pitch) / rb1


@dataclass(frozen=True)
class MeshStiffness:
    """Mesh stiffness of one or several crack cases over one pinion revolution, on the event grid.

    Attributes
    ----------
    angle : ndarray (n,)
        Pinion angle (rad) of each node, ascending on [0, 2π] (see :class:`MeshGrid`: every
        breakpoint appears twice, with the values just after it and just before it).
    km : ndarray (n_cases, n)
        Mesh stiffness Km (N/m) at the nodes.
    n_pairs : ndarray of int (n,)
        Number of tooth pairs in contact.
    pair_stiffness : ndarray (n_cases, n, max_pairs)
        Stiffness of each contact slot (0 where the slot is out of contact) (N/m).
    contact_s : ndarray (n, max_pairs)
        LOA coordinate of each slot's contact point, from the pinion base tangent point (m).
    active : ndarray of bool (n, max_pairs)
    tooth : ndarray of int (n, max_pairs)
        Pinion tooth index in each slot (0 = cracked tooth).
    sliding_sign : ndarray (n, max_pairs)
        σ = sign(s − s_pitch) of each active slot on its segment (0 out of contact): the direction
        of the friction force, constant between breakpoints.
    phase, terms : engagement phases (rad since entry) at which the pair terms were computed and
        the per-term stiffnesses (N/m) along them, keys ``bending_p, shear_p, axial_p, tooth_p,
        fillet_p, tooth_g, fillet_g, hertz, pair`` for methods 1–3 (pinion terms have a leading case axis);
        for ``"fem"`` ``pinion_p`` (the cracked pinion with its contact), ``tooth_p, local_p, tooth_g, local_g,
        gap`` (the FEM's healthy split: tooth + foundation, local contact, mean gap) and ``pair``.
    grid : MeshGrid
        The segments between the mesh events and their node grids.
    cracks : tuple of Crack or None
    method, points_per_mesh, n_slices : the :class:`StiffnessSettings` it was computed with
    """

    angle: np.ndarray
    km: np.ndarray
    n_pairs: np.ndarray
    pair_stiffness: np.ndarray
    contact_s: np.ndarray
    active: np.ndarray
    tooth: np.ndarray
    phase: np.ndarray
    terms: dict = field(repr=False)
    cracks: tuple = ()
    method: int | str | None = None
    system_name: str = ""
    points_per_mesh: int | None = None
    n_slices: int | None = None
    grid: MeshGrid | None = None
    sliding_sign: np.ndarray | None = None

    def single_zone(self, case: int = 0, healthy_only: bool = True):
        """Km values where one pair is in contact (optionally away from the cracked tooth)."""
        mask = self.n_pairs == 1
        if healthy_only:
            mask &= ~np.any(self.active & (self.tooth == 0), axis=1)
        return self.km[case, mask]

    def double_zone(self, case: int = 0, healthy_only: bool = True):
        """Km values where two pairs are in contact (optionally away from the cracked tooth)."""
        mask = self.n_pairs == 2
        if healthy_only:
            mask &= ~np.any(self.active & (self.tooth == 0), axis=1)
        return self.km[case, mask]

    def cracked_window(self):
        """Boolean mask of the nodes at which the cracked tooth is in contact."""
        return np.any(self.active & (self.tooth == 0), axis=1)

    def case(self, c: int) -> MeshStiffness:
        """Case ``c`` alone, for a simulation of its own (e.g. a recording at its own load).

        The per-case arrays (``km``, ``pair_stiffness``, ``cracks`` and the 2-D terms, shape (cases, phases))
        keep only row ``c``; everything else is shared.
        """
        from dataclasses import replace

        n = self.km.shape[0]
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or not 0 <= c < n:
            raise ValueError(f"case = {c!r} is outside the allowed range [0, {n - 1}]")
        sl = slice(int(c), int(c) + 1)
        terms = {k: (v[sl] if np.ndim(v) == 2 and np.shape(v)[0] == n else v) for k, v in self.terms.items()}
        cracks = (self.cracks[c],) if len(self.cracks) == n else self.cracks
        return replace(self, km=self.km[sl], pair_stiffness=self.pair_stiffness[sl], terms=terms, cracks=cracks)

    def km_at(self, angle, case: int = 0) -> np.ndarray:
        """Km (N/m) at pinion angles ``angle`` (rad).

        From the spline between the breakpoints (right-continuous at a breakpoint).
        """
        return self.grid.evaluate(self.grid.coefficients(self.km[case]), angle)


def stiffness_settings(settings=None, **changes) -> StiffnessSettings:
    """``settings`` as a :class:`StiffnessSettings` with the non-None ``changes`` applied (validated).

    ``settings``: a StiffnessSettings, anything with a ``stiffness`` attribute that is one (a
    SimulationSettings), or None (the table's defaults).
    """
    if settings is None:
        settings = StiffnessSettings()
    elif not isinstance(settings, StiffnessSettings):
        settings = getattr(settings, "stiffness", settings)
        if not isinstance(settings, StiffnessSettings):
            raise TypeError(f"settings must be a StiffnessSettings, a SimulationSettings or None, got "
                            f"{type(settings).__name__} {settings!r} (give a method as method=...)")
    changes = {k: val for k, val in changes.items() if val is not None}
    unknown = sorted(set(changes) - set(_STIFFNESS_FIELDS))
    if unknown:
        raise TypeError(f"unknown stiffness setting(s) {unknown}; fields: {list(_STIFFNESS_FIELDS)}")
    return settings.replace(**changes) if changes else settings


def mesh_stiffness(system: GearSystem, crack=None, settings: StiffnessSettings | None = None, *,
                   method=None, points_per_mesh=None, n_slices=None, driver: str | None = None) -> MeshStiffness:
    """Km over one pinion revolution for one crack (or None) or a list of cracks.

    Parameters
    ----------
    system : GearSystem
    crack : Crack, None or sequence of them
        The crack of pinion tooth 0; a list gives a batch of cases computed in one kernel call.
    settings : StiffnessSettings, SimulationSettings or None
        Method and grid (:class:`~gearbench.stiffness.StiffnessSettings`; a
        :class:`~gearbench.SimulationSettings` gives its :attr:`~gearbench.SimulationSettings.stiffness`;
        None: ``StiffnessSettings()``, the defaults of the settings table).  :data:`FINE_GRID
        <gearbench.stiffness.settings.FINE_GRID>` is the grid of the stiffness figures.
    method, points_per_mesh, n_slices : optional
        Change these fields of ``settings`` (None: keep them); see :class:`StiffnessSettings` for their
        meaning, allowed values and defaults.
    driver : {"pinion", "gear"} or None
        Override the system's driving member.
    """
    if not isinstance(system, GearSystem):
        raise TypeError(f"system must be a GearSystem, got {type(system).__name__} {system!r}")
    st = stiffness_settings(settings, method=method, points_per_mesh=points_per_mesh, n_slices=n_slices)
    method, points_per_mesh, n_slices = st.method, st.points_per_mesh, st.n_slices
    cases = as_cases(crack, "crack")
    pair = system.pair
    if driver is not None:
        v.choice("driver", driver, {"pinion", "gear"})
        from dataclasses import replace
        pair = replace(pair, driver=driver)
    n1 = pair.pinion.n_teeth
    tm, te = pair.mesh_angle, pair.engagement_angle
    grid = MeshGrid.of(pair, points_per_mesh)
    kp = pair.max_pairs
    m = grid.cycle_segments

    # one mesh cycle: node offsets, and per segment type which slots are in contact
    offs = np.array((*grid.cycle_offsets, tm))
    per = [offs[j] + (offs[j + 1] - offs[j]) * np.arange(grid.n_cells[j] + 1) / grid.n_cells[j] for j in range(m)]
    cyc_off = np.concatenate(per)                                          # (n_cyc_nodes,)
    cyc_type = np.concatenate([np.full(p.size, j) for j, p in enumerate(per)])
    mids = 0.5 * (offs[:-1] + offs[1:])
    slot = np.arange(kp)
    act_type = (mids[:, None] + slot[None, :] * tm) < te                     # (m, kp)
    s_mid = pair.engagement_position(mids[:, None] + slot[None, :] * tm)
    sign_type = np.where(act_type, np.where(s_mid >= pair.s_pitch, 1.0, -1.0), 0.0)
    cyc_phase = np.clip(cyc_off[:, None] + slot[None, :] * tm, 0.0, te)    # (n_cyc_nodes, kp)
    cyc_act = act_type[cyc_type]
    phase, pidx = np.unique(np.where(cyc_act, cyc_phase, 0.0), return_inverse=True)
    pidx = pidx.reshape(cyc_phase.shape)

    s = pair.engagement_position(phase)
    a1p, a1g = pair.load_angles_at(s)
    if method == "fem":
        from .fem_table import fem_compliances

        fc = fem_compliances(system, s, [*cases, None], n_slices)
        k_pair, k_healthy = 1.0 / fc["pair"][:-1], 1.0 / fc["pair"][-1]
        terms = {"pinion_p": 1.0 / fc["pinion"][:-1], "tooth_p": 1.0 / fc["tooth_p"], "local_p": 1.0 / fc["local_p"],
                 "tooth_g": 1.0 / fc["tooth_g"], "local_g": 1.0 / fc["local_g"],
                 "gap": np.full(phase.size, 1.0 / fc["gap"])}
    else:
        terms = _pem_terms(system, pair, cases, method, a1p, a1g, n_slices)
        k_pair, k_healthy = terms["pair"], terms["pair_healthy"]
    if not np.all(np.isfinite(k_pair)) or np.any(k_pair <= 0):
        raise FloatingPointError("non-finite or non-positive pair stiffness: check the geometry")

    # the revolution: cycle c repeats the cycle's nodes, slot k holds pinion tooth (c - k) mod N1
    n_cyc = cyc_off.size
    cycle = np.repeat(np.arange(n1), n_cyc)
    tooth = np.mod(cycle[:, None] - slot[None, :], n1)
    active = np.tile(cyc_act, (n1, 1))
    idx = np.tile(pidx, (n1, 1))
    slot_k = np.where(active[None], np.where((tooth == 0)[None], k_pair[:, idx], k_healthy[idx][None]), 0.0)
    km = slot_k.sum(axis=2)
    contact_s = np.where(active, s[idx], 0.0)
    sliding = np.tile(sign_type[cyc_type], (n1, 1))
    terms.update({"pair": k_pair, "pair_healthy": k_healthy, "alpha1_p": a1p, "alpha1_g": a1g, "s": s})
    log.debug("mesh stiffness: %d cases, %d nodes on %d segments, method %s", len(cases), grid.n_nodes,
              grid.n_segments, method)
    return MeshStiffness(angle=grid.angle, km=km, n_pairs=active.sum(axis=1), pair_stiffness=slot_k,
                         contact_s=contact_s, active=active, tooth=tooth, phase=phase, terms=terms,
                         cracks=tuple(cases), method=method, system_name=system.name,
                         points_per_mesh=points_per_mesh, n_slices=n_slices, grid=grid, sliding_sign=sliding)


def _pem_terms(system, pair, cases, method, a1p, a1g, n_slices) -> dict:
    """Potential-energy stiffness terms (N/m) of methods 1–3 at the load angles (healthy pinion last in the batch)."""
    mat = system.material
    e_mod, g_mod = mat.youngs_modulus, mat.shear_modulus
    beam_p = ToothBeam.of(pair.pinion, system.root_model, system.crack_start)
    beam_g = ToothBeam.of(pair.gear, system.root_model)      # never cracked (its crack point is unused)
    # the healthy pinion tooth is the last case of the batch, so it is computed in the same call
    tp = tooth_terms(beam_p, a1p, [*cases, None], method, e_mod, g_mod, n_slices)
    tg = tooth_terms(beam_g, a1g, [None], method, e_mod, g_mod, n_slices)
    kt_p, kt_ph = tp["tooth"][:-1], tp["tooth"][-1]
    kt_g = tg["tooth"][0]
    cf_p = fillet_compliance(pair.pinion, a1p, e_mod, system.fillet_angle, system.fillet_distance)
    cf_g = fillet_compliance(pair.gear, a1g, e_mod, system.fillet_angle, system.fillet_distance)
    c_h = hertz_compliance(pair.pinion.face_width, e_mod, mat.poisson_ratio)
    dz = tp["dz"]
    return {
        "bending_p": np.einsum("cij,i->cj", 1.0 / tp["bending"][:-1], dz),
        "shear_p": np.einsum("cij,i->cj", 1.0 / tp["shear"][:-1], dz),
        "axial_p": np.einsum("cij,i->cj", 1.0 / tp["axial"][:-1], dz),
        "tooth_p": kt_p, "fillet_p": 1.0 / cf_p, "tooth_g": kt_g, "fillet_g": 1.0 / cf_g,
        "hertz": np.full(a1p.size, 1.0 / c_h),
        "pair": 1.0 / (c_h + 1.0 / kt_p + cf_p[None, :] + 1.0 / kt_g[None, :] + cf_g[None, :]),
        "pair_healthy": 1.0 / (c_h + 1.0 / kt_ph + cf_p + 1.0 / kt_g + cf_g),
    }
