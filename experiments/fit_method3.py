"""Calibrate method 3's limiting curve on our FEM and check it on held-out crack sizes.

    python experiments/fit_method3.py  # writes gearbench/data/fem/method3_calibration.json, docs/fem/method3_fit.png

Method 3 (Paper III) thins the cracked side of the tooth beam above the crack tip to a limiting
curve h_a + (hq − h_a)·P(s)^γ (gearbench/stiffness/tooth.py).  The seed chose its curve "by trying
to fit the results obtained using FEM"; here the exponent γ is fitted, under the default modelling
choices of the preset, to the FEM's change of the single-pair stiffness along the path of contact
(set A, plane strain) for the same crack: the default crack, from the ISO 6336-3 30° tangent point at 70°
(gearbench/data/fem/check_A.json, healthy from gearbench/data/fem/set_A.json at the same 16 points), at the
seed's crack cases B, C, D (0.6, 1.2, 1.8 mm),
minimising the RMS difference in percentage points over γ ∈ (0.1, 1] (γ > 1 would make Km jump at q0 = 0),
and checked at the other depths.  The result is
the calibrated constant ``METHOD3_CALIBRATED_EXPONENT``; a test refits and compares.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

import gearbench as gb
from gearbench._io import write_json
from gearbench.fem import reference as R
from gearbench.plotting import save, subplots
from gearbench.stiffness import FINE_GRID
from gearbench.stiffness.pair import pair_terms
from gearbench.stiffness.tooth import METHOD3_CALIBRATED_EXPONENT

FIT_DEPTHS = (0.6, 1.2, 1.8)
ROOT = Path(__file__).resolve().parents[1]


def fem_change(data, d):
    """FEM change of the pair stiffness (%) of the nominal crack of depth ``d`` (mm) of a check file."""
    base = R.load("set_A")
    nom = R.TABLE_NOMINAL
    cp = R.case(data, "pinion", depth_mm=d, start=nom["start_deg"], angle_deg=nom["angle_deg"])["contact_compliance"]
    return (R.pair_compliance(base) / R.pair_compliance(base, c_pinion=cp) - 1) * 100


def pem_change(system, s, d, method, exponent):
    c = pair_terms(system, s, [None, gb.Crack(d * 1e-3)], FINE_GRID, method=method, method3_exponent=exponent)["pair"]
    return (c[0] / c[1] - 1) * 100


def fit(data=None):
    """(γ, report dict) from the cached FEM of set A."""
    data = R.load("check_A") if data is None else data
    system = gb.presets.get("A")                                # its crack: the FEM file's (iso30, 70°)
    s = np.asarray(data["cases"][0]["s"])
    hc = gb.crack.crack_mouth(system.pinion, system.crack_start).h
    # methods 1-3 take cracks whose tip stays before the tooth centre line
    depths = [d for d in data["inputs"]["depths_mm"] if d * 1e-3 * np.sin(gb.crack.DEFAULT_ANGLE) < hc]
    fem = {d: fem_change(data, d) for d in depths}

    def rms(g, ds):
        return float(np.sqrt(np.mean([np.mean((pem_change(system, s, d, 3, g) - fem[d]) ** 2) for d in ds])))

    # γ ≤ 1: a larger γ puts the limiting curve inside the healthy flank even for a vanishing crack (a dead zone
    # without a crack: Km would jump at q0 = 0); for the FEM's crack the unconstrained optimum is 1.51
    res = minimize_scalar(lambda g: rms(g, FIT_DEPTHS), bounds=(0.1, 1.0), method="bounded",
                          options={"xatol": 1e-4})
    g = float(res.x)
    held = [d for d in depths if d not in FIT_DEPTHS]
    report = {"exponent": round(g, 3), "fit_depths_mm": list(FIT_DEPTHS), "heldout_depths_mm": held,
              "rms_fit_pp": rms(g, FIT_DEPTHS), "rms_heldout_pp": rms(g, held),
              "max_heldout_pp": float(max(np.abs(pem_change(system, s, d, 3, g) - fem[d]).max() for d in held)),
              "method1_rms_heldout_pp": float(np.sqrt(np.mean([np.mean((pem_change(system, s, d, 1, 1.0) - fem[d]) ** 2)
                                                                for d in held]))),
              "flank_shape_rms_heldout_pp": rms(1.0, held),
              "fem_digest": data["digest"]}
    return g, report


def main() -> int:
    data = R.load("check_A")
    g, report = fit(data)
    write_json(ROOT / "gearbench" / "data" / "fem" / "method3_calibration.json", report, indent=1)
    print(f"calibrated exponent γ = {report['exponent']} (code: METHOD3_CALIBRATED_EXPONENT = "
          f"{METHOD3_CALIBRATED_EXPONENT})")
    print(f"RMS difference from the FEM's stiffness change: fit depths {report['rms_fit_pp']:.2f} pp, held-out "
          f"{report['rms_heldout_pp']:.2f} pp (max {report['max_heldout_pp']:.2f} pp); method 1 on the held-out "
          f"depths {report['method1_rms_heldout_pp']:.2f} pp, method 3 with γ = 1 "
          f"{report['flank_shape_rms_heldout_pp']:.2f} pp")
    system = gb.presets.get("A")
    s = np.asarray(data["cases"][0]["s"])
    fig, axes = subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for ax, ds, title in ((axes[0], FIT_DEPTHS, "fit depths"), (axes[1], report["heldout_depths_mm"][1::2],
                                                                 "held-out depths")):
        for i, d in enumerate(ds):
            col = f"C{i}"
            ax.plot(s * 1e3, fem_change(data, d), "-", color=col, lw=2, label=f"FEM {d} mm")
            ax.plot(s * 1e3, pem_change(system, s, d, 3, g), "--", color=col, lw=1.2, label=f"method 3 (γ = {g:.2f})")
            ax.plot(s * 1e3, pem_change(system, s, d, 1, 1.0), ":", color=col, lw=1.2, label="method 1")
        ax.set_title(f"set A, {title}")
        ax.set_xlabel("line-of-action coordinate s (mm)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    axes[0].set_ylabel("change of the pair stiffness (%)")
    print("figure:", save(fig, ROOT / "docs" / "fem" / "method3_fit.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
