"""Belief-state maintenance policy: a grid filter on the crack state.

It acts on the posterior probability of a breakage before the next decision — the near-optimal
reference of ``gearbench/GearInspection-v0``.

It knows the environment's model (read from the environment it is bound to, exactly as the environment
simulates it): the Weibull initiation, the initial-flaw and Paris-coefficient distributions, the growth
tables of every operating point with its load peaks, the probability of detection and the operating-point
changes.  It learns the *feature likelihoods* from the tuning environment's feature bank (:meth:`fit`),
never from the bank it is evaluated on.

Filter
------
State: "no crack yet" (probability p0) or a crack of Paris coefficient C_k (``n_c`` equal-probability
quantiles of its log-normal) at depth a_d (``n_depths`` log-spaced depths from the smallest flaw to the
critical depth): P[k, d].  Each step, for the step just run:

1. replacement or breakage → the prior of a new pinion (p0 = 1);
2. growth: every (k, d) is moved by the environment's own growth tables over the step (peak then
   nominal cycles) and its mass split between the two neighbouring grid depths (linear in log depth);
   states that would have broken are dropped (no breakage was observed); an inspection step does not
   run the machine;
3. initiation: the Weibull hazard between the pinion's age before and after the step moves mass from p0
   to the initial-flaw distribution (log-normal, binned), equally over the C_k;
4. inspection: a find reveals the depth (the belief collapses onto it, keeping the C posterior of the
   depths next to it); no find multiplies P by 1 − PoD(a_d);
5. features: the likelihood of the observed feature vector at each depth, a Gaussian whose mean and
   covariance are those of the environment's draw at that depth — the bank interpolates one noise draw
   linearly between two grid depths, so the mean is interpolated and the covariance is
   (1−w)²Σ_i + w²Σ_{i+1} + w(1−w)(Σ_{i,i+1} + Σ_{i+1,i}), all estimated from the tuning bank (with
   Ledoit–Wolf shrinkage towards a scaled identity: the bank holds a finite number of draws).

Decision: p_fail = probability that the tooth breaks within the next ``lookahead`` steps if the machine
keeps running (see :meth:`BeliefState.failure_probability`).  With a long lookahead p_fail is close to the
probability that the crack in place is one that grows to breakage: a replacement only pays where that
is likely, and then it pays at once (an hour more of a doomed pinion saves little).
Replace when p_fail ≥ ``replace_threshold``; otherwise inspect when the posterior probability that an
inspection finds a crack, E[PoD(a)], is ≥ ``inspect_threshold`` (``None``: never) and the pinion has run
``inspect_gap_hours`` since the last inspection (a crack already found would otherwise be found again
and again: a second look at a known crack only tells how much it grew); otherwise keep.  The
thresholds and the lookahead are tuned on the tuning seeds like the heuristics.
"""

from __future__ import annotations

import math

import numpy as np

from gearbench.envs.gear_inspection import INSPECT, KEEP, REPLACE
from gearbench.envs.policies import Policy, register


class BeliefState(Policy):
    """Grid-filter belief over the crack; replace / inspect on the posterior breakage probability.

    Parameters
    ----------
    replace_threshold : float
        Replace when the probability of a breakage within ``lookahead`` steps reaches it, in (0, 1].
    inspect_threshold : float or None
        Inspect when the posterior probability of finding a crack reaches it; None: never inspect.
    inspect_gap_hours : float
        Operating hours between two inspections, ≥ 0.
    lookahead : int
        Steps ahead of the breakage probability, ≥ 1.
    n_c, n_depths : int
        Grid of the Paris coefficient (quantiles) and of the crack depth.
    """

    name = "belief_state"

    def __init__(self, replace_threshold: float = 0.05, inspect_threshold: float | None = None,
                 inspect_gap_hours: float = 6.0, lookahead: int = 1, n_c: int = 7, n_depths: int = 200):
        if not 0.0 < float(replace_threshold) <= 1.0:
            raise ValueError(f"replace_threshold = {replace_threshold!r} is outside the allowed range (0, 1]")
        if inspect_threshold is not None and not 0.0 < float(inspect_threshold) <= 1.0:
            raise ValueError(f"inspect_threshold = {inspect_threshold!r} is outside the allowed range (0, 1]")
        self.replace_threshold = float(replace_threshold)
        self.inspect_threshold = None if inspect_threshold is None else float(inspect_threshold)
        self.inspect_gap_hours = float(inspect_gap_hours)
        if not self.inspect_gap_hours >= 0:
            raise ValueError(f"inspect_gap_hours = {inspect_gap_hours!r} is outside the allowed range [0, inf)")
        self.lookahead = int(lookahead)
        if not 1 <= self.lookahead <= 100:
            raise ValueError(f"lookahead = {lookahead!r} is outside the allowed range [1, 100]")
        self.n_c = int(n_c)
        self.n_depths = int(n_depths)
        self._lik = None
        self._bound = None

    def params(self):
        return {"replace_threshold": self.replace_threshold, "inspect_threshold": self.inspect_threshold,
                "inspect_gap_hours": self.inspect_gap_hours,
                "lookahead": self.lookahead, "n_c": self.n_c, "n_depths": self.n_depths}

    # ------------------------------------------------------------------ learning the likelihoods
    def fit(self, env) -> BeliefState:
        """Estimate the feature distributions per operating point and bank depth from ``env``'s feature bank.

        Mean, covariance and cross-covariance of neighbouring grid depths of one draw.
        """
        e = env.unwrapped
        if getattr(e, "bank", None) is None:
            raise ValueError("belief_state.fit needs an environment of the bank fidelity (its feature bank)")
        vals = e.bank.values  # (ops, depths, draws, features)
        n = vals.shape[2]
        if n < 2 * (vals.shape[3] + 1):
            raise ValueError(f"belief_state.fit: the bank has {n} noise draws, too few to estimate the covariance "
                             f"of {vals.shape[3]} features (at least {2 * (vals.shape[3] + 1)})")
        from sklearn.covariance import ledoit_wolf_shrinkage

        mu = vals.mean(axis=2)
        x = vals - mu[:, :, None, :]
        cov = np.einsum("odjf,odjg->odfg", x, x) / (n - 1)
        cross = np.einsum("odjf,odjg->odfg", x[:, :-1], x[:, 1:]) / (n - 1)
        # Ledoit-Wolf shrinkage of every covariance towards its scaled identity (a finite bank of draws
        # otherwise gives near-singular estimates whose spurious directions make likelihood ratios explode)
        eye = np.eye(vals.shape[3])
        for o in range(vals.shape[0]):
            for d in range(vals.shape[1]):
                lam = ledoit_wolf_shrinkage(x[o, d], assume_centered=True)
                mu_d = np.trace(cov[o, d]) / len(eye)
                cov[o, d] = (1 - lam) * cov[o, d] + lam * mu_d * eye
                if d < vals.shape[1] - 1:
                    mu_x = np.trace(cross[o, d]) / len(eye)
                    cross[o, d] = (1 - lam) * cross[o, d] + lam * mu_x * eye
        self._lik = {"depths": np.array(e.bank.depths), "ops": np.array(e.bank.ops), "mu": mu, "cov": cov,
                     "cross": cross, "features": tuple(e.bank.feature_names), "key": e.bank.key}
        self._bound = None
        return self

    # ------------------------------------------------------------------ binding: the model's tables
    def bind(self, env) -> BeliefState:
        super().bind(env)
        if self._lik is None:
            raise ValueError("belief_state: call fit(tuning_env) before binding it (it needs feature likelihoods)")
        e = self.env
        lik = self._lik
        if tuple(e.features) != lik["features"]:
            raise ValueError(f"belief_state: fitted on features {lik['features']}, the environment observes "
                             f"{tuple(e.features)}")
        ops = np.array(e.operating_points, dtype=float)
        if ops.shape != lik["ops"].shape or not np.allclose(ops, lik["ops"]):
            raise ValueError("belief_state: fitted on other operating points than the environment's")
        if self._bound is not e:
            self._build_model(e)
            self._bound = e
        self._nf = len(e.features)
        return self

    def _build_model(self, e) -> None:
        from scipy.stats import norm

        g = e.growth
        K, D = self.n_c, self.n_depths
        a = np.geomspace(g.a_min, g.critical_depth, D)
        la = np.log(a)
        self._a = a
        z = norm.ppf((np.arange(K) + 0.5) / K)
        c = g.paris_c_median * np.exp(g.paris_c_log_std * z)
        # initial-flaw prior binned on log-depth cells around the grid points
        edges = np.concatenate([[-np.inf], 0.5 * (la[1:] + la[:-1]), [np.inf]])
        s = max(g.initial_depth_log_std, 1e-9)
        cdf = norm.cdf((edges - math.log(g.initial_depth_median)) / s)
        prior_a = np.diff(cdf)
        self._prior = np.outer(np.full(K, 1.0 / K), prior_a / prior_a.sum())
        step = e.step_hours
        dla = la[1] - la[0]
        horizons = [self.lookahead]
        self._lo, self._w, self._keep = [], [], []
        self._fail_h = {h: [] for h in horizons}
        for o in range(e.n_ops):
            peak, nominal = e.growth_tables(o)
            cph = e.cycles_per_hour(o)
            hp = step * e.peak_fraction
            new = np.empty((K, D))
            fail = np.zeros((K, D), dtype=bool)
            fail_h = {h: np.zeros((K, D), dtype=bool) for h in horizons}
            for k in range(K):
                cur = a.copy()
                ever = np.zeros(D, dtype=bool)
                for h in range(1, horizons[-1] + 1):
                    mid, f1 = peak.advance_many(cur, np.full(D, c[k] * cph * hp))
                    nxt, f2 = nominal.advance_many(mid, np.full(D, c[k] * cph * (step - hp)))
                    f = f1 | f2
                    if h == 1:
                        new[k], fail[k] = nxt, f
                    ever |= f
                    if h in fail_h:
                        fail_h[h][k] = ever
                    cur = np.where(f, g.critical_depth, nxt)
            u = (np.log(np.maximum(new, a[0])) - la[0]) / dla
            lo = np.clip(np.floor(u).astype(int), 0, D - 2)
            w = np.clip(u - lo, 0.0, 1.0)
            self._lo.append((np.arange(K)[:, None] * D + lo).ravel())
            self._w.append(w.ravel())
            self._keep.append((~fail).ravel().astype(float))
            for h in horizons:
                self._fail_h[h].append(fail_h[h])
        # feature likelihood per operating point at the belief depths (and the healthy gear)
        lik = self._lik
        bd = lik["depths"]
        dd = bd[1] - bd[0]
        u = np.clip(a / dd, 0.0, len(bd) - 1 - 1e-12)
        i = np.floor(u).astype(int)
        w = (u - i)[None, :, None]
        mu, cov, cross = lik["mu"], lik["cov"], lik["cross"]
        m = (1 - w) * mu[:, i] + w * mu[:, i + 1]
        w2 = w[..., None]
        xc = cross[:, i]
        cv = (1 - w2) ** 2 * cov[:, i] + w2 ** 2 * cov[:, i + 1] + w2 * (1 - w2) * (xc + np.swapaxes(xc, -1, -2))
        nf = mu.shape[-1]
        ridge = 1e-6 * np.median(np.diagonal(cov[:, 0], axis1=-2, axis2=-1)) * np.eye(nf)
        self._mean = m                                  # (ops, D, F)
        self._icov = np.linalg.inv(cv + ridge)          # (ops, D, F, F)
        self._logdet = np.linalg.slogdet(cv + ridge)[1]  # (ops, D)
        self._mean0 = mu[:, 0]
        self._icov0 = np.linalg.inv(cov[:, 0] + ridge)
        self._logdet0 = np.linalg.slogdet(cov[:, 0] + ridge)[1]
        self._op_index = {(float(s), float(t)): j for j, (s, t) in enumerate(e.operating_points)}
        self._pod = np.array([e.pod(x) for x in a])

    # ------------------------------------------------------------------ filter
    def _new_pinion(self) -> None:
        e = self.env
        if e.growth.initiation_scale_hours > 0:
            self._p0, self._P = 1.0, np.zeros((self.n_c, self.n_depths))
        else:
            self._p0, self._P = 0.0, self._prior.copy()

    def _op(self, obs) -> int:
        speed = float(obs[self.idx["speed"]]) * 60.0
        load = float(obs[self.idx["load"]])
        j = self._op_index.get((speed, load))
        if j is None:  # float32 rounding of the observation
            keys = np.array(list(self._op_index))
            j = int(np.argmin(np.abs(keys[:, 0] - speed) / keys[:, 0].max() + np.abs(keys[:, 1] - load) /
                              max(keys[:, 1].max(), 1e-9)))
        return j

    def _grow(self, op: int) -> None:
        flat = self._P.ravel() * self._keep[op]
        w = self._w[op]
        lo = self._lo[op]
        n = self.n_c * self.n_depths
        self._P = (np.bincount(lo, flat * (1 - w), n) + np.bincount(lo + 1, flat * w, n)).reshape(self._P.shape)

    def _initiate(self, age0: float, age1: float) -> None:
        g = self.env.growth
        lam, k = g.initiation_scale_hours, g.initiation_shape
        if lam <= 0 or self._p0 <= 0 or age1 <= age0:
            return
        survive = math.exp(-((age1 / lam) ** k - (age0 / lam) ** k))
        new = self._p0 * (1.0 - survive)
        self._p0 -= new
        self._P += new * self._prior

    def _features(self, obs, op: int) -> None:
        x = np.asarray(obs[:self._nf], dtype=float)
        r = x[None, :] - self._mean[op]
        ll = -0.5 * (np.einsum("df,dfg,dg->d", r, self._icov[op], r) + self._logdet[op])
        r0 = x - self._mean0[op]
        ll0 = -0.5 * (r0 @ self._icov0[op] @ r0 + self._logdet0[op])
        top = max(ll.max(), ll0)
        self._P *= np.exp(ll - top)[None, :]
        self._p0 *= math.exp(ll0 - top)

    def _inspection(self, obs) -> None:
        outcome = obs[self.idx["inspection"]]
        if outcome > 0.5:
            d = int(np.argmin(np.abs(np.log(self._a) - math.log(max(float(obs[self.idx["inspected_depth"]]),
                                                                     self._a[0])))))
            lo, hi = max(d - 2, 0), min(d + 3, self.n_depths)
            mk = self._P[:, lo:hi].sum(axis=1) + 1e-12
            self._P = np.zeros_like(self._P)
            self._P[:, d] = mk / mk.sum()
            self._p0 = 0.0
        elif outcome > -0.5:
            self._P *= (1.0 - self._pod)[None, :]

    def _normalise(self) -> None:
        total = self._p0 + self._P.sum()
        if not total > 0 or not math.isfinite(total):  # evidence the model cannot explain: restart
            self._new_pinion()
            return
        self._p0 /= total
        self._P /= total

    def failure_probability(self, op: int) -> float:
        """Posterior probability of a breakage within ``lookahead`` steps if the machine keeps running.

        At operating point ``op`` if it does not change in that time (probability (1 −
        op_change_prob)^lookahead), otherwise averaged over the operating points (each at a constant point over
        the lookahead).
        """
        stay = (1.0 - self.env.op_change_prob) ** self.lookahead
        pf = np.array([float((self._P * fh).sum()) for fh in self._fail_h[self.lookahead]])
        return stay * pf[op] + (1.0 - stay) * pf.mean()

    def find_probability(self) -> float:
        """Posterior probability that an inspection now finds a crack: E[PoD(depth)]."""
        return float((self._P.sum(axis=0) * self._pod).sum())

    def reset(self, obs, info):
        self._new_pinion()
        self._features(obs, self._op(obs))
        self._normalise()

    def act(self, obs, info) -> int:
        op = self._op(obs)
        if info:
            a = info.get("action", KEEP)
            if info.get("failed") or a == REPLACE:
                self._new_pinion()
            if a != INSPECT and not info.get("failed"):
                age1 = float(obs[self.idx["hours_since_replacement"]])
                age0 = max(age1 - float(info.get("operating_hours", 0.0)), 0.0)
                self._grow(op)
                self._initiate(age0, age1)
            if a == INSPECT:
                self._inspection(obs)
            self._features(obs, op)
            self._normalise()
        p = self.failure_probability(op)
        self.last_failure_probability = p
        if p >= self.replace_threshold:
            return REPLACE
        if (self.inspect_threshold is not None and self.find_probability() >= self.inspect_threshold
                and obs[self.idx["hours_since_inspection"]] >= self.inspect_gap_hours):
            return INSPECT
        return KEEP


def _grid() -> list[dict]:
    return [{"replace_threshold": r, "inspect_threshold": i, "lookahead": h}
            for h in (10, 30) for r in (0.2, 0.3, 0.5, 0.7) for i in (None, 0.05, 0.1, 0.2, 0.3)]


register("belief_state", BeliefState, param_grid=_grid(), kind="reference",
         description="grid filter on the crack state; acts on the posterior probability of a breakage")
