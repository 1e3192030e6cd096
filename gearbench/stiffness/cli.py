"""``gearbench stiffness`` and ``gearbench method3``: mesh-stiffness tables and figures."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from .. import crack as C
from .. import presets
from ..plotting import save, subplots
from .mesh import DEFAULT_METHOD, mesh_stiffness, parse_method
from .settings import FINE_GRID, StiffnessSettings
from .tooth import ToothBeam


def stiffness_table(system, cracks, case_numbers, method: int, points_per_mesh: int, n_slices: int):
    """Rows of min/mean Km and the reduction of the minimum against the healthy tooth."""
    ms = mesh_stiffness(system, [None, *cracks], StiffnessSettings(method, points_per_mesh, n_slices))
    win = ms.cracked_window()
    healthy_min = ms.km[0, win].min()
    rows = []
    for i, (num, crack) in enumerate(zip(case_numbers, cracks, strict=True)):
        km = ms.km[i + 1]
        rows.append({
            "case": num, "q0_mm": crack.depth * 1e3,
            "crack_level_pct": crack.level(system.crack_reference_thickness),
            "length_mm": None if crack.length is None else crack.length * 1e3,
            "q2_mm": None if crack.end_depth is None else crack.end_depth * 1e3,
            "km_min": float(km.min()), "km_mean": float(km.mean()),
            "km_min_cracked_window": float(km[win].min()),
            "reduction_pct": float(100 * (1 - km[win].min() / healthy_min)),
        })
    return ms, rows


def plot_km(ms, labels, path, title):
    """Plot Km against pinion angle of the cracked cases (whole revolution and zoom) to ``path``."""
    fig, axes = subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [2, 1]})
    deg = np.degrees(ms.angle)
    win = ms.cracked_window()
    zoom = deg <= np.degrees(ms.angle[win].max()) + 360 / 25 * 1.5
    for i, lab in enumerate(labels):
        axes[0].plot(deg, ms.km[i + 1] / 1e8, lw=0.9, label=lab)
        axes[1].plot(deg[zoom], ms.km[i + 1][zoom] / 1e8, lw=1.2, label=lab)
    for ax in axes:
        ax.set_xlabel("pinion angle (deg)")
        ax.set_ylabel("mesh stiffness Km (1e8 N/m)")
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[1].set_title("engagement of the cracked tooth")
    axes[1].legend(fontsize=8)
    return save(fig, path)


def _cmd_stiffness(args) -> int:
    system = presets.get(args.preset)
    cracks_all = C.case_series(args.scenario, system)
    numbers = C.parse_case_numbers(args.cases, len(cracks_all))
    cracks = [cracks_all[i - 1] for i in numbers]
    ms, rows = stiffness_table(system, cracks, numbers, args.method, args.points_per_mesh, args.slices)
    if args.json:
        print(json.dumps({"preset": args.preset, "scenario": args.scenario, "method": args.method,
                          "rows": rows}, indent=2))
    else:
        print(f"preset {args.preset}, scenario {args.scenario}, method {args.method} "
              f"(Km in 1e8 N/m; reduction of the cracked-window minimum against healthy)")
        print(f"{'case':>4} {'q0 mm':>7} {'CL %':>7} {'min Km':>8} {'mean Km':>8} {'reduction %':>12}")
        for r in rows:
            print(f"{r['case']:>4} {r['q0_mm']:7.3f} {r['crack_level_pct']:7.2f} {r['km_min'] / 1e8:8.4f} "
                  f"{r['km_mean'] / 1e8:8.4f} {r['reduction_pct']:12.2f}")
    if args.plot:
        labels = [f"case {r['case']} (q0 {r['q0_mm']:.2f} mm)" for r in rows]
        path = plot_km(ms, labels, args.plot,
                       f"set {args.preset}, {args.scenario}, method {args.method}")
        if not args.json:
            print(f"figure: {path}")
    return 0


def plot_method3(system, depths_mm, path):
    """Tooth flank and the limiting lines of methods 1-3 for several crack depths."""
    beam = ToothBeam.of_system(system)
    u = np.linspace(beam.u_fix, beam.u_tip, 600)
    hx = beam.half_thickness(u)
    s_shape, p_shape = beam.profile_shape()
    fig, axes = subplots(1, len(depths_mm), figsize=(3.2 * len(depths_mm), 4.6), sharey=True)
    angle = math.radians(70)
    for ax, d in zip(np.atleast_1d(axes), depths_mm, strict=True):
        q = d * 1e-3
        hq = beam.h_crack - q * math.sin(angle)
        ut = beam.u_crack + q * math.cos(angle)
        y = (u - beam.u_fix) * 1e3
        ax.plot(hx * 1e3, y, "k", lw=1.5, label="flank (healthy)")
        ax.plot(-hx * 1e3, y, "k", lw=1.5)
        ax.axhline(0, color="grey", lw=0.5)
        ax.plot([beam.h_crack * 1e3, hq * 1e3], [(beam.u_crack - beam.u_fix) * 1e3, (ut - beam.u_fix) * 1e3], "r",
                lw=2, label="crack")
        m1 = np.where(u >= beam.u_crack, np.minimum(hx, hq), hx)
        ax.plot(m1 * 1e3, y, "b--", lw=1.2, label="method 1")
        band = (u >= beam.u_crack) & (u <= ut)
        m2 = np.where(band, np.minimum(hx, hq), hx)
        ax.plot(m2 * 1e3, y, "g:", lw=1.5, label="method 2")
        s = np.clip((u - ut) / (beam.u_tip - ut), 0, 1)
        lim = beam.h_tip + (hq - beam.h_tip) * np.interp(s, s_shape, p_shape)
        m3 = np.where(u <= ut, m1, np.minimum(hx, lim))
        ax.plot(m3 * 1e3, y, "m-", lw=1.2, label="method 3")
        ax.set_title(f"q0 = {d:g} mm (hq = {hq * 1e3:.2f} mm)", fontsize=9)
        ax.set_xlabel("distance from centre line (mm)")
        ax.set_aspect("equal")
    np.atleast_1d(axes)[0].set_ylabel("height above the fixed end (mm)")
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="upper left")
    size = (beam.h_crack - beam.h_tip) / math.sin(angle) * 1e3
    fig.suptitle(f"Effective cracked-side half thickness hx' (set {system.name} pinion, {system.root_model} beam, "
                 f"method 3 calibrated): the size of fluctuation is {size:.2f} mm")
    return save(fig, path)


def _cmd_method3(args) -> int:
    system = presets.get(args.preset)
    depths = [float(x) for x in args.depths.split(",")]
    print(f"figure: {plot_method3(system, depths, args.plot)}")
    return 0


def register(sub) -> None:
    """Add the ``stiffness`` and ``method3`` commands to the subparsers ``sub``."""
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = sub.add_parser("stiffness", help="time-varying mesh stiffness of a case series", formatter_class=fmt,
                       description="Km over one pinion revolution for cases of the preset's case series "
                                   "(gearbench.crack.case_series), by the potential energy method.")
    p.add_argument("--preset", default="A", help="gear set: A or B")
    p.add_argument("--scenario", default="depth_and_length", help=f"one of {', '.join(C.SCENARIOS)}")
    p.add_argument("--cases", default="1,10,20", help="1-based case numbers, e.g. 1,10,20 or 1-20 or all")
    p.add_argument("--method", type=parse_method, default=DEFAULT_METHOD,
                   help="cracked-tooth stiffness: fem (FEM table, the default) or PEM method 1, 2, 3")
    p.add_argument("--points-per-mesh", type=int, default=FINE_GRID.points_per_mesh,
                   help="Km grid points per mesh cycle (default: the fine grid of the figures)")
    p.add_argument("--slices", type=int, default=FINE_GRID.n_slices, help="face-width slices of a crack profile")
    p.add_argument("--plot", help="PNG path for Km against pinion angle")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_stiffness)
    q = sub.add_parser("method3", help="figure of the thickness-reduction methods (Paper III)", formatter_class=fmt,
                       description="The tooth's remaining thickness under methods 1-3 at a few crack depths.")
    q.add_argument("--preset", default="A", help="gear set: A or B")
    q.add_argument("--depths", default="0.6,1.18,1.8", help="crack depths in mm")
    q.add_argument("--plot", default="results/method3.png", help="PNG path of the figure")
    q.set_defaults(func=_cmd_method3)
