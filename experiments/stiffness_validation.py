"""Mesh stiffness of set A against every number the seed gives: a held-out check, not a target.

    python experiments/stiffness_validation.py      # prints, and writes docs/fem/against_seed.txt

The modelling choices are those closest to our FEM (gearbench/presets.py, experiments/fem_validation.py);
nothing here was tuned to the seed's numbers.

Prints: healthy single/double-zone Km; depth_and_length case 20 segment values and reduction;
Paper II Table 3 (single pair, larger gear driving); Paper III Table 4 laid out as in the seed
(methods 1-3 x cases A-D); and the sensitivity of method 3 to the shape of its limiting curve.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
from pathlib import Path

import numpy as np

import gearbench as gb
from gearbench import Crack
from gearbench import crack as C
from gearbench.stiffness import FINE_GRID
from gearbench.stiffness import tooth as tooth_mod


def segments(ms, case):
    """Km at the start and end of the three contact segments of the cracked tooth's engagement."""
    win = np.flatnonzero(ms.cracked_window())
    npairs = ms.n_pairs[win]
    cuts = np.flatnonzero(np.diff(npairs)) + 1
    out = []
    for seg in np.split(win, cuts):
        out += [ms.km[case, seg[0]], ms.km[case, seg[-1]]]
    return np.array(out)


def main() -> int:
    a = gb.presets.get("A")
    print("== healthy set A (seed: double 3.55-3.68e8, single 1.99-2.02e8 N/m) ==")
    m = gb.mesh_stiffness(a, None, FINE_GRID)
    sz, dz = m.single_zone(), m.double_zone()
    print(f"double zone {dz.min() / 1e8:.3f}-{dz.max() / 1e8:.3f}e8  ({(dz.min() / 3.55 / 1e8 - 1) * 100:+.1f} % "
          f"/ {(dz.max() / 3.68 / 1e8 - 1) * 100:+.1f} %)")
    print(f"single zone {sz.min() / 1e8:.3f}-{sz.max() / 1e8:.3f}e8  ({(sz.min() / 1.99 / 1e8 - 1) * 100:+.1f} % "
          f"/ {(sz.max() / 2.02 / 1e8 - 1) * 100:+.1f} %)")

    print("\n== depth_and_length case 20 (seed segment values 3.57 3.31 1.77 1.56 3.12 2.87e8, -21.6 %) ==")
    dl = gb.mesh_stiffness(a, [None, C.paper2_cases("depth_and_length")[19]], FINE_GRID)
    print("ours  segment values (1e8):", " ".join(f"{x / 1e8:.2f}" for x in segments(dl, 1)))
    print("ours  healthy same points :", " ".join(f"{x / 1e8:.2f}" for x in segments(dl, 0)))
    red = 100 * (1 - dl.km[1].min() / dl.single_zone(0).min())
    print(f"reduction of the single-zone minimum: {red:.1f} % (seed 21.6 %)")

    print("\n== Paper II Table 3: single tooth pair, larger gear driving, method 1 (seed code 1.57 / 1.52 / 1.38e8) ==")
    cr = [None, Crack(0.3e-3, math.radians(33)), Crack(0.66e-3, math.radians(70))]
    # the 33° crack lies outside the FEM table's angles (65-75°): this comparison runs the seed's method 1
    g = gb.mesh_stiffness(a, cr, FINE_GRID, driver="gear", method=1)
    kp = g.terms["pair"]
    seed = [1.57, 1.52, 1.38]
    print(f"{'case':24s} {'seed':>6} {'min':>6} {'mean':>6} {'max':>6} {'mean/healthy':>13} {'seed ratio':>10}")
    for c, name in enumerate(["healthy", "0.3 mm at 33 deg", "0.66 mm at 70 deg"]):
        print(f"{name:24s} {seed[c]:6.2f} {kp[c].min() / 1e8:6.2f} {kp[c].mean() / 1e8:6.2f} {kp[c].max() / 1e8:6.2f} "
              f"{kp[c].mean() / kp[0].mean():13.3f} {seed[c] / seed[0]:10.3f}")
    gp = gb.mesh_stiffness(a, cr, FINE_GRID, method=1)
    print("same pair stiffness with the pinion driving (mean, method 1):",
          " ".join(f"{x.mean() / 1e8:.3f}" for x in gp.terms["pair"]))

    print("\n== Paper III Table 4 layout: Km of each method against the healthy tooth ==")
    abcd = C.series("paper3_ABCD")
    res = {k: gb.mesh_stiffness(a, abcd, FINE_GRID, method=k) for k in (1, 2, 3)}
    w = res[1].cracked_window()
    j_last = np.flatnonzero(w)[-1]
    print("(a) change of Km against the healthy tooth at the last point of the cracked tooth's engagement")
    print(f"{'':10s}" + "".join(f"{n:>12s}" for n in ("A", "B", "C", "D")))
    for k in (1, 2, 3):
        vals = (res[k].km[:, j_last] / res[k].km[0, j_last] - 1) * 100
        print(f"method {k:<3d}" + "".join(f"{x:11.2f}%" for x in vals))
    print("(b) method k against method 1 at the most-affected point (largest method-1 reduction)")
    print(f"{'':10s}" + "".join(f"{n:>12s}" for n in ("A", "B", "C", "D")))
    for k in (2, 3):
        vals = []
        for c in range(4):
            r1 = res[1].km[c, w] / res[1].km[0, w]
            jj = np.argmin(r1)
            vals.append((res[k].km[c, w][jj] / res[1].km[c, w][jj] - 1) * 100)
        print(f"method {k:<3d}" + "".join(f"{x:11.2f}%" for x in vals))
    print("seed vs FEM at the last point: m1 -1.16 -0.29 -1.83 -5.69 %; m2 -1.16 +3.10 +9.53 +18.29 %; "
          "m3 -1.16 -0.29 -1.18 -0.44 %")

    print("\n== method 3 at D: sensitivity to the limiting curve between crack tip and tooth tip ==")
    orig = tooth_mod.ToothBeam.profile_shape
    variants = {"flank shape^γ (calibrated, default)": None, "straight chord": lambda s: 1 - s,
                "parabola, vertex at crack tip": lambda s: 1 - s ** 2,
                "parabola, vertex at tooth tip": lambda s: (1 - s) ** 2}
    try:
        for name, f in variants.items():
            if f is not None:
                tooth_mod.ToothBeam.profile_shape = (
                    lambda self, exponent=None, f=f: (np.linspace(0, 1, 2049), f(np.linspace(0, 1, 2049))))
            else:
                tooth_mod.ToothBeam.profile_shape = orig
            m3 = gb.mesh_stiffness(a, abcd, FINE_GRID, method=3)
            r = m3.km[:, w] / res[1].km[:, w] - 1
            jj = np.argmin(res[1].km[3, w] / res[1].km[0, w])
            print(f"{name:32s} D vs method 1: most-affected {r[3, jj] * 100:+.2f} %, max {r[3].max() * 100:+.2f} %;"
                  f" B max |diff| {np.abs(r[1]).max() * 100:.2f} %")
    finally:
        tooth_mod.ToothBeam.profile_shape = orig
    print("seed: method 3 about 5.5 % stiffer than method 1 at D; upper bound of any curve above the crack tip "
          "(no dead zone there) = method 2")
    return 0


if __name__ == "__main__":
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main()
    text = buf.getvalue()
    print(text, end="")
    from gearbench._io import write_text

    write_text(Path(__file__).resolve().parents[1] / "docs" / "fem" / "against_seed.txt", text)
    sys.exit(rc)
