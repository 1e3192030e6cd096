"""Paper III: mesh-stiffness methods 1 and 3 compared, in Km (cases A–D) and in residual indicators (Fig. 13).

Uniform scenario of Paper II Table 4 on set A, model 1, SNR 20 dB; subtraction residual (see
:mod:`.common`).  Cases A–D of Paper III are Paper II uniform cases 1, 8, 14 and 20.
"""

from __future__ import annotations

import os
import time

import numpy as np

from . import common as C

#: Paper III cases A–D (0-based indices of the Paper II uniform cases).
ABCD = {"A": 0, "B": 7, "C": 13, "D": 19}
METHODS = (1, 3)


# ------------------------------------------------------------------------------------------- data


def data(case_indices=None, *, snr_db: float = C.SNR_DB, seed: int = 0) -> list[dict]:
    """Subtraction-residual RMS (nm), kurtosis and crest factor of the uniform cases, methods 1 and 3.

    One row per case: case (1-based), q0_mm, cl_pct, ``m{1,3}_rms_nm``, ``m{1,3}_kurtosis``, ``m{1,3}_crest``.
    """
    from ..crack import paper2_cases
    from ..dynamics import simulate
    from ..features import crest_factor, kurtosis, rms
    from ..presets import get
    system = get("A")
    cracks, numbers = C.select(paper2_cases("uniform"), case_indices)
    rows = [{"case": n, "q0_mm": C.depth_mm(c), "cl_pct": C.crack_level(c, system)}
            for n, c in zip(numbers, cracks, strict=True)]
    for m in METHODS:
        st = C.settings(method=m)
        ref = C.reference(simulate(system, None, st)[0].yp, snr_db, seed)
        x = C.measure([rec.yp for rec in simulate(system, cracks, st)], snr_db, seed, numbers)
        r = x - ref
        for row, a, b, c in zip(rows, rms(r), kurtosis(r), crest_factor(r), strict=True):
            row[f"m{m}_rms_nm"] = float(a * 1e9)
            row[f"m{m}_kurtosis"] = float(b)
            row[f"m{m}_crest"] = float(c)
    return rows


def stiffness() -> dict:
    """Km of cases A–D with methods 1 and 3.

    Returns {"table": rows, "angle": (n,) rad, "km": {method: (4, n)}, "window": the cracked tooth's
    single-contact window (bool (n,))}.
    """
    from ..crack import paper2_cases
    from ..presets import get
    from ..stiffness import FINE_GRID, mesh_stiffness
    system = get("A")
    cases = [paper2_cases("uniform")[i] for i in ABCD.values()]
    kms = {m: mesh_stiffness(system, cases, FINE_GRID, method=m) for m in METHODS}
    win = kms[1].cracked_window()
    table = []
    for j, name in enumerate(ABCD):
        k1, k3 = kms[1].km[j, win], kms[3].km[j, win]
        table.append({"case": name, "q0_mm": C.depth_mm(cases[j]),
                      "min_km_m1": float(k1.min()), "min_km_m3": float(k3.min()),
                      "mean_km_cracked_window_m1": float(k1.mean()), "mean_km_cracked_window_m3": float(k3.mean()),
                      "m3_vs_m1_min_pct": float(100 * (k3.min() / k1.min() - 1))})
    return {"table": table, "angle": kms[1].angle, "km": {m: k.km for m, k in kms.items()}, "window": win}


def markdown(rows, km_table) -> str:
    """The README summary: Km of A–D by both methods, and the indicators at the largest case."""
    km = C.markdown_table(
        ["case", "q0 (mm)", "min Km, method 1 (1e8 N/m)", "method 3", "method 3 vs 1"],
        [[r["case"], C.fmt(r["q0_mm"]), f"{r['min_km_m1'] / 1e8:.3f}", f"{r['min_km_m3'] / 1e8:.3f}",
          C.fmt(r["m3_vs_m1_min_pct"], 2) + " %"] for r in km_table])
    last = rows[-1]
    return (f"Minimum Km over the cracked tooth's single-contact window:\n\n{km}\n\n"
            f"Residual indicators at CL {last['cl_pct']:.2f} % (uniform case {last['case']}, SNR "
            f"{C.fmt(C.SNR_DB, 0)} dB), method 1 vs method 3: kurtosis {last['m1_kurtosis']:.1f} vs "
            f"{last['m3_kurtosis']:.1f}, RMS {last['m1_rms_nm']:.1f} vs {last['m3_rms_nm']:.1f} nm, crest factor "
            f"{last['m1_crest']:.2f} vs {last['m3_crest']:.2f}.")


# ---------------------------------------------------------------------------------------- figures


def figures(rows, km: dict, out) -> list[str]:
    """Fig. 13 (indicators of both methods vs CL) and Km of cases A–D into ``out``."""
    from ..plotting import save, subplots
    cl = np.array([r["cl_pct"] for r in rows])
    fig, axes = subplots(1, 3, figsize=(12, 3.6))
    for ax, key, lab in zip(axes, ("rms_nm", "kurtosis", "crest"),
                            ("RMS of residual (nm)", "kurtosis (-)", "crest factor (-)"), strict=True):
        for m in METHODS:
            ax.plot(cl, [r[f"m{m}_{key}"] for r in rows], "o-", ms=3, label=f"method {m}")
        ax.set_xlabel("crack level CL (%)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Paper III Fig. 13 reproduced: indicators, method 1 vs 3 (uniform, set A, SNR 20 dB)", fontsize=10)
    files = [save(fig, os.path.join(out, "paper3_fig13_methods.png"))]
    fig, ax = subplots(figsize=(7, 3.6))
    n = int(np.flatnonzero(km["window"])[-1] * 2.5)
    deg = np.degrees(km["angle"][:n])
    for j, name in enumerate(ABCD):
        for m, ls in zip(METHODS, ("-", "--"), strict=True):
            ax.plot(deg, km["km"][m][j, :n] / 1e8, ls, lw=1, label=f"{name}, method {m}")
    ax.set_xlabel("pinion angle (deg)")
    ax.set_ylabel("Km (1e8 N/m)")
    ax.set_title("mesh stiffness of cases A-D, methods 1 and 3", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    ax.grid(alpha=0.3)
    files.append(save(fig, os.path.join(out, "paper3_km_ABCD.png")))
    return files


# -------------------------------------------------------------------------------------------- run


def run(out, *, seed: int = 0) -> list[str]:
    """The whole Paper III study into ``out``: indicator and Km CSVs, the summary, two figures."""
    t0 = time.perf_counter()
    rows = data(seed=seed)
    km = stiffness()
    return C.save_study(out, "paper3", {"paper3_indicators.csv": rows, "paper3_km_ABCD.csv": km["table"]},
                        figures(rows, km, out), markdown(rows, km["table"]), t0)
