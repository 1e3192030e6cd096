"""The finite-element reference against analytic solutions and every potential-energy variant.

    python experiments/fem_validation.py            # prints, and writes docs/fem/validation.md + PNG

Reads the cached FEM results (data/fem/set_A.json, set_B.json, convergence.json, built by
experiments/fem_reference.py); the analytic checks and one timing solve need the ``fem`` extra.
Comparisons are of the single-pair stiffness along the path of contact (what Km is made of):
FEM pair compliance c_contact,p + c_contact,g + (1 − ν²)/(πEW) (gearbench/fem/reference.py) against
the PEM pair 1/Kh + 1/Ktp + 1/Kfp + 1/Ktg + 1/Kfg under each modelling choice.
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
from gearbench.stiffness.mesh import DEFAULT_METHOD
from gearbench.stiffness.pair import pair_terms

DOCS = Path(__file__).resolve().parents[1] / "docs" / "fem"
ROOTS = ("parallel", "base", "trochoid")
ANGLES = ("base", "root")
DISTANCES = ("crossing", "contact")
CODE = {"parallel": "P", "base": "B", "trochoid": "T", "crossing": "x", "contact": "c", "root": "r"}


def label(rm, th, uf):
    return f"{CODE[rm]}/{ {'base': 'b', 'root': 'r'}[th]}/{CODE[uf]}"


def variant(system, **kw):
    return system.with_(**kw)


def fem_pair(data, depth=0.0, plane="strain"):
    return R.pair_compliance(data, depth, plane)


def healthy_tables(name, data, out):
    system = gb.presets.get(name)
    s = np.asarray(data["cases"][0]["s"])
    k_fem = 1 / fem_pair(data)
    k_fem_stress = 1 / fem_pair(data, plane="stress")
    rows = []
    errs = {}
    for rm, th, uf in itertools.product(ROOTS, ANGLES, DISTANCES):
        sysv = variant(system, root_model=rm, fillet_angle=th, fillet_distance=uf)
        k = 1 / pair_terms(sysv, s)["pair"][0]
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


def crack_tables(name, data, out):
    system = gb.presets.get(name)
    s = np.asarray(data["cases"][0]["s"])
    depths = data["inputs"]["depths_mm"]
    c0 = fem_pair(data)
    variants = list(itertools.product(ROOTS, ("root", "base"), (1, 2, 3)))
    default = (system.root_model, system.crack_start)
    summary = {v: [] for v in variants}
    out.append(f"\n#### Set {name}, cracked (uniform through crack, αc = 70°, start on the fillet at the base "
               "circle in the FEM): change of the pair stiffness against healthy (%)\n")
    out.append("Columns: FEM, then the PEM with the default θf/u_f and each root model (P, B, T) / crack start "
               "(r fixed end, b base circle) / method (1–3); **bold** = default root model and start.\n")
    head = "| q0 mm | s (mm) | FEM | " + " | ".join(
        (f"**{CODE[rm]}/{cs[0]}/m{m}**" if (rm, cs) == default else f"{CODE[rm]}/{cs[0]}/m{m}")
        for rm, cs, m in variants) + " |"
    out.append(head)
    out.append("|" + "---|" * (3 + len(variants)))
    fem_d = {}
    pem_d = {}
    for d in depths:
        crack = gb.Crack(d * 1e-3)
        d_fem = (c0 / fem_pair(data, d) - 1) * 100
        fem_d[d] = d_fem
        for rm, cs, m in variants:
            sysv = variant(system, root_model=rm, crack_start=cs)
            try:
                c = pair_terms(sysv, s, [None, crack], method=m)["pair"]
                dp = (c[0] / c[1] - 1) * 100
            except ValueError:
                dp = np.full(s.size, np.nan)
            pem_d[(d, rm, cs, m)] = dp
            summary[(rm, cs, m)].append(np.nanmax(np.abs(dp - d_fem)) if np.all(np.isfinite(dp)) else np.nan)
        for j in range(s.size):
            out.append(f"| {d:.1f} | {s[j] * 1e3:.2f} | {d_fem[j]:+.1f} | " + " | ".join(
                f"{pem_d[(d, rm, cs, m)][j]:+.1f}" for rm, cs, m in variants) + " |")
    out.append("\nLargest difference from the FEM's change over the path of contact (percentage points):\n")
    out.append("| variant | " + " | ".join(f"{d:.1f} mm" for d in depths) + " | max |")
    out.append("|---|" + "---|" * (len(depths) + 1))
    for v in variants:
        vals = summary[v]
        tag = f"{CODE[v[0]]}/{v[1][0]}/m{v[2]}"
        tag = f"**{tag}**" if (v[0], v[1]) == default else tag
        out.append(f"| {tag} | " + " | ".join("—" if not np.isfinite(x) else f"{x:.1f}" for x in vals)
                   + f" | {np.nanmax(vals):.1f} |")
    return fem_d, pem_d, summary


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


def table4(data, out):
    """Paper III Table 4 layout: Km at the last point of the cracked tooth's engagement, each method
    against our FEM (uniform cracks A-D = 0, 0.6, 1.2, 1.8 mm), pinion driving."""
    system = gb.presets.get("A")
    pair = system.pair
    s_fem = np.asarray(data["cases"][0]["s"])
    s_last = pair.s_end
    s_other = s_last - pair.base_pitch
    cases = {"A": 0.0, "B": 0.6, "C": 1.2, "D": 1.8}

    def fem_k(d, s):
        return float(np.interp(s, s_fem, 1 / fem_pair(data, d)))

    out.append("\n#### Paper III Table 4 layout: Km at the last point of the cracked tooth's engagement, "
               "error against our FEM (%)\n")
    out.append("| method | A (0) | B (0.6 mm) | C (1.2 mm) | D (1.8 mm) |")
    out.append("|---|---|---|---|---|")
    km = {}
    for m in (1, 2, 3):
        row = []
        for c, d in cases.items():
            crack = None if d == 0 else gb.Crack(d * 1e-3)
            cp = pair_terms(system, [s_last], [crack], method=m)["pair"][0, 0]
            ch = pair_terms(system, [s_other])["pair"][0, 0]
            k = 1 / cp + 1 / ch
            kf = fem_k(d, s_last) + fem_k(0.0, s_other)
            km[(m, c)] = k
            km[("fem", c)] = kf
            row.append((k / kf - 1) * 100)
        out.append(f"| method {m} | " + " | ".join(f"{x:+.2f}" for x in row) + " |")
    out.append("| seed, method 1 / 2 / 3 at D | | | | −5.69 / +18.29 / −0.44 |")
    ch = {k: (km[(k, "D")] / km[(k, "A")] - 1) * 100 for k in (1, 2, 3, "fem")}
    out.append(f"\nChange of Km at that point from A to D: FEM {ch['fem']:+.2f} %, method 1 {ch[1]:+.2f} %, "
               f"method 2 {ch[2]:+.2f} %, method 3 {ch[3]:+.2f} %.  Relative to method 1 at D the FEM is "
               f"{(km[('fem', 'D')] / km[(1, 'D')] - 1) * 100:+.2f} % and method 3 (calibrated) "
               f"{(km[(3, 'D')] / km[(1, 'D')] - 1) * 100:+.2f} % (the seed: method 3 about +5.5 %, from its "
               "−5.69 % and −0.44 %).")
    return km


def plot(sets, path):
    fig, axes = subplots(1, 2, figsize=(12, 4.2))
    for (name, (_errs, default, k_fem, s)), ax in zip(sets.items(), axes, strict=True):
        ax.plot(s * 1e3, k_fem / 1e8, "k-", lw=2.2, label="FEM (plane strain)")
        system = gb.presets.get(name)
        for rm, th, uf in [("parallel", "base", "crossing"), default, ("base", "root", "crossing")]:
            sysv = variant(system, root_model=rm, fillet_angle=th, fillet_distance=uf)
            k = 1 / pair_terms(sysv, s)["pair"][0]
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
        e_def = np.abs(1 / pair_terms(sy, s)["pair"][0] / k_fem - 1).max() * 100
        old = sy.with_(root_model="parallel", fillet_angle="base", fillet_distance="crossing")
        e_old = np.abs(1 / pair_terms(old, s)["pair"][0] / k_fem - 1).max() * 100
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


def summary(sets, cracks, km4, worst) -> str:
    """docs/fem/summary.md: the numbers the README quotes."""
    lines = ["<!-- generated by python experiments/fem_validation.py -->"]
    lines.append(f"- Mesh convergence (set A pinion): reference mesh within "
                 f"{max(worst[(0.0, 1.0)], worst[(1.2, 1.0)]):.2f} % of the 4× finer mesh (healthy and 1.2 mm).")
    for name, (errs, default, _, _) in sets.items():
        e = np.abs(errs[default]).max()
        best = min(errs, key=lambda k: np.abs(errs[k]).max())
        lines.append(f"- Set {name}, healthy: default PEM ({label(*default)}) within {e:.1f} % of the FEM pair "
                     f"stiffness at all 16 contact points; the closest variant is {label(*best)} "
                     f"({np.abs(errs[best]).max():.1f} %); the former default P/b/x "
                     f"{np.abs(errs[('parallel', 'base', 'crossing')]).max():.1f} %.")
    for name, (fem_d, _pem_d, summ) in cracks.items():
        sy = gb.presets.get(name)
        dv = next(v for v in summ if (v[0], v[1]) == (sy.root_model, sy.crack_start) and v[2] == DEFAULT_METHOD)
        best = min(summ, key=lambda v: np.nanmax(summ[v]))
        lines.append(f"- Set {name}, cracked: default (method {DEFAULT_METHOD}) differs from the FEM's stiffness "
                     "change by at most "
                     + ", ".join(f"{x:.1f}" for x in summ[dv]) + " percentage points at "
                     + ", ".join(f"{d:g}" for d in sorted(fem_d)) + f" mm; best variant {CODE[best[0]]}/{best[1][0]}/"
                     f"m{best[2]} (max {np.nanmax(summ[best]):.1f} pp).")
    return "\n".join(lines) + "\n"


def main() -> int:
    out = ["<!-- generated by python experiments/fem_validation.py -->"]
    analytic_checks(out)
    worst = convergence_table(out)
    sets = {}
    for name in ("A", "B"):
        data = R.load(f"set_{name}")
        sets[name] = healthy_tables(name, data, out)
    cracks = {name: crack_tables(name, R.load(f"set_{name}"), out) for name in ("A", "B")}
    t4 = ["<!-- generated by python experiments/fem_validation.py -->"]
    km4 = table4(R.load("set_A"), t4)
    out += t4[1:]
    bore_variant(out)
    timing(out)
    text = "\n".join(out) + "\n"
    print(text)
    write_text(DOCS / "validation.md", text)
    write_text(DOCS / "table4.md", "\n".join(t4) + "\n")
    write_text(DOCS / "gear_sets.md", gear_sets())
    write_text(DOCS / "summary.md", summary(sets, cracks, km4, worst) + "\n".join(
        x for x in out if x.startswith("\nOne geometry")).strip() + "\n")
    print("figure:", plot(sets, DOCS / "fem_vs_pem.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
