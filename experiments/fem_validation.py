"""The finite-element reference against analytic solutions and every potential-energy variant.

    python experiments/fem_validation.py            # prints, and writes docs/fem/validation.md + PNG

Reads the cached FEM results (gearbench/data/fem/set_A.json, set_B.json, convergence.json, built by
experiments/fem_reference.py); the analytic checks and one timing solve need the ``fem`` extra.
Comparisons are of the single-pair stiffness along the path of contact (what Km is made of):
FEM pair compliance c_contact,p + c_contact,g + (1 − ν²)/(πEW) (gearbench/fem/reference.py) against
the default (the FEM table, gearbench/data/fem/table_*.json, at other contact points and depths than the ones
compared) and the PEM pair 1/Kh + 1/Ktp + 1/Kfp + 1/Ktg + 1/Kfg under each modelling choice; the cracked
comparisons for both crack starts (iso30 from gearbench/data/fem/check_*.json, base from set_*.json).
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import gearbench as gb
from gearbench._io import write_text
from gearbench.fem import reference as R
from gearbench.plotting import save, subplots
from gearbench.stiffness import FINE_GRID
from gearbench.stiffness.mesh import DEFAULT_METHOD
from gearbench.stiffness.pair import pair_terms

#: the potential-energy method 1 at the fine grid: the basis of the PEM/FEM comparisons
PEM_FINE = FINE_GRID.replace(method=1)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "fem"
ROOTS = ("parallel", "base", "trochoid")
ANGLES = ("base", "root")
DISTANCES = ("crossing", "contact")
CODE = {"parallel": "P", "base": "B", "trochoid": "T", "crossing": "x", "contact": "c", "root": "r"}


def label(rm, th, uf):
    return f"{CODE[rm]}/{ {'base': 'b', 'root': 'r'}[th]}/{CODE[uf]}"


def variant(system, **kw):
    return system.with_(**kw)


def fem_pair(data, depth=0.0, plane="strain", c_pinion=None):
    return R.pair_compliance(data, depth, plane, c_pinion=c_pinion)


def healthy_tables(name, data, out):
    system = gb.presets.get(name)
    s = np.asarray(data["cases"][0]["s"])
    k_fem = 1 / fem_pair(data)
    k_fem_stress = 1 / fem_pair(data, plane="stress")
    rows = []
    errs = {}
    for rm, th, uf in itertools.product(ROOTS, ANGLES, DISTANCES):
        sysv = variant(system, root_model=rm, fillet_angle=th, fillet_distance=uf)
        k = 1 / pair_terms(sysv, s, settings=PEM_FINE)["pair"][0]
        errs[(rm, th, uf)] = (k / k_fem - 1) * 100
    default = (system.root_model, system.fillet_angle, system.fillet_distance)
    out.append(f"\n#### Set {name}, healthy: single-pair stiffness, FEM (plane strain) and the error of each PEM "
               f"variant (%)\n")
    out.append("Variant code: root model (P parallel, B base, T trochoid) / θf (b base circle, r root circle) / "
               "u_f (x line-of-action crossing, c contact point); **bold** = default.\n")
    keys = list(errs)
    head = "| s (mm) | FEM 1e8 N/m | plane stress | " + " | ".join(
        (f"**{label(*k)}**" if k == default else label(*k)) for k in keys) + " |"
    out.append(head)
    out.append("|" + "---|" * (3 + len(keys)))
    for j in range(s.size):
        out.append(f"| {s[j] * 1e3:.3f} | {k_fem[j] / 1e8:.3f} | {(k_fem_stress[j] / k_fem[j] - 1) * 100:+.1f} % | "
                   + " | ".join(f"{errs[k][j]:+.1f}" for k in keys) + " |")
    out.append("| max abs | | | " + " | ".join(f"{np.abs(errs[k]).max():.1f}" for k in keys) + " |")
    rows.append((name, errs, default, k_fem, s))
    return errs, default, k_fem, s


STARTS = ("iso30", "base")


def fem_reference_changes(name, start):
    """{depth mm: FEM change of the pair stiffness (%) at the 16 reference points} of held-out cracks of ``start``."""
    base = R.load(f"set_{name}")
    c0 = fem_pair(base)
    if start == "base":
        return {d: (c0 / fem_pair(base, d) - 1) * 100 for d in base["inputs"]["depths_mm"]}
    chk = R.load(f"check_{name}")
    nom = R.TABLE_NOMINAL
    out = {}
    for d in chk["inputs"]["depths_mm"]:
        cp = R.case(chk, "pinion", depth_mm=d, start=nom["start_deg"], angle_deg=nom["angle_deg"])["contact_compliance"]
        out[d] = (c0 / fem_pair(base, c_pinion=cp) - 1) * 100
    return out


def model_change(system, s, crack, method):
    """Change of the pair stiffness (%) of ``crack`` under ``method`` (NaN where the method refuses the crack)."""
    try:
        c = pair_terms(system, s, [None, crack], method=method, settings=FINE_GRID)["pair"]
    except ValueError:
        return np.full(s.size, np.nan)
    return (c[0] / c[1] - 1) * 100


def crack_tables(name, out):
    """Crack-induced change of the pair stiffness: the default (FEM table) and methods 1-3 against the FEM, for
    held-out depths, both crack starts, every reference contact point."""
    system = gb.presets.get(name)
    s = np.asarray(R.load(f"set_{name}")["cases"][0]["s"])
    methods = (DEFAULT_METHOD, 1, 2, 3)
    summary = {}
    for start in STARTS:
        sy = system.with_(crack_start=start)
        fem_d = fem_reference_changes(name, start)
        out.append(f"\n#### Set {name}, cracked, start {start!r} (uniform through crack, αc = 70°, plane strain): "
                   "change of the pair stiffness against healthy (%), FEM and each model\n")
        out.append("Depths held out of the FEM table (its depths: "
                   + ", ".join(f"{d:g}" for d in R.TABLE_DEPTHS_MM[name]) + " mm; its 17 contact points are not "
                   "these 16).  — : the method refuses the crack (tip beyond the tooth centre line).\n")
        heads = [f"**{m}** (default)" if m == DEFAULT_METHOD else f"method {m}" for m in methods]
        out.append("| q0 mm | s (mm) | FEM | " + " | ".join(heads) + " |")
        out.append("|---|---|---|" + "---|" * len(methods))
        for d, df in fem_d.items():
            crack = gb.Crack(d * 1e-3)
            ch = {m: model_change(sy, s, crack, m) for m in methods}
            for m in methods:
                summary[(start, m, d)] = float(np.max(np.abs(ch[m] - df))) if np.all(np.isfinite(ch[m])) else np.nan
            for j in range(s.size):
                out.append(f"| {d:.1f} | {s[j] * 1e3:.2f} | {df[j]:+.2f} | " + " | ".join(
                    "—" if not np.isfinite(ch[m][j]) else f"{ch[m][j]:+.2f}" for m in methods) + " |")
    out.append(f"\n#### Set {name}: largest gap to the FEM's change over the 16 contact points (percentage points)\n")
    for start in STARTS:
        depths = sorted({k[2] for k in summary if k[0] == start})
        out.append(f"\nStart {start!r}:\n")
        out.append("| model | " + " | ".join(f"{d:g} mm" for d in depths) + " | max |")
        out.append("|---|" + "---|" * (len(depths) + 1))
        for m in methods:
            vals = [summary[(start, m, d)] for d in depths]
            tag = f"**{m}** (default)" if m == DEFAULT_METHOD else f"method {m}"
            out.append(f"| {tag} | " + " | ".join("—" if not np.isfinite(x) else f"{x:.2f}" for x in vals)
                       + f" | {np.nanmax(vals):.2f} |")
    return summary


def off_node_table(name, out):
    """The FEM table between its arms: start tangent and crack angle off the nodes, against FEM solutions there."""
    system = gb.presets.get(name)
    base = R.load(f"set_{name}")
    s = np.asarray(base["cases"][0]["s"])
    c0 = fem_pair(base)
    chk = R.load(f"check_{name}")
    out.append(f"\n#### Set {name}: the crack variation between the table's nodes (start tangent, angle off the "
               "nominal 30°/70°): largest gap of the default's change to the FEM (pp)\n")
    out.append("| start tangent | crack angle | q0 mm | FEM change range (%) | largest gap (pp) |")
    out.append("|---|---|---|---|---|")
    worst = 0.0
    for tau, ang, d in R.CHECK_OFF_NODE:
        cp = R.case(chk, "pinion", depth_mm=d, start=tau, angle_deg=ang)["contact_compliance"]
        df = (c0 / fem_pair(base, c_pinion=cp) - 1) * 100
        ch = model_change(system.with_(crack_start=math.radians(tau)), s, gb.Crack(d * 1e-3, math.radians(ang)),
                          DEFAULT_METHOD)
        gap = float(np.max(np.abs(ch - df)))
        worst = max(worst, gap)
        out.append(f"| {tau:g}° | {ang:g}° | {d:g} | {df.min():+.2f} … {df.max():+.2f} | {gap:.2f} |")
    return worst


def healthy_terms(name, out):
    """Each healthy term of the default and of the PEM against the FEM's split, at the 16 reference points."""
    system = gb.presets.get(name)
    data = R.load(f"set_{name}")
    s = np.asarray(data["cases"][0]["s"])
    hp, hg = R.case(data, "pinion"), R.case(data, "gear")
    fem = {"tooth_p": hp["compliance"], "local_p": hp["contact_compliance"] - hp["compliance"],
           "tooth_g": hg["compliance"], "local_g": hg["contact_compliance"] - hg["compliance"],
           "pair": fem_pair(data)}
    fem["local"] = fem["local_p"] + fem["local_g"] + (fem["pair"] - hp["contact_compliance"] - hg["contact_compliance"])
    d = pair_terms(system, s, method=DEFAULT_METHOD, settings=FINE_GRID)
    pem = pair_terms(system, s, method=1, settings=FINE_GRID)
    mine = {"tooth_p": d["tooth_p"], "local_p": d["local_p"], "tooth_g": d["tooth_g"], "local_g": d["local_g"],
            "pair": d["pair"][0], "local": d["local_p"] + d["local_g"] + d["gap"]}
    theirs = {"tooth_p": pem["tooth_p"][0] + pem["fillet_p"], "tooth_g": pem["tooth_g"] + pem["fillet_g"],
              "local": np.full(s.size, pem["hertz"]), "pair": pem["pair"][0]}
    out.append(f"\n#### Set {name}, healthy: each term against the FEM's split (compliances, largest relative "
               "error over the 16 contact points, %)\n")
    out.append("Tooth + foundation: the centre-line compliance; local contact: the patch's work-conjugate compliance "
               "minus it; the pair adds the mean-gap term (1 − ν²)/(πEW) (gearbench/fem/reference.py).  The PEM's "
               "local term is its Hertz term 4(1 − ν²)/(πEW).\n")
    out.append("| term | FEM range (1e-9 m/N) | default (FEM table) | PEM (T/r/c) |")
    out.append("|---|---|---|---|")
    errs = {}
    for key, lab in (("tooth_p", "pinion tooth + foundation"), ("local_p", "pinion local contact"),
                     ("tooth_g", "gear tooth + foundation"), ("local_g", "gear local contact"),
                     ("local", "all local contact + gap"), ("pair", "pair")):
        e = float(np.max(np.abs(mine[key] / fem[key] - 1))) * 100
        errs[key] = e
        t = f"{float(np.max(np.abs(theirs[key] / fem[key] - 1))) * 100:.1f}" if key in theirs else "—"
        out.append(f"| {lab} | {fem[key].min() * 1e9:.3f}–{fem[key].max() * 1e9:.3f} | {e:.3f} | {t} |")
    return errs


def convergence_table(out):
    data = R.load("convergence")
    out.append("\n#### Mesh convergence (set A pinion tooth, plane strain, 5 load positions): pair-side "
               "compliance c_contact relative to the finest mesh\n")
    out.append("| crack | mesh | dofs | " + " | ".join(f"s{j + 1}" for j in range(5)) + " | max abs |")
    out.append("|---|---|---|" + "---|" * 6)
    worst = {}
    for d in (0.0, 1.2):
        cases = [c for c in data["cases"] if math.isclose(c["depth_mm"], d) and c["neighbours"] is None]
        finest = max(cases, key=lambda c: c["refine"])
        ref = np.asarray(finest["contact_compliance"])
        for c in sorted(cases, key=lambda c: c["refine"]):
            e = (np.asarray(c["contact_compliance"]) / ref - 1) * 100
            out.append(f"| {'healthy' if d == 0 else f'{d} mm'} | sizes / {c['refine']:g} | {c['n_dofs']} | "
                       + " | ".join(f"{x:+.3f} %" for x in e) + f" | {np.abs(e).max():.3f} % |")
            worst[(d, c["refine"])] = np.abs(e).max()
        for c in sorted([c for c in data["cases"] if math.isclose(c["depth_mm"], d) and c["neighbours"] is not None],
                        key=lambda c: c["neighbours"]):
            e = (np.asarray(c["contact_compliance"]) / ref - 1) * 100
            out.append(f"| {'healthy' if d == 0 else f'{d} mm'} | {c['neighbours']} teeth each side | {c['n_dofs']} | "
                       + " | ".join(f"{x:+.3f} %" for x in e) + f" | {np.abs(e).max():.3f} % |")
    return worst


def analytic_checks(out):
    """Timoshenko & Goodier cantilever and the Lamé ring (see tests/test_fem.py for the same checks)."""
    try:
        from gearbench.fem import analytic
    except ModuleNotFoundError as exc:  # pragma: no cover
        out.append(f"\n(analytic checks skipped: {exc})")
        return
    out.append("\n#### Against analytic solutions\n")
    out.append("| problem | FEM | exact | error |")
    out.append("|---|---|---|---|")
    for name, fe, ex in analytic.all_checks():
        out.append(f"| {name} | {fe:.6e} | {ex:.6e} | {(fe / ex - 1) * 100:+.4f} % |")


def table4(out):
    """Paper III Table 4 layout: Km at the last point of the cracked tooth's engagement, each model against our
    FEM (uniform cracks A-D = 0, 0.6, 1.2, 1.8 mm, αc = 70°), pinion driving, for both crack starts."""
    system = gb.presets.get("A")
    pair = system.pair
    base = R.load("set_A")
    s_fem = np.asarray(base["cases"][0]["s"])
    s_last = pair.s_end
    s_other = s_last - pair.base_pitch
    cases = {"A": 0.0, "B": 0.6, "C": 1.2, "D": 1.8}
    km = {}
    out.append("\n#### Paper III Table 4 layout: Km at the last point of the cracked tooth's engagement, "
               "error against our FEM (%)\n")
    out.append("| crack start | model | A (0) | B (0.6 mm) | C (1.2 mm) | D (1.8 mm) |")
    out.append("|---|---|---|---|---|---|")
    for start in STARTS:
        sy = system.with_(crack_start=start)
        fem_d = fem_reference_changes("A", start)
        c0 = fem_pair(base)

        def fem_k(d, s, c0=c0, fem_d=fem_d):
            c = c0 if d == 0 else c0 / (1 + fem_d[d] / 100)
            return float(np.interp(s, s_fem, 1 / c))

        for m in (DEFAULT_METHOD, 1, 2, 3):
            row = []
            for c, d in cases.items():
                crack = None if d == 0 else gb.Crack(d * 1e-3)
                cp = pair_terms(sy, [s_last], [crack], method=m, settings=FINE_GRID)["pair"][0, 0]
                ch = pair_terms(sy, [s_other], method=m, settings=FINE_GRID)["pair"][0, 0]
                k = 1 / cp + 1 / ch
                kf = fem_k(d, s_last) + fem_k(0.0, s_other)
                km[(start, m, c)] = k
                km[(start, "FEM", c)] = kf
                row.append((k / kf - 1) * 100)
            tag = f"{m} (default)" if m == DEFAULT_METHOD else f"method {m}"
            out.append(f"| {start} | {tag} | " + " | ".join(f"{x:+.2f}" for x in row) + " |")
    out.append("| seed | method 1 / 2 / 3 at D | | | | −5.69 / +18.29 / −0.44 |")
    for start in STARTS:
        ch = {k: (km[(start, k, "D")] / km[(start, k, "A")] - 1) * 100 for k in ("FEM", DEFAULT_METHOD, 1, 2, 3)}
        out.append(f"\nStart {start!r}: change of Km at that point from A to D: FEM {ch['FEM']:+.2f} %, default "
                   f"{ch[DEFAULT_METHOD]:+.2f} %, method 1 {ch[1]:+.2f} %, method 2 {ch[2]:+.2f} %, method 3 "
                   f"{ch[3]:+.2f} %.  Relative to method 1 at D the FEM is "
                   f"{(km[(start, 'FEM', 'D')] / km[(start, 1, 'D')] - 1) * 100:+.2f} % and method 3 "
                   f"{(km[(start, 3, 'D')] / km[(start, 1, 'D')] - 1) * 100:+.2f} % (the seed: method 3 about "
                   "+5.5 %, from its −5.69 % and −0.44 %).")
    return km


def plot_km(path, depths_mm=(0.4, 0.8, 1.4, 2.0)):
    """Km over one pinion revolution (the cracked tooth's engagement) for 4 depths: the default (FEM table) and
    methods 1–3, set A, the same crack (iso30 start, 70°)."""
    system = gb.presets.get("A")
    cracks = [None] + [gb.Crack(d * 1e-3) for d in depths_mm]
    fig, axes = subplots(2, 2, figsize=(12, 7), sharex=True)
    styles = {DEFAULT_METHOD: ("k-", 2.0), 1: ("b--", 1.2), 2: ("g:", 1.4), 3: ("m-.", 1.2)}
    mss = {m: gb.mesh_stiffness(system, cracks, FINE_GRID, method=m) for m in styles}
    tm = system.pair.mesh_angle
    for k, (ax, d) in enumerate(zip(axes.ravel(), depths_mm, strict=True)):
        for m, (st, lw) in styles.items():
            ms = mss[m]
            win = ms.angle <= 3 * tm
            lab = "FEM table (default)" if m == DEFAULT_METHOD else f"method {m}"
            ax.plot(np.degrees(ms.angle[win]), ms.km[k + 1, win] / 1e8, st, lw=lw, label=lab)
        ms = mss[DEFAULT_METHOD]
        win = ms.angle <= 3 * tm
        ax.plot(np.degrees(ms.angle[win]), ms.km[0, win] / 1e8, color="0.6", lw=1.0, label="healthy (FEM table)")
        ax.set_title(f"set A, crack {d:g} mm (ISO 30° start, 70°)")
        ax.set_ylabel("Km (1e8 N/m)")
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("pinion angle (deg; the cracked tooth meshes from 0)")
    fig.suptitle("Mesh stiffness while the cracked tooth meshes: FEM-tabulated default against the PEM methods 1–3 "
                 "(the rest of the revolution is healthy)", fontsize=10)
    return save(fig, path)


def plot(sets, path):
    fig, axes = subplots(1, 2, figsize=(12, 4.2))
    for (name, (_errs, default, k_fem, s)), ax in zip(sets.items(), axes, strict=True):
        ax.plot(s * 1e3, k_fem / 1e8, "k-", lw=2.2, label="FEM (plane strain)")
        system = gb.presets.get(name)
        for rm, th, uf in [("parallel", "base", "crossing"), default, ("base", "root", "crossing")]:
            sysv = variant(system, root_model=rm, fillet_angle=th, fillet_distance=uf)
            k = 1 / pair_terms(sysv, s, settings=PEM_FINE)["pair"][0]
            lab = f"PEM {label(rm, th, uf)}" + (" (default)" if (rm, th, uf) == default else "")
            ax.plot(s * 1e3, k / 1e8, "--", lw=1.3, label=lab)
        ax.set_xlabel("line-of-action coordinate s (mm)")
        ax.set_ylabel("single-pair stiffness (1e8 N/m)")
        ax.set_title(f"set {name}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save(fig, path)


def bore_variant(out):
    """The bore as a variant: FEM and default PEM at the former fitted 9 mm and at the 10 mm shaft
    (set A, both gears); solved here (two small FEM runs each)."""
    try:
        from gearbench.fem.reference import reference_mesh
        from gearbench.fem.tooth import tooth_compliance
    except ModuleNotFoundError:  # pragma: no cover
        return
    out.append("\n#### The bore as a variant (set A, healthy, 8 contact points): FEM and default PEM at each bore\n")
    out.append("| bore radius | FEM pair K, min–max (1e8 N/m) | default PEM max abs error | PEM P/b/x max abs error |")
    out.append("|---|---|---|---|")
    base = gb.presets.get("A")
    for bore in (9e-3, 10e-3):
        pair = replace(base.pair, pinion=replace(base.pinion, bore_radius=bore),
                       gear=replace(base.gear, bore_radius=bore))
        sy = base.with_(pair=pair)
        s = np.linspace(pair.s_start, pair.s_end, 8)
        cp = tooth_compliance(sy, "pinion", s, mesh=reference_mesh()).contact_compliance
        cg = tooth_compliance(sy, "gear", s, mesh=reference_mesh()).contact_compliance
        mat = sy.material
        k_fem = 1 / (cp + cg + (1 - mat.poisson_ratio ** 2) / (math.pi * mat.youngs_modulus * pair.pinion.face_width))
        e_def = np.abs(1 / pair_terms(sy, s, settings=PEM_FINE)["pair"][0] / k_fem - 1).max() * 100
        old = sy.with_(root_model="parallel", fillet_angle="base", fillet_distance="crossing")
        e_old = np.abs(1 / pair_terms(old, s, settings=PEM_FINE)["pair"][0] / k_fem - 1).max() * 100
        out.append(f"| {bore * 1e3:g} mm | {k_fem.min() / 1e8:.3f}–{k_fem.max() / 1e8:.3f} | {e_def:.1f} % "
                   f"| {e_old:.1f} % |")


def timing(out):
    try:
        from gearbench.fem.tooth import MeshSettings, tooth_compliance
    except ModuleNotFoundError:  # pragma: no cover
        return
    system = gb.presets.get("A")
    t0 = time.perf_counter()
    res = tooth_compliance(system, "pinion", None, gb.Crack(1.2e-3), mesh=MeshSettings(neighbours=None),
                           n_positions=16)
    out.append(f"\nOne geometry, all 16 load positions (set A pinion, 1.2 mm crack, whole gear, "
               f"{res.n_dofs} dofs, one factorisation): {time.perf_counter() - t0:.1f} s on this machine.")


def gear_sets() -> str:
    """docs/fem/gear_sets.md: the geometry both models use."""
    from gearbench.presets import shaft_diameter

    rows = ["<!-- generated by python experiments/fem_validation.py -->",
            "| | set A pinion | set A gear | set B pinion | set B gear |", "|---|---|---|---|---|"]
    gears = []
    for name in ("A", "B"):
        sy = gb.presets.get(name)
        gears += [(sy, sy.pinion, sy.driving_torque), (sy, sy.gear, sy.load_torque)]

    def row(label, f):
        rows.append(f"| {label} | " + " | ".join(f(*x) for x in gears) + " |")

    row("teeth, module (mm), face width (mm)", lambda sy, g, t: f"{g.n_teeth}, {g.module * 1e3:g}, "
        f"{g.face_width * 1e3:g}")
    row("static torque (N m) → shaft for 40 MPa (mm)", lambda sy, g, t: f"{t:.1f} → {shaft_diameter(t) * 1e3:.1f}")
    row("bore radius (mm)", lambda sy, g, t: f"{g.bore_radius * 1e3:g}")
    row("root / base / form / tip radius (mm)", lambda sy, g, t: f"{g.root_radius * 1e3:.3f} / "
        f"{g.base_radius * 1e3:.3f} / {g.form_radius * 1e3:.3f} / {g.tip_radius * 1e3:.3f}")
    row("θf at the base circle / root circle (rad)", lambda sy, g, t: f"{g.base_half_angle:.4f} / "
        f"{g.root_half_angle:.4f}")
    row("contact ratio", lambda sy, g, t: f"{sy.pair.contact_ratio:.3f}")
    return "\n".join(rows) + "\n"


def summary(sets, cracks, terms, off, worst) -> str:
    """docs/fem/summary.md: the numbers the README quotes."""
    lines = ["<!-- generated by python experiments/fem_validation.py -->"]
    lines.append(f"- Mesh convergence (set A pinion): reference mesh within "
                 f"{max(worst[(0.0, 1.0)], worst[(1.2, 1.0)]):.2f} % of the 4× finer mesh (healthy and 1.2 mm).")
    for name in ("A", "B"):
        t = terms[name]
        lines.append(f"- Set {name}, healthy, default (FEM table, 17 points) against FEM solutions at 16 other points: "
                     f"pair within {t['pair']:.3f} %; tooth + foundation {t['tooth_p']:.3f} / {t['tooth_g']:.3f} %, "
                     f"local contact {t['local_p']:.3f} / {t['local_g']:.3f} % (pinion / gear).")
        errs, default, _, _ = sets[name]
        lines.append(f"- Set {name}, healthy, PEM ({label(*default)}): pair within "
                     f"{np.abs(errs[default]).max():.1f} % of the FEM (a compensation of its terms, "
                     "docs/fem/validation.md).")
        summ = cracks[name]
        for start in STARTS:
            depths = sorted({k[2] for k in summ if k[0] == start})
            row = {m: [summ[(start, m, d)] for d in depths] for m in (DEFAULT_METHOD, 1, 3)}
            lines.append(f"- Set {name}, cracked, start {start!r}, held-out depths "
                         + ", ".join(f"{d:g}" for d in depths) + " mm: largest gap of the pair-stiffness change "
                         "to the FEM, default " + ", ".join(f"{x:.2f}" for x in row[DEFAULT_METHOD])
                         + " pp; method 1 " + ", ".join("—" if not np.isfinite(x) else f"{x:.1f}" for x in row[1])
                         + "; method 3 " + ", ".join("—" if not np.isfinite(x) else f"{x:.1f}" for x in row[3]) + ".")
        lines.append(f"- Set {name}: start tangent and crack angle between the table's nodes: largest gap "
                     f"{off[name]:.2f} pp.")
    return "\n".join(lines) + "\n"


def main() -> int:
    out = ["<!-- generated by python experiments/fem_validation.py -->"]
    analytic_checks(out)
    worst = convergence_table(out)
    sets, terms, cracks, off = {}, {}, {}, {}
    for name in ("A", "B"):
        data = R.load(f"set_{name}")
        sets[name] = healthy_tables(name, data, out)
        terms[name] = healthy_terms(name, out)
    for name in ("A", "B"):
        cracks[name] = crack_tables(name, out)
        off[name] = off_node_table(name, out)
    t4 = ["<!-- generated by python experiments/fem_validation.py -->"]
    table4(t4)
    out += t4[1:]
    bore_variant(out)
    timing(out)
    text = "\n".join(out) + "\n"
    print(text)
    write_text(DOCS / "validation.md", text)
    write_text(DOCS / "table4.md", "\n".join(t4) + "\n")
    write_text(DOCS / "gear_sets.md", gear_sets())
    write_text(DOCS / "summary.md", summary(sets, cracks, terms, off, worst) + "\n".join(
        x for x in out if x.startswith("\nOne geometry")).strip() + "\n")
    print("figure:", plot(sets, DOCS / "fem_vs_pem.png"))
    print("figure:", plot_km(DOCS / "km_fem_vs_pem.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
