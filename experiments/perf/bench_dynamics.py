"""Speed of the dynamic simulator: the seed's Paper II study, one case against SciPy, a fresh process.

    python experiments/perf/bench_dynamics.py [--reference DIR] [--out docs/dynamics/perf.txt] [--quick]

1. Paper II study: 3 scenarios (uniform, parabolic_depth, depth_and_length) × 20 cases, model 1
   (6 DOF), set A, 4 pinion revolutions at 200 kHz, mesh stiffness included, one ``simulate`` call
   per scenario with the default settings; best wall time of several repetitions after a warm-up.
2. One case (depth_and_length case 20, the same 4 revolutions) against ``scipy.integrate.solve_ivp``
   RK45 with a Python right-hand side (the same equations, Km spline and initial state:
   ``DynamicProblem.rhs``).  Both are measured against a tight reference (DOP853, rtol 1e-10, integrated
   piecewise between the mesh events, ``gearbench.testing``); RK45's rtol is lowered until its error
   is no larger than ours, and that run is timed.  "whole call": ``simulate()`` with its defaults
   (stiffness, error check, periodic steady state); "kernel alone": the integration of all 4
   revolutions at the automatic step, one core, nothing else.
3. A fresh Python process (numba cache warm) importing gearbench and running a two-case
   ``simulate()``: wall time of the whole process; for scale, a fresh process that only imports
   numba and calls one trivial cached kernel (numba's own start-up: its CPU target pulls in
   scipy.linalg when first used).

``--reference DIR``: a source tree of the recorded commit (e.g. ``git archive <commit> | tar -x -C
DIR``); items 1–3 are then measured for it too, in subprocesses with its own PYTHONPATH, alternating
with ours, and the ratios printed (the machine is shared: only ratios of the same run mean much).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

# OpenMP worker threads spin for a while after each parallel region and slow the serial one-case
# timing below on 2 cores; let them sleep instead (must be set before numba starts them).
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import numpy as np
from _common import emit, run_json, trees

SCENARIOS = ("uniform", "parabolic_depth", "depth_and_length")
FRESH = ("import time; t0 = time.perf_counter(); import gearbench as gb; "
         "from gearbench.crack import paper2_cases; "
         "gb.simulate(gb.presets.get('A'), [None, paper2_cases('depth_and_length')[19]]); "
         "print(time.perf_counter() - t0)")


NUMBA_ONLY = ("import numba, numpy as np\n"
              "@numba.njit(cache=True)\ndef f(x):\n    return x.sum()\nf(np.ones(3))\n")


def rel_err(y, ref):
    """||y − ref|| / ||ref − mean(ref)|| (relative to the vibration)."""
    return float(np.linalg.norm(y - ref) / np.linalg.norm(ref - ref.mean()))


def _auto_substeps(system, prob):
    import importlib

    sim = importlib.import_module("gearbench.dynamics.simulate")
    try:
        return sim.auto_substeps(prob)
    except TypeError:                       # the recorded commit: auto_substeps(system, prob)
        return sim.auto_substeps(system, prob)


def measure(repeats: int) -> dict:
    """Items 1–2 (without SciPy) in this process: wall times (s)."""
    import gearbench as gb
    from gearbench.crack import paper2_cases
    from gearbench.dynamics import prepare, simulate
    from gearbench.dynamics.simulate import integrate

    system = gb.presets.get("A")
    simulate(system, paper2_cases("uniform")[:2], gb.SimulationSettings(revolutions=1.2, drop_revolutions=0.1))
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for sc in SCENARIOS:
            simulate(system, paper2_cases(sc), gb.SimulationSettings(revolutions=4, fs=200e3))
        walls.append(time.perf_counter() - t0)
    crack = paper2_cases("depth_and_length")[19]
    st = gb.SimulationSettings(revolutions=4, fs=200e3)
    calls = []
    for _ in range(5 * repeats):
        t0 = time.perf_counter()
        rec = simulate(system, crack, st)[0]
        calls.append(time.perf_counter() - t0)
    prob = prepare(system, [crack], st)
    n_sub = _auto_substeps(system, prob)
    integrate(prob, n_sub, "yp", parallel=False)
    kernel = []
    for _ in range(5 * repeats):
        t0 = time.perf_counter()
        integrate(prob, n_sub, "yp", parallel=False)
        kernel.append(time.perf_counter() - t0)
    return {"paper2": min(walls), "paper2_all": walls, "call": min(calls), "kernel": min(kernel),
            "substeps": n_sub, "error_estimate": rec.provenance["error_estimate"]}


def fresh(pythonpath: str, repeats: int, code: str = FRESH) -> float:
    """Best wall time (s) of a fresh process running ``code`` from a script file (so that numba can
    cache what it defines), after one warm-up run."""
    import hashlib
    import tempfile

    script = os.path.join(tempfile.gettempdir(), f"gearbench_fresh_{hashlib.sha1(code.encode()).hexdigest()[:8]}.py")
    if not os.path.exists(script):
        with open(script, "w") as fh:
            fh.write(code.replace("; ", "\n") if code is FRESH else code)
    env = {**os.environ, "PYTHONPATH": pythonpath}
    best = float("inf")
    for k in range(repeats + 1):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, script], env=env, check=True, capture_output=True,
                       cwd=tempfile.gettempdir())
        if k:
            best = min(best, time.perf_counter() - t0)
    return best


def scipy_comparison(lines: list[str]) -> dict:
    from scipy.integrate import solve_ivp

    import gearbench as gb
    from gearbench.crack import paper2_cases
    from gearbench.dynamics import prepare, simulate
    from gearbench.dynamics.simulate import integrate
    from gearbench.testing import dop853_reference

    system = gb.presets.get("A")
    crack = paper2_cases("depth_and_length")[19]
    st = gb.SimulationSettings(revolutions=4, fs=200e3)
    prob = prepare(system, [crack], st)
    iy = prob.model.index("yp")
    t0 = time.perf_counter()
    ref = dop853_reference(prob)[:, iy]
    lines.append(f"reference DOP853 rtol 1e-10 (piecewise between the mesh events): {time.perf_counter() - t0:.1f} s")
    e_call = rel_err(simulate(system, crack, st)[0].yp, ref)
    n_sub = _auto_substeps(system, prob)
    e_kernel = rel_err(integrate(prob, n_sub, "yp", parallel=False)[0, :, 0], ref)
    target = max(e_call, e_kernel)
    f = prob.rhs(0)
    y0 = prob.y0s[0]
    t0 = time.perf_counter()
    for _ in range(2000):
        f(0.0, y0)
    lines.append(f"Python right-hand side: {(time.perf_counter() - t0) / 2000 * 1e6:.1f} µs per call")
    teval = np.arange(prob.n_total) * prob.dt
    chosen = None
    for rtol in (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9):
        t0 = time.perf_counter()
        sol = solve_ivp(f, (0.0, teval[-1]), y0, method="RK45", rtol=rtol, atol=rtol * 1e-6, t_eval=teval)
        t_sp = time.perf_counter() - t0
        e_sp = rel_err(sol.y[iy, prob.n_skip:], ref)
        lines.append(f"scipy RK45 rtol {rtol:.0e}: {t_sp:6.2f} s, {sol.nfev:7d} RHS calls, error {e_sp:.2e}")
        chosen = (rtol, t_sp, e_sp)
        if e_sp <= target:
            break
    else:
        lines.append("RK45 did not reach our accuracy: the ratios below are lower bounds")
    return {"e_call": e_call, "e_kernel": e_kernel, "rk45": chosen}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--reference", default=None, metavar="DIR",
                    help="source tree of the recorded commit to compare with in the same run")
    ap.add_argument("--out", default=None, help="also write the printed results to this file")
    ap.add_argument("--repeats", type=int, default=5, help="repetitions (the best is kept)")
    ap.add_argument("--quick", action="store_true", help="skip the SciPy comparison")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)   # used for the reference runs
    args = ap.parse_args(argv)
    if args.json:
        print(json.dumps(measure(args.repeats)))
        return 0
    import numba

    tree = trees(args.reference)
    ours_path = tree["ours"]
    res = dict.fromkeys(tree)
    fr = {k: float("inf") for k in tree}
    numba_only = float("inf")
    for _round in range(2):                 # alternate the trees, keep the best of each
        for name, path in tree.items():
            got = run_json(__file__, path, "--repeats", str(args.repeats))
            if res[name] is None:
                res[name] = got
            else:
                for key in ("paper2", "call", "kernel"):
                    res[name][key] = min(res[name][key], got[key])
            fr[name] = min(fr[name], fresh(path, 2))
        numba_only = min(numba_only, fresh(ours_path, 2, NUMBA_ONLY))
    o = res["ours"]
    lines = [f"machine: {os.cpu_count()} cores, numba threads {numba.get_num_threads()}; best of "
             f"{2 * args.repeats} (Paper II) / {10 * args.repeats} (one case) runs, trees alternated",
             "",
             "== Paper II study: 3 scenarios x 20 cases, model 1, set A, 4 revolutions at 200 kHz, stiffness "
             "included ==",
             f"ours: {o['paper2']:.3f} s (substeps {o['substeps']}, error estimate {o['error_estimate']:.2e})"]
    if "reference" in res:
        r = res["reference"]
        lines += [f"reference: {r['paper2']:.3f} s   ratio {r['paper2'] / o['paper2']:.2f}x",
                  f"acceptance (<= 0.2 s on 2 cores; the reference took 0.40-0.53 s there): ours "
                  f"{o['paper2']:.3f} s here; scaled to a reference time of 0.40 s: "
                  f"{0.40 * o['paper2'] / r['paper2']:.3f} s"]
    lines += ["", "== one case (depth_and_length case 20, 4 revolutions at 200 kHz) =="]
    lines.append(f"ours: whole simulate() call {o['call'] * 1e3:.2f} ms, kernel alone {o['kernel'] * 1e3:.2f} ms")
    if "reference" in res:
        r = res["reference"]
        lines.append(f"reference: whole call {r['call'] * 1e3:.2f} ms ({r['call'] / o['call']:.1f}x ours), "
                     f"kernel alone {r['kernel'] * 1e3:.2f} ms ({r['kernel'] / o['kernel']:.1f}x ours)")
    if not args.quick:
        sp = scipy_comparison(lines)
        rtol, t_sp, e_sp = sp["rk45"]
        lines.append(f"our error: whole call {sp['e_call']:.2e}, kernel alone {sp['e_kernel']:.2e} "
                     "(relative L2 to the vibration)")
        lines.append(f"at equal or better accuracy (RK45 rtol {rtol:.0e}, error {e_sp:.2e}): whole call "
                     f"{t_sp / o['call']:.0f}x faster (acceptance >= 500x), kernel alone {t_sp / o['kernel']:.0f}x "
                     "(acceptance >= 1500x)")
    lines += ["", "== fresh process: import gearbench and a two-case simulate() (numba cache warm) =="]
    lines.append(f"ours: {fr['ours']:.2f} s (acceptance <= 1.5 s); numba alone (import + one trivial cached "
                 f"kernel): {numba_only:.2f} s")
    if "reference" in fr:
        lines.append(f"reference: {fr['reference']:.2f} s")
    emit(lines, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
