"""Convergence of the simulated indicators in the numerical parameters, and the integrator's order.

    python experiments/convergence.py [--out docs/dynamics] [--quick]

Signals: unit 0 of a dataset of set A (its bearing, damping, modulus and tooth-to-tooth stiffness
factors, as in ``gearbench.datasets``), model 1 (6 DOF), 60 N m, healthy and Paper II
depth_and_length cases 20 (q0 1.8 mm, through crack) and 6 (q0 0.4 mm, Wc 10 mm: the short crack
whose sqrt-shaped depth profile the width slices resolve slowest), 3 kept pinion revolutions after
1 dropped (the datasets' layout), at 2400
and 3000 rpm and 50 and 200 kHz, no noise.  Indicators (``gearbench.features``): raw RMS of yp,
and RMS and kurtosis of the residual signal (``gearbench.signals.residual_signal``: mean, shaft
orders and mesh harmonics removed; the tooth factors give the healthy unit a real residual, without
them it would be numerical noise only).

1. Each numerical parameter is varied alone, the others at the reference (``points_per_mesh``
   800, ``n_slices`` 80, ``rtol`` 1e-8): points per mesh 25 … 800, width slices 5 … 80, rtol of the
   error control 5e-3 … 1e-8.  Deviation (%) of each indicator from its reference value.
2. The defaults (``DatasetSpec``: points_per_mesh, n_slices; ``SimulationSettings``: rtol) against
   the fully converged reference, all at once: the acceptance is |deviation| ≤ 1 % for residual RMS
   and kurtosis of the healthy unit and case 20 in every configuration (case 6 is shown too).
3. Order of Dormand–Prince 5 (event-aligned) at 3000 rpm / 50 kHz, case 20: relative L2 error of yp
   against SciPy DOP853 (rtol 1e-10, gearbench.testing) at 2, 4, 8, 16 substeps; order = log2 of the
   error ratio of successive halvings (5 expected; 1 when the Km jumps fall inside steps).

Writes ``convergence.txt`` (the tables) and ``convergence.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

import gearbench as gb
from gearbench.crack import paper2_cases
from gearbench.datasets import DatasetSpec, make_unit, with_tooth_factors
from gearbench.dynamics import SimulationSettings, prepare, simulate
from gearbench.dynamics.simulate import integrate
from gearbench.features import kurtosis, rms
from gearbench.signals import residual_signal

PPM = (25, 50, 100, 200, 400, 800)
SLICES = (5, 10, 20, 40, 80)
RTOL = (5e-3, 1e-3, 5e-4, 1e-4, 1e-5, 1e-6, 1e-8)
REF = {"points_per_mesh": 800, "n_slices": 80, "rtol": 1e-8}
CONFIGS = ((2400.0, 50e3), (2400.0, 200e3), (3000.0, 50e3), (3000.0, 200e3))
INDICATORS = ("raw RMS", "residual RMS", "residual kurtosis")
#: deviations (%) below this are drawn at it (log axes)
FLOOR = 1e-7


def unit_system(rpm: float, fs: float):
    """Unit 0 of a dataset at ``rpm`` and 60 N m: (system, tooth factors)."""
    spec = DatasetSpec(name="convergence", scenarios=["depth_and_length"], depths_mm=[0.0, 1.8], speeds_rpm=[rpm],
                       loads_nm=[60.0], snr_db=[20.0], fs=fs)
    unit = make_unit(spec, 0)
    return unit.system(spec, rpm, 60.0), unit.tooth_factors


CASES = (("H", None), ("C20", 19), ("C6", 5))


def indicators(unit, settings) -> np.ndarray:
    """(3 cases, 3 indicators) of healthy, case 20 and case 6."""
    system, factors = unit
    series = paper2_cases("depth_and_length")
    cracks = [None if i is None else series[i] for _, i in CASES]
    ms = with_tooth_factors(gb.mesh_stiffness(system, cracks, points_per_mesh=settings.points_per_mesh,
                                              n_slices=settings.n_slices), factors)
    recs = simulate(system, cracks, settings, stiffness=ms)
    revs = round(float(settings.revolutions - settings.drop_revolutions))
    out = []
    for r in recs:
        res = residual_signal(r.yp, system.pinion.n_teeth, n_revs=revs)
        out.append([float(rms(r.yp)), float(rms(res)), float(kurtosis(res))])
    return np.array(out)


def settings_for(fs, **kw) -> SimulationSettings:
    par = {**REF, **kw}
    return SimulationSettings(revolutions=4, drop_revolutions=1, fs=fs, **par)


def order_table(quick: bool) -> tuple[list[str], list[float]]:
    from gearbench.testing import dop853_reference

    system = gb.presets.get("A").with_(speed_p=3000 * 2 * math.pi / 60)
    st = SimulationSettings(revolutions=1.2, drop_revolutions=0.2, fs=50e3, steady_state_tol=None)
    prob = prepare(system, [paper2_cases("depth_and_length")[19]], st)
    ref = dop853_reference(prob)[:, prob.model.index("yp")]
    ac = float(np.linalg.norm(ref - ref.mean()))
    lines = ["DP5 (event-aligned) against DOP853 rtol 1e-10, 3000 rpm, 50 kHz, case 20, 1.2 revolutions:",
             f"{'substeps':>9} {'rel. L2 error':>14} {'ratio':>7} {'order':>6}"]
    errs, orders = [], []
    for ns in (2, 4, 8) if quick else (2, 4, 8, 16):
        y = integrate(prob, ns, "yp", parallel=False)[0, :, 0]
        e = float(np.linalg.norm(y - ref)) / ac
        if errs:
            ratio = errs[-1] / e
            orders.append(math.log2(ratio))
            lines.append(f"{ns:9d} {e:14.3e} {ratio:7.1f} {orders[-1]:6.2f}")
        else:
            lines.append(f"{ns:9d} {e:14.3e} {'':>7} {'':>6}")
        errs.append(e)
    return lines, orders


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="docs/dynamics", help="folder of convergence.txt and convergence.png")
    ap.add_argument("--quick", action="store_true", help="fewer values (a smoke run, not for the docs)")
    args = ap.parse_args(argv)
    ppm, slices, rtols = (PPM[::2], SLICES[::2], RTOL[::3]) if args.quick else (PPM, SLICES, RTOL)
    spec_defaults = {k: DatasetSpec.model_fields[k].default for k in ("points_per_mesh", "n_slices")}
    defaults = {**spec_defaults, "rtol": SimulationSettings().rtol}
    lines = ["Indicator deviation (%) from the converged reference (points_per_mesh 800, n_slices 80, rtol 1e-8);",
             "dataset unit 0 of set A, model 1, 60 N m, 3 kept revolutions after 1 dropped, no noise;",
             "H = healthy, C20/C6 = depth_and_length case 20/6; raw = RMS of yp, res/kurt = RMS/kurtosis of the "
             "residual.",
             ""]
    sweeps = {"points_per_mesh": ppm, "n_slices": slices, "rtol": rtols}
    curves = {}
    worst_default = 0.0
    for rpm, fs in CONFIGS:
        system = unit_system(rpm, fs)
        ref = indicators(system, settings_for(fs))
        for name, values in sweeps.items():
            for val in values:
                got = indicators(system, settings_for(fs, **{name: val}))
                curves[(rpm, fs, name, val)] = 100 * (got / ref - 1)
        got = indicators(system, settings_for(fs, **defaults))
        curves[(rpm, fs, "defaults", 0)] = 100 * (got / ref - 1)
        worst_default = max(worst_default, float(np.abs(curves[(rpm, fs, "defaults", 0)][:2, 1:]).max()))
    cols = [f"{c} {i}" for c, _ in CASES for i in ("raw", "res", "kurt")]
    head = f"{'':26s}" + "".join(f"{c:>9s}" for c in cols)
    for name, values in sweeps.items():
        lines += [f"-- {name} varied, the others at the reference: largest |deviation| (%) over the four "
                  "speed/rate configurations", head]
        for val in values:
            d = np.max(np.abs([curves[(rpm, fs, name, val)] for rpm, fs in CONFIGS]), axis=0)
            lines.append(f"{f'{name} = {val:g}':26s}" + "".join(f"{x:9.1e}" for x in d.ravel()))
        lines.append("")
    lines += [f"-- the defaults together: points_per_mesh {defaults['points_per_mesh']}, n_slices "
              f"{defaults['n_slices']} (DatasetSpec), rtol {defaults['rtol']:g} (SimulationSettings): deviation (%)",
              head]
    for rpm, fs in CONFIGS:
        d = curves[(rpm, fs, "defaults", 0)]
        lines.append(f"{f'{int(rpm)} rpm, {fs / 1e3:g} kHz':26s}" + "".join(f"{x:+9.1e}" for x in d.ravel()))
    lines += [f"largest |deviation| of residual RMS and kurtosis at the defaults, healthy and case 20: "
              f"{worst_default:.4f} % (acceptance <= 1 %): {'PASS' if worst_default <= 1.0 else 'FAIL'}", ""]
    order_lines, orders = order_table(args.quick)
    lines += order_lines
    ok_order = all(o > 4.5 for o in orders)
    lines.append(f"observed orders {', '.join(f'{o:.2f}' for o in orders)} (fifth order: > 4.5): "
                 f"{'PASS' if ok_order else 'FAIL'}")
    text = "\n".join(lines) + "\n"
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from gearbench._io import write_text
    write_text(out / "convergence.txt", text)
    _plot(curves, sweeps, out / "convergence.png")
    print(f"wrote {out / 'convergence.txt'} and {out / 'convergence.png'}")
    return 0 if worst_default <= 1.0 and ok_order else 1


def _plot(curves, sweeps, path):
    from gearbench.plotting import save, subplots

    fig, axes = subplots(3, 3, figsize=(14, 10), squeeze=False)
    for col, (name, values) in enumerate(sweeps.items()):
        for row, ind in enumerate(INDICATORS):
            ax = axes[row, col]
            for rpm, fs in CONFIGS:
                for c, lab in enumerate(("healthy", "case 20", "case 6")):
                    y = [max(abs(curves[(rpm, fs, name, v)][c, row]), FLOOR) for v in values]
                    ax.loglog(values, y, marker="o", ms=3, ls=("--", "-", ":")[c],
                              label=f"{lab}, {int(rpm)} rpm, {fs / 1e3:g} kHz")
            ax.axhline(1.0, color="k", lw=0.8, ls=":")
            ax.set_xticks(values, [f"{v:g}" for v in values], minor=False)
            ax.set_xticks([], minor=True)
            ax.set_xlabel(name)
            ax.set_ylabel(f"|deviation| of {ind} (%)")
            ax.grid(alpha=0.3, which="both")
            if name == "rtol":
                ax.invert_xaxis()
    axes[0, 0].legend(fontsize=6)
    fig.suptitle("Convergence of the indicators (reference: points_per_mesh 800, n_slices 80, rtol 1e-8; "
                 f"dotted: 1 %; deviations below {FLOOR:g} % drawn at {FLOOR:g} %)")
    save(fig, path)


if __name__ == "__main__":
    sys.exit(main())
