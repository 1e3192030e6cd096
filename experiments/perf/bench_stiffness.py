"""Speed of the mesh-stiffness kernel against the SciPy-quad oracle on the same work.

Work: Km over one pinion revolution of set A at 100 points per mesh cycle with 20 width slices,
for all 20 cases of a Paper II scenario (method 1, the parallel-flank root segment: the oracle has no
trochoid fillet).  The oracle (gearbench.testing: SciPy quad of
the x-form integrals per slice and load point) is timed on ``--oracle-cases`` cases and scaled
linearly to 20 (the work per case is identical, nothing is shared between cases).

The default path (``method="fem"``, the FEM-tabulated compliances) is timed on the same 20-case series of
the default system against the PEM method 1 on that system (acceptance: at most 2× its time).

    python experiments/perf/bench_stiffness.py [--scenario depth_and_length] [--oracle-cases 1] [--out FILE]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

import gearbench as gb
from gearbench import crack as C
from gearbench.stiffness import FINE_GRID
from gearbench.stiffness.tooth import ToothBeam, crack_slices
from gearbench.testing import XFormTooth


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--scenario", default="depth_and_length", help="Paper II scenario of the 20 cases")
    ap.add_argument("--oracle-cases", type=int, default=1, help="cases the oracle is timed on")
    ap.add_argument("--repeats", type=int, default=5, help="repetitions of the kernel timing (best kept)")
    ap.add_argument("--out", default=None, help="also write the printed results to this file")
    args = ap.parse_args(argv)
    # the oracle integrates the involute with the parallel-flank root segment (it has no trochoid fillet):
    # both sides run that root model, so they do the same work and must agree to rounding
    system = gb.presets.get("A").with_(root_model="parallel")
    cases = C.paper2_cases(args.scenario)
    gb.mesh_stiffness(system, cases[:2], FINE_GRID)  # JIT warm-up (compiled kernels are cached on disk)
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        ms = gb.mesh_stiffness(system, cases, method=1, points_per_mesh=100, n_slices=20)
        times.append(time.perf_counter() - t0)
    t_kernel = min(times)
    n_load = ms.phase.size

    # the default path against method 1 on the default system (trochoid beam), same work
    default = gb.presets.get("A")
    from gearbench.stiffness.mesh import DEFAULT_METHOD

    gb.mesh_stiffness(default, cases[:2], FINE_GRID, method=DEFAULT_METHOD)
    gb.mesh_stiffness(default, cases[:2], FINE_GRID, method=1)
    t_path = {}
    for m in (DEFAULT_METHOD, 1):
        tt = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            gb.mesh_stiffness(default, cases, method=m, points_per_mesh=100, n_slices=20)
            tt.append(time.perf_counter() - t0)
        t_path[m] = min(tt)
    ratio = t_path[DEFAULT_METHOD] / t_path[1]

    # oracle: pinion tooth compliance of each slice at each load point, quad
    # the oracle's crack starts at the beam's fixed end: compare the kernel on that beam (tooth_terms)
    from dataclasses import replace

    from gearbench.stiffness.tooth import tooth_terms

    beam = ToothBeam.of(system.pinion, system.root_model)
    beam = replace(beam, u_crack=beam.u_fix, h_crack=beam.h_fix)
    oracle = XFormTooth(beam)
    a1p, _ = system.pair.load_angles_at(system.pair.engagement_position(ms.phase))
    mat = system.material
    sel = cases[-args.oracle_cases:]
    hq, ut, dz = crack_slices(beam, sel, 20)
    t0 = time.perf_counter()
    kt = np.zeros((len(sel), n_load))
    for c in range(len(sel)):
        for i in range(20):
            h = None if hq[c, i] > 1 else hq[c, i]
            for j in range(n_load):
                cb, cs, ca = oracle.compliance(float(a1p[j]), mat.youngs_modulus, mat.shear_modulus, 1, h,
                                               ut[c, i])
                kt[c, j] += dz[i] / (cb + cs + ca)
    t_oracle_per_case = (time.perf_counter() - t0) / len(sel)
    t_oracle = t_oracle_per_case * len(cases)
    got = tooth_terms(beam, a1p, sel, 1, mat.youngs_modulus, mat.shear_modulus, 20)["tooth"]
    err = float(np.max(np.abs(got / kt - 1)))
    lines = [f"work: {len(cases)} cases x {n_load} load points per engagement x 20 slices "
             f"(Km on {ms.angle.size} nodes per revolution)",
             f"gearbench kernel  : {t_kernel:8.4f} s  (best of {args.repeats}, after warm-up)",
             f"SciPy quad oracle : {t_oracle:8.2f} s  (measured on {len(sel)} case(s), x{len(cases) / len(sel):g})",
             f"speed-up          : {t_oracle / t_kernel:8.0f} x",
             f"max relative difference of the tooth stiffness, kernel vs oracle: {err:.2e}",
             f"under 1 s: {t_kernel < 1.0};  at least 50x: {t_oracle / t_kernel >= 50}",
             f"default path (method {DEFAULT_METHOD!r}) on the default system: {t_path[DEFAULT_METHOD]:.4f} s; "
             f"PEM method 1 there: {t_path[1]:.4f} s; ratio {ratio:.2f} (at most 2: {ratio <= 2.0})"]
    print("\n".join(lines))
    if args.out:
        from gearbench._io import write_text

        write_text(args.out, "\n".join(lines) + "\n")
        print(f"wrote {args.out}")
    return 0 if math.isfinite(err) else 1


if __name__ == "__main__":
    sys.exit(main())
