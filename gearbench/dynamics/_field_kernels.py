"""Numba kernels of the field tier: prescribed fluctuating speed, transmission error, load (private).

The integrator template of :mod:`._kernels` extended to a prescribed nominal pinion angle φ(t)
instead of ωp·t, written once here and specialised per model into ``_generated_field.py`` by
:mod:`._codegen` (the constant-speed kernels of ``_generated.py`` are not touched).

The equation integrated (the model of :mod:`gearbench.dynamics.models`, three inputs added):

    q̈ = L(t)·b − AK·q − AC·q̇ − N·am + μ·N·(f0·ax + f1·ap + f2·ag)
    N = Km(φ(t))·(δ + e(t)) + Cm·(δ̇ + ė(t)),   δ = g·q

* φ(t) = ∫ω dt, the nominal angle: Km and the friction weights are looked up at φ(t) instead of
  ωp·t.  The rigid-body speed control of the models holds the mean rotation on the prescribed
  angle (its projection takes up the inertia torque of the nominal acceleration, exactly as it takes
  up the friction loss), so the speed enters only through φ.  The gyroscopic terms of model 4 stay
  those of the nominal speed (a speed fluctuation of a few per cent changes them by as much).
* e(t): the transmission-error excitation along the line of action (m), a displacement in series with
  the mesh spring: the static transmission error of the unloaded, imperfect gears
  (Özgüven & Houser 1988, J. Sound Vib. 121(3), "Mathematical models used in gear dynamics", the
  displacement-excitation form); positive e compresses the mesh.
* L(t): the load factor multiplying the external torques b (1 = the nominal load).

Inputs are tabulated at the output samples t_k = k·dt: φ_k and ω_k, e_k and ė_k, L_k.  Between two
samples φ and e are the cubic Hermite interpolants of value and derivative, L the linear one; every
integration step lies inside one output interval (steps end at every output sample, as in the
constant-speed kernel), so inside a step the inputs are polynomials and the method keeps its order.
Mesh events: a breakpoint φ_s + 2π·rev inside the current interval is located by safeguarded Newton
iterations on the Hermite cubic (to round-off) and the step is cut there, as at constant speed.
No periodic steady state (the speed and the gear's errors are not periodic in the pinion revolution).
"""

from __future__ import annotations

import numba as nb

from .._jit import JIT_OPTIONS as _OPTS


@nb.njit(inline="always", **_OPTS)
def hermite(p0, m0, p1, m1, s):
    """Cubic Hermite interpolant on [0, 1] (value, d/ds); m0, m1 are the end slopes per unit s."""
    s2 = s * s
    s3 = s2 * s
    val = ((2.0 * s3 - 3.0 * s2 + 1.0) * p0 + (s3 - 2.0 * s2 + s) * m0 + (3.0 * s2 - 2.0 * s3) * p1
           + (s3 - s2) * m1)
    der = ((6.0 * s2 - 6.0 * s) * p0 + (3.0 * s2 - 4.0 * s + 1.0) * m0 + (6.0 * s - 6.0 * s2) * p1
           + (3.0 * s2 - 2.0 * s) * m1)
    return val, der


@nb.njit(inline="always", **_OPTS)
def crossing(p0, m0, p1, m1, target):
    """The s in [0, 1] where the increasing Hermite cubic reaches ``target`` (p0 < target <= p1).

    Newton iterations kept inside the bracket (bisection when a step leaves it), to round-off.
    """
    lo = 0.0
    hi = 1.0
    s = (target - p0) / (p1 - p0)
    for _ in range(60):
        val, der = hermite(p0, m0, p1, m1, s)
        res = val - target
        if res > 0.0:
            hi = s
        else:
            lo = s
        if abs(res) <= 1e-15 * abs(target) or hi - lo <= 1e-16:
            break
        sn = s - res / der if der > 0.0 else 0.5 * (lo + hi)
        if not (lo < sn < hi):
            sn = 0.5 * (lo + hi)
        s = sn
    return s


#: the field integrator; the placeholders are those of :data:`._kernels.TEMPLATE`
TEMPLATE = '''
@nb.njit(**_OPTS)
def integrate_field___M__(params, coef, breakpoints, n_cells, cell0s, phi, omega, te, te_rate, load, method, y0,
                          dt, n_sub, n_total, n_skip, store_idx, bound, out):
    """Fixed-step Runge–Kutta of model __NAME__ at the prescribed angle ``phi`` (see :mod:`._field_kernels`).

    ``phi``, ``omega`` (rad, rad/s), ``te``, ``te_rate`` (m, m/s), ``load`` (−) at the ``n_total``
    output samples; at most ``dt/n_sub`` per step; ``method`` 0: RK4, 1: DP5.  Writes y[store_idx]
    (positions and velocities) of samples k >= n_skip into ``out[k - n_skip]``.  Returns 0, or k + 1
    for the first output sample k whose state is non-finite or exceeds ``bound`` (then stops).
    """
    n = __N__
    m = 2 * n
    if bound.shape[0] != n or y0.shape[0] != m or params.shape[0] != __NP__ or phi.shape[0] < n_total:
        raise ValueError("integrate_field___M__: the arrays do not have the sizes of model __NAME__")
    n_seg = n_cells.shape[0]
    two_pi = breakpoints[n_seg]
__WORK__
    cs = np.array([0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 0.5])
    stage = np.empty((7, 7))
    h_nom = dt / n_sub
    ns = store_idx.shape[0]
    psi = phi[0]
__SEGMENT__
    scale = n_cells[seg] / (breakpoints[seg + 1] - breakpoints[seg])
    c0 = cell0s[seg]
    nc = n_cells[seg]
    t = 0.0
    # the inputs on the interval [t_{k-1}, t_k] (first: the one that starts at 0)
    kk = 1 if n_total > 1 else 0
    pa, ma, pb, mb = phi[0], omega[0] * dt, phi[kk], omega[kk] * dt
    ea, eda, eb, edb = te[0], te_rate[0] * dt, te[kk], te_rate[kk] * dt
    la, lb = load[0], load[kk]
    row = lookup(coef, c0, nc, (phi[0] - phi0) * scale)
    __RHS__(y, k1, p, row[0], row[1], row[2], row[3], te[0], te_rate[0], load[0])
    for k in range(n_total):
        if k > 0:
            big_t = k * dt
            t_a = (k - 1) * dt
            pa, ma, pb, mb = phi[k - 1], omega[k - 1] * dt, phi[k], omega[k] * dt
            ea, eda, eb, edb = te[k - 1], te_rate[k - 1] * dt, te[k], te_rate[k] * dt
            la, lb = load[k - 1], load[k]
            while True:
                rem = big_t - t
                if rem <= 1e-12 * dt:
                    break
                nst = math.ceil(rem / h_nom - 1e-9)
                if nst < 1:
                    nst = 1
                h = rem if nst == 1 else rem / nst
                t_ev = 1e300
                if phi1 <= pb:
                    t_ev = t_a + crossing(pa, ma, pb, mb, phi1) * dt
                land = t_ev < t + h * (1.0 + 1e-12)
                hs = t_ev - t if land else h
                if land and hs <= 1e-12 * h_nom:
                    hs = 0.0
                stepped = hs > 0.0
                if stepped:
                    # the inputs at the stage times t + c·hs (index 0 … 6: c = 0, 1/5, 3/10, 4/5, 8/9, 1, 1/2;
                    # DP5 uses 1 … 5, RK4 5 and 6, both reuse 5 at the end of the step)
                    for j in range(1 if method == 1 else 5, 6 if method == 1 else 7):
                        s = (t + cs[j] * hs - t_a) / dt
                        fv, _ = hermite(pa, ma, pb, mb, s)
                        ev, ed = hermite(ea, eda, eb, edb, s)
                        lv = la + s * (lb - la)
                        rr = lookup(coef, c0, nc, (fv - phi0) * scale)
                        stage[j, 0] = rr[0]
                        stage[j, 1] = rr[1]
                        stage[j, 2] = rr[2]
                        stage[j, 3] = rr[3]
                        stage[j, 4] = ev
                        stage[j, 5] = ed / dt
                        stage[j, 6] = lv
                    if method == 0:
                        for i in range(m):
                            tmp[i] = y[i] + 0.5 * hs * k1[i]
                        __RHS__(tmp, k2, p, stage[6, 0], stage[6, 1], stage[6, 2],
                                stage[6, 3], stage[6, 4], stage[6, 5], stage[6, 6])
                        for i in range(m):
                            tmp[i] = y[i] + 0.5 * hs * k2[i]
                        __RHS__(tmp, k3, p, stage[6, 0], stage[6, 1], stage[6, 2],
                                stage[6, 3], stage[6, 4], stage[6, 5], stage[6, 6])
                        for i in range(m):
                            tmp[i] = y[i] + hs * k3[i]
                        __RHS__(tmp, k4, p, stage[5, 0], stage[5, 1], stage[5, 2],
                                stage[5, 3], stage[5, 4], stage[5, 5], stage[5, 6])
                        for i in range(m):
                            yn[i] = y[i] + hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                    else:
                        for i in range(m):
                            tmp[i] = y[i] + hs * A21 * k1[i]
                        __RHS__(tmp, k2, p, stage[1, 0], stage[1, 1], stage[1, 2],
                                stage[1, 3], stage[1, 4], stage[1, 5], stage[1, 6])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A31 * k1[i] + A32 * k2[i])
                        __RHS__(tmp, k3, p, stage[2, 0], stage[2, 1], stage[2, 2],
                                stage[2, 3], stage[2, 4], stage[2, 5], stage[2, 6])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
                        __RHS__(tmp, k4, p, stage[3, 0], stage[3, 1], stage[3, 2],
                                stage[3, 3], stage[3, 4], stage[3, 5], stage[3, 6])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
                        __RHS__(tmp, k5, p, stage[4, 0], stage[4, 1], stage[4, 2],
                                stage[4, 3], stage[4, 4], stage[4, 5], stage[4, 6])
                        for i in range(m):
                            tmp[i] = y[i] + hs * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i]
                                                  + A65 * k5[i])
                        __RHS__(tmp, k6, p, stage[5, 0], stage[5, 1], stage[5, 2],
                                stage[5, 3], stage[5, 4], stage[5, 5], stage[5, 6])
                        for i in range(m):
                            yn[i] = y[i] + hs * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
                    __RHS__(yn, k7, p, stage[5, 0], stage[5, 1], stage[5, 2],
                            stage[5, 3], stage[5, 4], stage[5, 5], stage[5, 6])
                    for i in range(m):
                        y[i] = yn[i]
                if not land:
                    for i in range(m):
                        k1[i] = k7[i]
                    t = big_t if nst == 1 else t + hs
                    continue
                if stepped:
                    t = t_ev
                seg += 1
                if seg == n_seg:
                    seg = 0
                    rev += 1
                phi0 = breakpoints[seg] + rev * two_pi
                phi1 = breakpoints[seg + 1] + rev * two_pi
                scale = n_cells[seg] / (breakpoints[seg + 1] - breakpoints[seg])
                c0 = cell0s[seg]
                nc = n_cells[seg]
                s = (t - t_a) / dt
                fv, _ = hermite(pa, ma, pb, mb, s)
                ev, ed = hermite(ea, eda, eb, edb, s)
                row = lookup(coef, c0, nc, (fv - phi0) * scale)
                __RHS__(y, k1, p, row[0], row[1], row[2], row[3], ev, ed / dt, la + s * (lb - la))
        for i in range(n):
            if not (abs(y[i]) <= bound[i]):
                return k + 1
        if k >= n_skip:
            for i in range(ns):
                out[k - n_skip, i] = y[store_idx[i]]
    return 0


@nb.njit(parallel=True, **_OPTS)
def integrate_field_batch___M__(p, coefs, breakpoints, n_cells, cell0s, phi, omega, te, te_rate, load, method, y0s,
                                dt, n_sub, n_total, n_skip, store_idx, bounds, out, status):
    """All cases of model __NAME__ in parallel (prange over cases); te, te_rate per case (nc, n_total)."""
    for c in nb.prange(coefs.shape[0]):
        status[c] = integrate_field___M__(p, coefs[c], breakpoints, n_cells, cell0s, phi, omega, te[c],
                                          te_rate[c], load, method, y0s[c], dt, n_sub, n_total, n_skip,
                                          store_idx, bounds[c], out[c])
'''
