"""Slow, obviously-correct reference implementations for the tests and the accuracy scripts.

``from gearbench.testing import ...``:

* :func:`angle_form_healthy`, :class:`XFormTooth`: the potential-energy integrals of one tooth by
  SciPy ``quad`` (independent of the numba stiffness kernel);
* :func:`dop853_reference`: the dynamic response by SciPy ``solve_ivp`` DOP853 at rtol 1e-10 on the
  NumPy right-hand side ``DynamicProblem.rhs`` (the assembled matrices, independent of the generated
  numba right-hand sides and of the integrator), integrated piecewise between the mesh events.

SciPy is imported here, at the top: this module is for tests and scripts, not the library's hot path.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq


def angle_form_healthy(gear, alpha1, E, nu):
    """Bending, shear, axial compliances (m/N, whole width) of a healthy tooth fixed at the base circle.

    The angle form of Yang & Lin / Tian (seed-facts section 3).
    """
    a2 = gear.base_half_angle
    W = gear.face_width
    c1, s1 = math.cos(alpha1), math.sin(alpha1)

    def den(a):
        return math.sin(a) + (a2 - a) * math.cos(a)

    def fb(a):
        return (3 * (1 + c1 * ((a2 - a) * math.sin(a) - math.cos(a))) ** 2 * (a2 - a) * math.cos(a)
                / (2 * E * W * den(a) ** 3))

    def fs(a):
        return 1.2 * (1 + nu) * (a2 - a) * math.cos(a) * c1 ** 2 / (E * W * den(a))

    def fa(a):
        return (a2 - a) * math.cos(a) * s1 ** 2 / (2 * E * W * den(a))

    opts = {"epsabs": 0, "epsrel": 1e-11, "limit": 200}
    return tuple(quad(f, -alpha1, a2, **opts)[0] for f in (fb, fs, fa))


class XFormTooth:
    """The x-form integrals of one slice with an explicit profile and crack limit (quad)."""

    def __init__(self, beam):
        self.beam = beam
        self.gear = beam.gear
        self.rb = self.gear.base_radius
        self.a2 = self.gear.base_half_angle

    def profile(self, alpha):
        """Involute point at load angle ``alpha``: (half thickness h, centre-line coordinate u, t·rb·cos α)."""
        t = self.a2 - alpha
        h = self.rb * (math.sin(alpha) + t * math.cos(alpha))
        u = self.rb * (math.cos(alpha) - t * math.sin(alpha))
        return h, u, self.rb * t * math.cos(alpha)

    def hx_at(self, u):
        """Healthy half thickness at centre-line coordinate u by root finding on the involute."""
        b = self.beam
        if u <= b.u_base:
            return b.h_base
        a_tip = -float(self.gear.load_angle(self.gear.tip_radius))
        a = brentq(lambda al: self.profile(al)[1] - u, a_tip - 1e-9, b.alpha_start + 1e-12, xtol=1e-15)
        return self.profile(a)[0]

    def limit(self, u, hx, method, hq, u_tip):
        """Half thickness at u limited by the crack (methods 1, 2, 3; ``hq`` None: no crack)."""
        b = self.beam
        if hq is None:
            return hx
        if method == 1:
            return min(hx, hq)
        if method == 2:
            return min(hx, hq) if b.u_fix <= u <= u_tip else hx
        if u <= u_tip:
            return min(hx, hq)
        s = (u - u_tip) / (b.u_tip - u_tip)
        p = (self.hx_at(b.u_fix + s * (b.u_tip - b.u_fix)) - b.h_tip) / (b.h_fix - b.h_tip)
        return min(hx, b.h_tip + (hq - b.h_tip) * min(max(p, 0.0), 1.0))

    def compliance(self, alpha1, E, G, method, hq=None, u_tip=None):
        """(cb, cs, ca) of a unit-width slice, m/N·m."""
        b = self.beam
        hl, ul, _ = self.profile(-alpha1)
        c1, s1 = math.cos(alpha1), math.sin(alpha1)

        def terms_at(u, hx, w):
            big_h = hx + self.limit(u, hx, method, hq, u_tip)
            x = ul - u
            return np.array([12 * (x * c1 - hl * s1) ** 2 / (E * big_h ** 3),
                             1.2 * c1 ** 2 / (G * big_h), s1 ** 2 / (E * big_h)]) * w

        out = np.zeros(3)
        opts = {"epsabs": 0, "epsrel": 1e-10, "limit": 400}
        for k in range(3):
            def f_inv(al, k=k):
                h, u, dx = self.profile(al)
                return terms_at(u, h, dx)[k]
            out[k] += quad(f_inv, -alpha1, b.alpha_start, **opts)[0]
            if b.u_fix < b.u_base:
                out[k] += quad(lambda u, k=k: terms_at(u, b.h_base, 1.0)[k], b.u_fix, b.u_base, **opts)[0]
        return out


def dop853_reference(prob, case=0, rtol=1e-10):
    """DOP853 reference solution between the mesh events; all states at the kept output samples.

    DOP853 between the mesh events (each piece on its stiffness segment, so that no jump of Km or
    of the friction weights falls inside a step); all states at the kept output samples.

    With ``prob.angle_feedback`` the events move with θp: the pieces are then the nominal ones and
    the segment follows the lookup angle, so DOP853's step control resolves the jumps itself.
    """
    t_end = (prob.n_total - 1) * prob.dt
    times, segs = prob.event_times(t_end)
    nodes = np.concatenate([[0.0], times, [t_end]])
    seg_of = np.concatenate([[0], segs])
    teval = np.arange(prob.n_total) * prob.dt
    y = prob.y0s[case].copy()
    out = np.empty((prob.n_total, y.size))
    out[0] = y
    j = 1
    for p, (a, b) in enumerate(itertools.pairwise(nodes)):
        f = prob.rhs(case, None if prob.angle_feedback else int(seg_of[p]))
        k = j
        while k < prob.n_total and teval[k] <= b:
            k += 1
        te = teval[j:k] if k > j and teval[k - 1] == b else np.concatenate([teval[j:k], [b]])
        sol = solve_ivp(f, (a, b), y, method="DOP853", rtol=rtol, atol=1e-16, t_eval=te)
        assert sol.success
        out[j:k] = sol.y.T[: k - j]
        y = sol.y[:, -1]
        j = k
    return out[prob.n_skip:]


def resampled_auroc_loop(y, score, fold, unit, drawn) -> float:
    """Fold-stratified AUROC of one unit resample by explicit pairs.

    The oracle of :class:`gearbench.bench.metrics.StratifiedAUROC`.

    ``drawn``: the units of the resample, with repeats; each draw is a copy of that unit's recordings.
    Pairs are formed inside a fold, between copies of different units or within one copy.
    """
    y, s, fold, unit = np.asarray(y, dtype=bool), np.asarray(score, dtype=float), np.asarray(fold), np.asarray(unit)
    ix = np.concatenate([np.flatnonzero(unit == u) for u in drawn])
    copy = np.concatenate([np.full(int(np.sum(unit == u)), k) for k, u in enumerate(drawn)])
    num = den = 0.0
    for f in np.unique(fold[ix]):
        m = fold[ix] == f
        pos, neg = m & y[ix], m & ~y[ix]
        sp, sn = s[ix][pos][:, None], s[ix][neg][None, :]
        up, un = unit[ix][pos][:, None], unit[ix][neg][None, :]
        cp, cn = copy[pos][:, None], copy[neg][None, :]
        keep = (up != un) | (cp == cn)
        num += float(np.sum(((sp > sn) + 0.5 * (sp == sn)) * keep))
        den += float(np.sum(keep))
    return num / den if den > 0 else math.nan
