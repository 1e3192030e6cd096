"""Belief-state reference of ``gearbench/GearFleet-v0``: a grid filter per gearbox over its crack.

It sees only what every policy sees (the observation) and knows the environment's model, read from the
:class:`~gearbench.envs.fleet.FleetModel` it is bound to exactly as the environment simulates it: the Weibull
initiation, the initial-flaw and Paris-coefficient distributions, the growth tables of every (speed, load)
with its load peaks, the probability of detection.  The *feature likelihoods* it learns from the feature bank
of the environment passed to :meth:`FleetBelief.fit` (the tuning bank), never from the bank it is evaluated
on.  It is a reference that sees what the policy sees, unlike ``fleet_true_state`` (the crack depth itself: a
clairvoyant lower bound).

Filter (per unit; the grid filter of ``belief_state`` of ``GearInspection-v0``)
----------------------------------------------------------------------------------
State: "no crack yet" (probability p0) or a crack of Paris coefficient C_k (``n_c`` equal-probability
quantiles of its log-normal) at depth a_d (``n_depths`` log-spaced depths from the smallest flaw to the
critical depth).  After each step, from the unit's observation:

1. a new pinion (its hours since replacement fell) or a broken unit → the prior of a new pinion;
2. if it ran (its hours since replacement rose): every (k, d) moved by the growth tables of the speed and
   load it ran at (peak then nominal cycles, the mass split between the two neighbouring grid depths, linear
   in log depth); states that would have broken are dropped (it did not break); then the Weibull hazard
   between the ages before and after moves mass from p0 to the initial-flaw distribution;
3. an inspection: a find collapses the belief onto the found depth (keeping the C posterior of the depths
   next to it); none multiplies by 1 − PoD(a_d);
4. the features: × the Gaussian likelihood of the observed feature vector at each depth for the (speed,
   load) it shows — mean and covariance of the bank's draws, interpolated as the bank interpolates one draw
   between two grid depths, Ledoit–Wolf-shrunk (:meth:`baselines.belief.BeliefState.fit`).

Decision (per unit): p_fail = posterior probability of a breakage within ``lookahead`` steps at full load
(at its speed if the speed stays, else averaged over the speeds).  Replace when p_fail ≥
``replace_threshold``; else run derated (lowest load) when p_fail ≥ ``derate_threshold``; else inspect when
E[PoD(a)] ≥ ``inspect_threshold`` and ``inspect_gap_hours`` have run since the last inspection; else full
load.  Thresholds and lookahead are tuned on the tuning episodes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from gearbench.envs import FLEET_ENV_ID
from gearbench.envs.degradation import CrackState
from gearbench.envs.policies import register

from .belief import BeliefState
from .fleet_policies import DERATE, FULL, INSPECT, REPLACE, FleetPolicy, _grid

_MODELS: dict = {}  # the filter's arrays by (likelihood key, model parameters, grid, lookahead), 8 at most


class _BankView:
    """What :meth:`BeliefState.fit` reads of an environment: its feature bank."""

    def __init__(self, model):
        self.bank = model.bank
        self.unwrapped = self


class FleetBelief(FleetPolicy):
    """Grid-filter belief per gearbox; replace / derate / inspect on the posterior breakage probability.

    Parameters
    ----------
    replace_threshold, derate_threshold : float
        Replace (derate) when the probability of a breakage within ``lookahead`` steps at full load reaches
        it, in (0, 1] (``derate_threshold`` > 1: never derate).
    inspect_threshold : float
        Inspect when the posterior probability of finding a crack reaches it, in (0, 1] (> 1: never).
    inspect_gap_hours : float
        Operating hours between two inspections of a unit, ≥ 0.
    lookahead : int
        Steps ahead of the breakage probability, 1..200.
    n_c, n_depths : int
        Grid of the Paris coefficient (quantiles) and of the crack depth.
    """

    name = "fleet_belief"

    def __init__(self, replace_threshold: float = 0.3, derate_threshold: float = 2.0,
                 inspect_threshold: float = 2.0, inspect_gap_hours: float = 24.0, lookahead: int = 25,
                 n_c: int = 5, n_depths: int = 120):
        for name, x in (("replace_threshold", replace_threshold), ("derate_threshold", derate_threshold),
                        ("inspect_threshold", inspect_threshold)):
            if not float(x) > 0.0:
                raise ValueError(f"{name} = {x!r} is outside the allowed range (0, inf) (> 1: never)")
        if not float(inspect_gap_hours) >= 0.0:
            raise ValueError(f"inspect_gap_hours = {inspect_gap_hours!r} is outside the allowed range [0, inf)")
        if not 1 <= int(lookahead) <= 200:
            raise ValueError(f"lookahead = {lookahead!r} is outside the allowed range 1..200")
        if not (2 <= int(n_c) <= 64 and 8 <= int(n_depths) <= 2000):
            raise ValueError(f"n_c = {n_c!r}, n_depths = {n_depths!r}: allowed 2..64 and 8..2000")
        self.replace_threshold = float(replace_threshold)
        self.derate_threshold = float(derate_threshold)
        self.inspect_threshold = float(inspect_threshold)
        self.inspect_gap_hours = float(inspect_gap_hours)
        self.lookahead, self.n_c, self.n_depths = int(lookahead), int(n_c), int(n_depths)
        self._lik = None

    def params(self):
        return {"replace_threshold": self.replace_threshold, "derate_threshold": self.derate_threshold,
                "inspect_threshold": self.inspect_threshold, "inspect_gap_hours": self.inspect_gap_hours,
                "lookahead": self.lookahead}

    def fit(self, env) -> FleetBelief:
        """Feature likelihoods from the feature bank of ``env`` (a fleet env or vector env: the tuning bank)."""
        model = (env.unwrapped if hasattr(env, "unwrapped") else env).model
        helper = BeliefState().fit(_BankView(model))
        self._lik = helper._lik
        return self

    def bind(self, env):
        super().bind(env)
        if self._lik is None:
            raise ValueError("fleet_belief: call fit(tuning_env) before binding it (it needs feature likelihoods)")
        m = self.model
        if tuple(m.features) != self._lik["features"]:
            raise ValueError(f"fleet_belief: fitted on features {self._lik['features']}, the environment observes "
                             f"{tuple(m.features)}")
        key = (self._lik["key"], m.par.tobytes(), m.stresses, m.speeds_rpm, self.n_c, self.n_depths, self.lookahead)
        if key not in _MODELS:
            if len(_MODELS) >= 8:
                _MODELS.pop(next(iter(_MODELS)))
            _MODELS[key] = _build(m, self._lik, self.n_c, self.n_depths, self.lookahead)
        self._arrays = _MODELS[key]
        self._dec = np.array([self.replace_threshold, self.derate_threshold, self.inspect_threshold,
                              self.inspect_gap_hours, m.growth.initiation_scale_hours, m.growth.initiation_shape,
                              (1.0 - m.op_change_prob) ** self.lookahead])
        nf = len(m.features)
        self._cols = np.array([nf, nf + 1, m.field("hours_since_replacement"), m.field("hours_since_inspection"),
                               m.field("inspection"), m.field("inspected_depth"), m.field("down")], dtype=np.int64)
        return self

    def start(self, n_envs):
        self._st = np.zeros((n_envs, self.n_units, 1 + self.n_c * self.n_depths))
        self._age = np.zeros((n_envs, self.n_units))
        self._fresh = np.ones(n_envs, dtype=np.bool_)
        self.summary = np.zeros((n_envs, self.n_units, 3))

    def forget(self, rows):
        self._fresh[rows] = True

    def decide(self, obs, depth):
        u = np.ascontiguousarray(self.units(obs), dtype=np.float32)
        act = np.zeros((len(obs), self.n_units), dtype=np.int64)
        _filter_and_decide(u, self._fresh, self._st, self._age, self.summary, act, self._cols,
                           self._dec, self.n_c, self.n_depths, self.model.speeds_hz, self.model.load_arr,
                           *self._arrays)
        self._fresh[:] = False
        return act


def allocate(act: np.ndarray, urgency: np.ndarray, find: np.ndarray, down: np.ndarray, on_hand: np.ndarray,
             crew_size: int) -> np.ndarray:
    """Per-unit requests → requests the crew and the spare stock can serve this step, most urgent first.

    The environment serves down units first (one crew member and one spare each), then replacements, then
    inspections, each in unit order; a request it cannot serve runs the unit at the lowest load.  Here the
    replacements kept are the ``min(crew left, spares left)`` of highest ``urgency`` (the others run derated,
    waiting); the inspections kept are the crew left's of highest ``find`` probability (the others run derated
    and ask again next step, as the environment would run them).  ``act`` (E, U) int, ``urgency``, ``find``
    (E, U), ``down`` (E, U) bool, ``on_hand`` (E,) spares on hand.
    """
    out = act.copy()
    n_down = down.sum(axis=1)
    served = np.minimum(np.minimum(n_down, crew_size), on_hand)
    crew = crew_size - served
    spares = on_hand - served
    n_e, n_u = act.shape
    rank_r = np.argsort(-np.where(act == REPLACE, urgency, -np.inf), axis=1, kind="stable")
    rank_i = np.argsort(-np.where(act == INSPECT, find, -np.inf), axis=1, kind="stable")
    rows = np.arange(n_e)
    for j in range(n_u):
        u = rank_r[:, j]
        want = act[rows, u] == REPLACE
        ok = want & (crew > 0) & (spares > 0)
        out[rows[want & ~ok], u[want & ~ok]] = DERATE
        crew = crew - ok
        spares = spares - ok
    for j in range(n_u):
        u = rank_i[:, j]
        want = act[rows, u] == INSPECT
        ok = want & (crew > 0)
        out[rows[want & ~ok], u[want & ~ok]] = DERATE
        crew = crew - ok
    return out


class FleetBeliefCoordinated(FleetBelief):
    """:class:`FleetBelief` whose per-unit requests are allocated over the fleet (:func:`allocate`).

    Replacements go to the units of highest posterior breakage probability, inspections to those of highest
    probability of a find, within what the crew and the spare stock can serve this step; the per-unit
    thresholds are those of :class:`FleetBelief` (tuned on the tuning episodes).
    """

    name = "fleet_belief_coordinated"

    def decide(self, obs, depth):
        act = super().decide(obs, depth)
        u = self.units(obs)
        down = u[:, :, self.f["down"]] > 0.5
        # spares at the step: those on hand plus the one whose timer ends now (the stock's timers count down
        # at the start of the step; only the nearest arrival is observed, so with several spares due at once
        # the others are not counted)
        on_hand = np.rint(obs[:, -3]).astype(np.int64) + (np.rint(obs[:, -2]) == 1)
        return allocate(act, self.summary[:, :, 0], self.summary[:, :, 1], down, on_hand, self.model.crew_size)


def _build(m, lik, n_c: int, n_depths: int, lookahead: int) -> tuple:
    """The filter's arrays: grid, PoD, prior, growth moves per (speed, load), breakage within the lookahead."""
    from scipy.stats import norm

    g = m.growth
    K, D = n_c, n_depths
    a = np.geomspace(g.a_min, g.critical_depth, D)
    la = np.log(a)
    c = g.paris_c_median * np.exp(g.paris_c_log_std * norm.ppf((np.arange(K) + 0.5) / K))
    edges = np.concatenate([[-np.inf], 0.5 * (la[1:] + la[:-1]), [np.inf]])
    prior_a = np.diff(norm.cdf((edges - math.log(g.initial_depth_median)) / max(g.initial_depth_log_std, 1e-9)))
    prior = np.outer(np.full(K, 1.0 / K), prior_a / prior_a.sum()).ravel()
    st = CrackState(g, None, m.tables)
    n_l = len(m.loads)
    tables = [st.table(s) for s in m.stresses]
    hours = m.step_hours
    dla = la[1] - la[0]

    def one_step(depths, kc, s, lvl, run=hours):
        cc = c[kc] * m.cph[s]
        mid, f1 = tables[n_l + lvl].advance_many(depths, np.full(depths.shape, cc * run * m.peak_fraction))
        nxt, f2 = tables[lvl].advance_many(mid, np.full(depths.shape, cc * (run - run * m.peak_fraction)))
        return np.where(f1 | f2, g.critical_depth, nxt), f1 | f2

    def move(new, f, k, lo_, w_, keep_, row):
        x = (np.log(np.maximum(new, a[0])) - la[0]) / dla
        i = np.clip(np.floor(x).astype(int), 0, D - 2)
        lo_[row, k * D:(k + 1) * D] = k * D + i
        w_[row, k * D:(k + 1) * D] = np.clip(x - i, 0.0, 1.0)
        keep_[row, k * D:(k + 1) * D] = ~f

    n_s = len(m.speeds_rpm)
    lo = np.zeros((n_s * n_l, K * D), dtype=np.int64)
    w = np.zeros((n_s * n_l, K * D))
    keep = np.zeros((n_s * n_l, K * D))
    fail_h = np.zeros((n_s, K * D))
    full = int(m.action_load[0])
    # the run after a partial-step inspection (full load, step_hours − inspection_hours), per speed
    lo_i = np.zeros((n_s, K * D), dtype=np.int64)
    w_i = np.zeros((n_s, K * D))
    keep_i = np.ones((n_s, K * D))
    rest = hours - m.inspection_hours
    for s in range(n_s):
        if rest > 0.0:
            for k in range(K):
                move(*one_step(a, k, s, full, rest), k, lo_i, w_i, keep_i, s)
        for lvl in range(n_l):
            op = s * n_l + lvl
            for k in range(K):
                new, f = one_step(a, k, s, lvl)
                move(new, f, k, lo, w, keep, op)
                if lvl == full:  # breakage within the lookahead at full load
                    cur, ever = new, f.copy()
                    for _ in range(lookahead - 1):
                        cur, f2 = one_step(cur, k, s, lvl)
                        ever |= f2
                    fail_h[s, k * D:(k + 1) * D] = ever
    # feature likelihoods per bank operating point (speed, load) at the belief depths and healthy
    bd = lik["depths"]
    dd = bd[1] - bd[0]
    x = np.clip(a / dd, 0.0, len(bd) - 1 - 1e-12)
    i = np.floor(x).astype(int)
    wt = (x - i)[None, :, None]
    mu, cov, cross = lik["mu"], lik["cov"], lik["cross"]
    mean = (1 - wt) * mu[:, i] + wt * mu[:, i + 1]
    w2 = wt[..., None]
    xc = cross[:, i]
    cv = (1 - w2) ** 2 * cov[:, i] + w2 ** 2 * cov[:, i + 1] + w2 * (1 - w2) * (xc + np.swapaxes(xc, -1, -2))
    nf = mu.shape[-1]
    ridge = 1e-6 * np.median(np.diagonal(cov[:, 0], axis1=-2, axis2=-1)) * np.eye(nf)
    pod = np.where(a > 0, 1.0 / (1.0 + (a / m.pod_a50) ** (-1.0 / m.pod_beta)), 0.0)
    return (a, la, pod, prior, lo, w, keep, fail_h, fail_h.mean(axis=0), np.ascontiguousarray(mean),
            np.ascontiguousarray(np.linalg.inv(cv + ridge)), np.ascontiguousarray(np.linalg.slogdet(cv + ridge)[1]),
            np.ascontiguousarray(mu[:, 0]), np.ascontiguousarray(np.linalg.inv(cov[:, 0] + ridge)),
            np.ascontiguousarray(np.linalg.slogdet(cov[:, 0] + ridge)[1]), lo_i, w_i, keep_i)


@njit(cache=True, nogil=True)
def _nearest(x, grid):
    best, dist = 0, np.inf
    for i in range(grid.size):
        d = abs(np.float64(x) - grid[i])
        if d < dist:
            best, dist = i, d
    return best


@njit(cache=True, nogil=True)
def _prior(st, prior, has_initiation):
    if has_initiation:
        st[0] = 1.0
        st[1:] = 0.0
    else:
        st[0] = 0.0
        st[1:] = prior


@njit(cache=True, nogil=True)
def _inspection_update(st, outcome, found, a, la, pod, n_c, n_d, buf):
    """Inspection evidence on a unit's belief ``st`` (outcome −1: none).

    A find (outcome 1) collapses the belief onto the found depth, keeping the C posterior of the depths next
    to it; nothing found (0) multiplies by 1 − PoD(a).
    """
    if outcome > 0.5:
        target = math.log(max(found, a[0]))
        d = 0
        for i in range(n_d):
            if abs(la[i] - target) < abs(la[d] - target):
                d = i
        lo_d, hi_d = max(d - 2, 0), min(d + 3, n_d)
        tot = 0.0
        for k in range(n_c):
            mk = 1e-12
            for i in range(lo_d, hi_d):
                mk += st[1 + k * n_d + i]
            buf[k] = mk
            tot += mk
        st[:] = 0.0
        for k in range(n_c):
            st[1 + k * n_d + d] = buf[k] / tot
    elif outcome > -0.5:
        for k in range(n_c):
            for i in range(n_d):
                st[1 + k * n_d + i] *= 1.0 - pod[i]


@njit(cache=True, nogil=True)
def _filter_and_decide(units, fresh, states, ages, summary, act, cols, dec, n_c, n_d, speeds_hz, loads, a, la, pod,
                       prior, lo, w, keep, fail_h, fail_mean, mean, icov, logdet, mean0, icov0, logdet0, lo_i, w_i,
                       keep_i):
    """Update every unit's belief with its newest observation, then write its action (see the module doc)."""
    n_e, n_u = units.shape[0], units.shape[1]
    nf = mean.shape[2]
    n_l = loads.size
    lam, shape, stay = dec[4], dec[5], dec[6]
    n = n_c * n_d
    buf = np.zeros(n)
    ll = np.zeros(n_d)
    r = np.zeros(nf)
    for e in range(n_e):
        for u in range(n_u):
            st = states[e, u]
            ob = units[e, u]
            age = np.float64(ob[cols[2]])
            s = _nearest(ob[cols[0]], speeds_hz)
            lvl = _nearest(ob[cols[1]], loads)
            op = s * n_l + lvl
            outcome = ob[cols[4]]
            restart = fresh[e] or ob[cols[6]] > 0.5 or age < ages[e, u]
            # a partial-step inspection (it ran after it): the inspection saw the depth before the run
            first = outcome > -0.5 and not restart and age > ages[e, u]  # (nothing found: a find stops it)
            if restart:
                _prior(st, prior, lam > 0)
            if first:
                _inspection_update(st, outcome, np.float64(ob[cols[5]]), a, la, pod, n_c, n_d, buf)
            if not restart and age > ages[e, u]:
                for i in range(n):  # growth over the step run (no breakage seen: broken states dropped)
                    buf[i] = 0.0
                for i in range(n):
                    if first:
                        x, j, wi = st[1 + i] * keep_i[s, i], lo_i[s, i], w_i[s, i]
                    else:
                        x, j, wi = st[1 + i] * keep[op, i], lo[op, i], w[op, i]
                    buf[j] += x * (1.0 - wi)
                    buf[j + 1] += x * wi
                for i in range(n):
                    st[1 + i] = buf[i]
                a0, a1 = ages[e, u], age
                if lam > 0 and st[0] > 0:  # Weibull initiation between the two ages
                    new = st[0] * (1.0 - math.exp(-((a1 / lam) ** shape - (a0 / lam) ** shape)))
                    st[0] -= new
                    for i in range(n):
                        st[1 + i] += new * prior[i]
            ages[e, u] = age
            if not first and not fresh[e]:
                _inspection_update(st, outcome, np.float64(ob[cols[5]]), a, la, pod, n_c, n_d, buf)
            # feature likelihood at every depth and healthy
            for i in range(n_d):
                q = 0.0
                for f in range(nf):
                    r[f] = np.float64(ob[f]) - mean[op, i, f]
                for f in range(nf):
                    acc = 0.0
                    for g in range(nf):
                        acc += icov[op, i, f, g] * r[g]
                    q += r[f] * acc
                ll[i] = -0.5 * (q + logdet[op, i])
            q = 0.0
            for f in range(nf):
                r[f] = np.float64(ob[f]) - mean0[op, f]
            for f in range(nf):
                acc = 0.0
                for g in range(nf):
                    acc += icov0[op, f, g] * r[g]
                q += r[f] * acc
            ll0 = -0.5 * (q + logdet0[op])
            top = max(ll.max(), ll0)
            for i in range(n_d):
                x = math.exp(ll[i] - top)
                for k in range(n_c):
                    st[1 + k * n_d + i] *= x
            st[0] *= math.exp(ll0 - top)
            tot = st.sum()
            if not (tot > 0 and np.isfinite(tot)):  # evidence the model cannot explain: restart
                _prior(st, prior, lam > 0)
                tot = st.sum()
            st /= tot
            # decision
            here, avg, find, depth = 0.0, 0.0, 0.0, 0.0
            for i in range(n):
                here += st[1 + i] * fail_h[s, i]
                avg += st[1 + i] * fail_mean[i]
                find += st[1 + i] * pod[i % n_d]
                depth += st[1 + i] * a[i % n_d]
            p = stay * here + (1.0 - stay) * avg
            summary[e, u, 0] = p
            summary[e, u, 1] = find
            summary[e, u, 2] = depth
            if ob[cols[6]] > 0.5:
                act[e, u] = FULL
            elif p >= dec[0]:
                act[e, u] = REPLACE
            elif p >= dec[1]:
                act[e, u] = DERATE
            elif find >= dec[2] and ob[cols[3]] >= dec[3]:
                act[e, u] = INSPECT
            else:
                act[e, u] = FULL


NEVER = 2.0
#: Tuning grid (probabilities, steps, hours).
PARAM_GRID = _grid(replace_threshold=(0.1, 0.2, 0.35, 0.5), derate_threshold=(0.1, NEVER),
                   inspect_threshold=(0.05, 0.1, 0.2, NEVER), inspect_gap_hours=(24.0,), lookahead=(6,))

#: Tuning grid of the coordinated reference: the inspection thresholds reach lower and the gaps shorter (an
#: inspection request no longer takes the crew from a more urgent unit, so cheaper evidence can be asked for),
#: and the breakage probability may look as far ahead as the spare lead time (24 steps: a find is then
#: replaced at once instead of when its breakage is near).
COORDINATED_GRID = _grid(replace_threshold=(0.2, 0.35), derate_threshold=(0.1, NEVER),
                         inspect_threshold=(0.02, 0.05), inspect_gap_hours=(8.0, 24.0), lookahead=(6, 24))
#: Tuning grid of ``fleet_belief`` on ``GearFleet-v1``: its inspections cost a quarter of a v0 one's
#: stand-still and find shallower cracks, so lower inspection thresholds and shorter gaps are in reach.
V1_GRID = _grid(replace_threshold=(0.2, 0.35, 0.5), derate_threshold=(0.1, NEVER),
                inspect_threshold=(0.01, 0.02, 0.05), inspect_gap_hours=(8.0, 24.0), lookahead=(6,))

register("fleet_belief", FleetBelief, param_grid=PARAM_GRID, env=FLEET_ENV_ID, kind="reference",
         description="grid filter per gearbox on the features; acts on the posterior breakage probability")
register("fleet_belief_coordinated", FleetBeliefCoordinated, param_grid=COORDINATED_GRID, env=FLEET_ENV_ID,
         kind="reference", description="fleet_belief with the crew and spares allocated to the most urgent units")
