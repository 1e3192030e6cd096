"""yp of every model over 4 pinion revolutions against SciPy solve_ivp DOP853 (rtol 1e-10).

    python experiments/dynamics_accuracy.py [--out docs/dynamics/accuracy.txt]

Same equations (``DynamicProblem.rhs``: the assembled matrices), same Km spline between the mesh events,
same initial state; the oracle (``gearbench.testing.dop853_reference``) integrates piecewise between
the mesh events.  The error is the relative L2 error of yp against the oracle's vibration (mean
removed), which is stricter than relative to yp itself; the Richardson estimate is the one
``simulate`` stores in its provenance (its accuracy control).  The test suite runs the same
comparison on shorter runs.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from perf._common import emit

import gearbench as gb
from gearbench.crack import paper2_cases
from gearbench.dynamics import prepare, simulate
from gearbench.testing import dop853_reference as oracle


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default=None, help="also write the table to this file")
    args = ap.parse_args(argv)
    a = gb.presets.get("A")
    case20 = paper2_cases("depth_and_length")[19]
    worst = 0.0
    lines = ["set A, 4 revolutions (first dropped) at 200 kHz, default settings; model 4 with the asymmetric disc",
             f"{'model':8s} {'case':8s} {'substeps':>8s} {'rel. L2 error':>14s} {'Richardson estimate':>20s} "
             f"{'oracle s':>9s}"]
    for model, ov in (("6dof", {}), ("8dof", {}), ("8to6dof", {}), ("12dof", {"support_a": 0.07, "support_b": 0.03})):
        system = a.with_(**ov)
        for name, crack in (("healthy", None), ("case 20", case20)):
            st = gb.SimulationSettings(model=model, revolutions=4.0, drop_revolutions=1.0)
            prob = prepare(system, [crack], st)
            t0 = time.perf_counter()
            ref = oracle(prob)[:, prob.model.index("yp")]
            t_or = time.perf_counter() - t0
            rec = simulate(system, [crack], st)[0]
            err = float(np.linalg.norm(rec.yp - ref) / np.linalg.norm(ref - ref.mean()))
            worst = max(worst, err)
            lines.append(f"{model:8s} {name:8s} {rec.provenance['substeps']:8d} {err:14.2e} "
                         f"{rec.provenance['error_estimate']:20.2e} {t_or:9.1f}")
    lines.append(f"largest error {worst:.2e} (acceptance: < 1e-3): {'PASS' if worst < 1e-3 else 'FAIL'}")
    emit(lines, args.out)
    return 0 if worst < 1e-3 else 1


if __name__ == "__main__":
    sys.exit(main())
