"""Boundary of the 2D finite-element model of a gear: teeth, root circle, bore (pure NumPy).

Frames (m): the gear centre is the origin; tooth 0, the loaded one, stands on the +y axis, so
its tooth frame is x = h (distance from the centre line, +h the loaded flank) and y = u (along
the centre line).  Tooth k stands at the angle ψ_k = 2πk/N clockwise from +y.

A tooth's outline (tooth frame, from its −h root point over the tip to its +h root point) is the
rack-generated profile of :class:`gearbench.geometry.Gear`: trochoid fillet from the root circle
to the form circle (:meth:`Gear.fillet_points`), involute from the form circle to the tip
(:meth:`Gear.profile_point`), tip circle arc.  The part of the rim outside the modelled teeth
is the root circle, so the body stays a whole ring (no cut faces and no boundary condition on
them) however few teeth are modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import Gear


@dataclass(frozen=True)
class Piece:
    """One smooth piece of boundary: a dense polyline ``xy`` (n, 2) and its name."""

    name: str
    xy: np.ndarray


def _rotate(xy, psi):
    """Rotate points (n, 2) clockwise by ψ (tooth frame of tooth k → gear frame)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.column_stack([xy[:, 0] * c + xy[:, 1] * s, -xy[:, 0] * s + xy[:, 1] * c])


def flank(gear: Gear, n_fillet: int = 801, n_involute: int = 801):
    """+h flank in the tooth frame from the root circle to the tip: (fillet (n,2), involute (n,2))."""
    hf, uf, _ = gear.fillet_points(n_fillet)
    r = np.linspace(gear.form_radius, gear.tip_radius, n_involute)
    hi, ui = gear.profile_point(r)
    return np.column_stack([hf, uf]), np.column_stack([hi, ui])


def split_fillet(fillet_xy, radius):
    """Split a fillet polyline at the point of the given radius (inserted exactly on the chord)."""
    r = np.hypot(fillet_xy[:, 0], fillet_xy[:, 1])
    if not (r[0] < radius < r[-1]):
        raise ValueError(f"crack start radius = {radius!r} m is outside the fillet "
                         f"({r[0]:.6g}, {r[-1]:.6g}) m")
    k = int(np.searchsorted(r, radius))
    f = (radius - r[k - 1]) / (r[k] - r[k - 1])
    pt = fillet_xy[k - 1] + f * (fillet_xy[k] - fillet_xy[k - 1])
    return np.vstack([fillet_xy[:k], pt]), np.vstack([pt, fillet_xy[k:]]), pt


def gear_outline(gear: Gear, teeth=None, crack_start_radius: float | None = None,
                 n_dense: int = 801) -> list[Piece]:
    """Closed outer boundary of the gear as pieces, in order (counter-clockwise seen from +z).

    teeth : iterable of int or None
        Indices k of the modelled teeth (0 = loaded, ±1 neighbours, …); None → all N teeth.
    crack_start_radius : float or None
        Split the +h fillet of tooth 0 at this radius (the crack mouth becomes a vertex).

    Pieces named ``"t0_right_fillet"``, ``"t0_right_involute"`` … identify the loaded flank.
    """
    n = gear.n_teeth
    ks = sorted({int(k) % n for k in (range(n) if teeth is None else teeth)})
    fil, inv = flank(gear, n_dense, n_dense)
    theta_root = gear.root_half_angle
    ra = gear.tip_radius
    theta_tip = math.atan2(inv[-1, 0], inv[-1, 1])
    pitch = 2 * math.pi / n
    rf = gear.root_radius
    pieces: list[Piece] = []
    # walk counter-clockwise = decreasing clockwise angle: tooth k, then the gap towards tooth k−1
    signed = sorted({(k if k <= n // 2 else k - n) for k in ks}, reverse=True)
    # walk counter-clockwise (decreasing ψ): tooth kk from its +h root point up the +h flank, over
    # the tip, down the −h flank, then the root arc to the +h root point of the next modelled tooth
    for i, kk in enumerate(signed):
        psi = kk * pitch
        mirror_fil = np.column_stack([-fil[:, 0], fil[:, 1]])[::-1]
        mirror_inv = np.column_stack([-inv[:, 0], inv[:, 1]])[::-1]
        tip = np.linspace(theta_tip, -theta_tip, max(9, n_dense // 20))
        tip_xy = np.column_stack([ra * np.sin(tip), ra * np.cos(tip)])
        if kk == 0 and crack_start_radius is not None:
            lower, upper, _ = split_fillet(fil, crack_start_radius)
            order = [("right_fillet_lower", lower), ("right_fillet_upper", upper)]
        else:
            order = [("right_fillet", fil)]
        order += [("right_involute", inv), ("tip", tip_xy), ("left_involute", mirror_inv),
                  ("left_fillet", mirror_fil)]
        for name, xy in order:
            pieces.append(Piece(f"t{kk}_{name}", _rotate(xy, psi)))
        j_next = signed[i + 1] if i + 1 < len(signed) else signed[0] - n
        a0, a1 = psi - theta_root, j_next * pitch + theta_root
        m_arc = max(3, math.ceil((a0 - a1) / (2 * math.pi) * 1440))
        ang = np.linspace(a0, a1, m_arc)
        pieces.append(Piece(f"root_{kk}", np.column_stack([rf * np.sin(ang), rf * np.cos(ang)])))
    return pieces
