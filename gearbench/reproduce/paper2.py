"""Paper II: three crack scenarios, residual RMS / kurtosis of three residual techniques, sidebands.

Decisions (the seed leaves them open; none was tuned to match its figures):

* Residuals (:func:`.common.residuals`): ``subtraction`` r = yp(case) − yp(healthy reference record, its
  own noise draw); ``comb`` removes the mesh harmonics k·1 kHz (FFT method, exact on the 75 mesh periods
  of the record); ``ar`` is the prediction error of a Burg AR(400) fitted on the reference record.
* "RMS change" = 100·(RMS_i/RMS_1 − 1) %, case 1 the healthy one; kurtosis is shown as its value
  (Gaussian noise: 3).
* Sidebands (Fig. 18): largest amplitude (single-sided spectrum of the whole 15 000-sample record)
  over h·f_mesh ± k·f_shaft, k = 1..12, of the mesh harmonics h = 1..15 (to 15 kHz, beyond the third
  FRF peak), via ``gearbench.features.get("sidebands")``; the noise-free value is tabulated too.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from . import common as C

SCENARIOS = ("uniform", "parabolic_depth", "depth_and_length")
SCENARIO_LABEL = {"uniform": "uniform (1st)", "parabolic_depth": "parabolic depth (2nd)",
                  "depth_and_length": "depth and length (3rd)"}
TECHNIQUE_LABEL = {"subtraction": "time-domain subtraction", "comb": "comb filter", "ar": "AR(400) Burg"}


# ------------------------------------------------------------------------------------------- data


def sideband_peak(x, system, fs: float = C.FS, n_harmonics: int = 15, n_sidebands: int = 12) -> np.ndarray:
    """Largest sideband amplitude (m) of each record of ``x``: mesh harmonics 1..n_harmonics, k = ±1..±n_sidebands."""
    from ..features import get
    tr = get("sidebands", fs=fs, shaft_frequency=system.speed_p / (2 * math.pi), n_teeth=system.pinion.n_teeth,
             n_harmonics=n_harmonics, n_sidebands=n_sidebands)
    return tr.fit_transform(np.atleast_2d(x))[:, 0::2].max(axis=1)   # columns sb_peak_h1, sb_sum_h1, ...


def data(scenarios=SCENARIOS, case_indices=None, *, snr_db: float = C.SNR_DB, seed: int = 0,
         techniques=C.RESIDUALS, settings=None) -> list[dict]:
    """Residual indicators and sideband peak of every case of the Paper II scenarios (set A, model 1).

    ``case_indices``: 0-based cases of Paper II Tables 4–6 (default all 20; must start with 0, the
    healthy case).  One row per (scenario, case): scenario, case (1-based), q0_mm, cl_pct; per residual
    technique ``{t}_rms`` (m), ``{t}_rms_change_pct``, ``{t}_kurtosis``, ``{t}_crest``; ``rms_clean`` (m,
    noise-free subtraction residual), ``sideband_peak`` and ``sideband_peak_clean`` (m).
    """
    from ..crack import paper2_cases
    from ..dynamics import simulate
    from ..features import crest_factor, kurtosis, rms
    from ..presets import get
    system = get("A")
    st = C.settings() if settings is None else settings
    ref_clean = simulate(system, None, st)[0].yp
    ref = C.reference(ref_clean, snr_db, seed)
    rows = []
    for sc in scenarios:
        cracks, numbers = C.select(paper2_cases(sc), case_indices)
        xc = np.array([r.yp for r in simulate(system, cracks, st)])
        x = C.measure(xc, snr_db, seed, numbers)
        ind = {t: (rms(r), kurtosis(r), crest_factor(r))
               for t, r in C.residuals(x, ref, st.fs, system.mesh_frequency, techniques).items()}
        rc = rms(xc - ref_clean)
        sb, sbc = sideband_peak(x, system, st.fs), sideband_peak(xc, system, st.fs)
        for j, (n, c) in enumerate(zip(numbers, cracks, strict=True)):
            row = {"scenario": sc, "case": n, "q0_mm": C.depth_mm(c), "cl_pct": C.crack_level(c, system)}
            for t, (r_, k_, cf_) in ind.items():
                row[f"{t}_rms"] = float(r_[j])
                row[f"{t}_rms_change_pct"] = float(100 * (r_[j] / r_[0] - 1))
                row[f"{t}_kurtosis"] = float(k_[j])
                row[f"{t}_crest"] = float(cf_[j])
            row["rms_clean"] = float(rc[j])
            row["sideband_peak"] = float(sb[j])
            row["sideband_peak_clean"] = float(sbc[j])
            rows.append(row)
    return rows


def column(rows, scenario: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(CL %, values of ``key``) of the rows of ``scenario``, in case order."""
    sel = [r for r in rows if r["scenario"] == scenario]
    return np.array([r["cl_pct"] for r in sel]), np.array([r[key] for r in sel])


def summary(rows) -> list[dict]:
    """Ordering checks per indicator column.

    The value at the largest case per scenario, the CL from which depth_and_length stays above
    parabolic_depth (and where it crosses, interpolated), and whether uniform ends highest.
    """
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    keys = [k for k in rows[0] if k.endswith(("_rms_change_pct", "_kurtosis"))
            or k.startswith(("rms_clean", "sideband_peak"))]
    out = []
    for k in keys:
        row = {"indicator": k}
        for sc in scenarios:
            row[f"last_{sc}"] = float(column(rows, sc, k)[1][-1])
        if {"depth_and_length", "parabolic_depth"} <= set(scenarios):
            cl, a = column(rows, "depth_and_length", k)
            _, b = column(rows, "parabolic_depth", k)
            row["dl_above_pd_from_cl_pct"] = C.crossover(cl[1:], a[1:], b[1:])
            row["dl_crosses_pd_at_cl_pct"] = C.crossover_interp(cl[1:], a[1:], b[1:])
        if set(SCENARIOS) <= set(scenarios):
            row["uniform_highest_at_end"] = bool(row["last_uniform"] >= max(
                row["last_parabolic_depth"], row["last_depth_and_length"]))
        out.append(row)
    return out


def signals(*, snr_db: float = C.SNR_DB, seed: int = 0) -> dict:
    """Figs. 11 and 14: noisy yp of the healthy case and of depth_and_length case 20, and their residuals.

    The noise is that of :func:`data`; the residual subtracts the same reference record.
    """
    from ..crack import paper2_cases
    from ..dynamics import simulate
    from ..presets import get
    system = get("A")
    st = C.settings()
    c20 = paper2_cases("depth_and_length")[19]
    clean = np.array([r.yp for r in simulate(system, [None, c20], st)])
    x = C.measure(clean, snr_db, seed, [1, 20])
    ref = C.reference(simulate(system, None, st)[0].yp, snr_db, seed)
    return {"system": system, "fs": st.fs, "yp": x, "residual": x - ref, "labels": ("healthy (case 1)",
            f"case 20, CL {C.crack_level(c20, system):.2f} %"), "crack": c20}


def frfs(sig: dict) -> list[dict]:
    """Figs. 16-17: FRFs at the segment Km extremes of the healthy case and of case 20."""
    from ..stiffness import FINE_GRID, mesh_stiffness
    ms = mesh_stiffness(sig["system"], [None, sig["crack"]], FINE_GRID)
    return C.segment_frfs(sig["system"], ms, ((0, 2, "healthy"), (1, 3, "case 20 (cracked-tooth segments)")))


def markdown(rows, summ) -> str:
    """The README summary: indicators at the largest case, orderings, where depth_and_length crosses."""
    s = {r["indicator"]: r for r in summ}
    last = max(r["case"] for r in rows)
    cl_last = column(rows, "uniform", "cl_pct")[1][-1]
    names = {"rms_change_pct": "RMS change of the {t} residual (%)", "kurtosis": "kurtosis of the {t} residual"}
    lines = []
    for k, r in s.items():
        t, _, what = k.partition("_")
        if what in names:
            label, scale = names[what].format(t=TECHNIQUE_LABEL.get(t, t)), 1.0
        elif k == "rms_clean":
            label, scale = "RMS of the noise-free subtraction residual (nm)", 1e9
        else:
            label, scale = ("sideband peak, noise-free (nm)" if k.endswith("clean") else
                            f"sideband peak, SNR {C.fmt(C.SNR_DB, 0)} dB (nm)"), 1e9
        u, d, p = (r[f"last_{sc}"] for sc in ("uniform", "depth_and_length", "parabolic_depth"))
        lines.append([label, C.fmt(u * scale), C.fmt(d * scale), C.fmt(p * scale), "yes" if u > d > p else "**no**"])
    table = C.markdown_table(["indicator", "uniform", "depth_and_length", "parabolic_depth",
                              "uniform > depth_and_length > parabolic_depth"], lines)
    cl, a = column(rows, "depth_and_length", "rms_clean")
    _, b = column(rows, "parabolic_depth", "rms_clean")
    same = [c for c, x, y in zip(cl[1:], a[1:], b[1:], strict=True) if x == y]
    below = cl[1:][(a < b)[1:]]
    rc = s["rms_clean"]
    text = (f"At the largest case (case {last}, CL {cl_last:.2f} %; set A, model 1, SNR {C.fmt(C.SNR_DB, 0)} dB, "
            f"{len({r['case'] for r in rows})} cases per scenario):\n\n{table}\n\n"
            f"Noise-free subtraction residual: depth_and_length is below parabolic_depth up to CL "
            f"{C.fmt(float(below.max()) if below.size else math.nan, 2)} % and stays above from CL "
            f"{C.fmt(rc['dl_above_pd_from_cl_pct'], 2)} % (they cross at CL "
            f"{C.fmt(rc['dl_crosses_pd_at_cl_pct'], 2)} %, interpolated).")
    if same:
        q = next(r["q0_mm"] for r in rows if r["scenario"] == "parabolic_depth" and r["cl_pct"] == same[0])
        text += (f"  At CL {same[0]:.2f} % the two scenarios are the *same crack* (q0 = {q:.1f} mm reaches the "
                 f"full face width with q2 = 0), so the seed's crossover follows from its scenario tables.")
    return text


# ---------------------------------------------------------------------------------------- figures


def _indicator_panel(ax, rows, key, ylabel, title):
    for sc in dict.fromkeys(r["scenario"] for r in rows):
        cl, y = column(rows, sc, key)
        ax.plot(cl, y, "o-", ms=3, label=SCENARIO_LABEL.get(sc, sc))
    ax.set_xlabel("crack level CL (%)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def figures(rows, sig: dict, frf_panels, out) -> list[str]:
    """Figs. 11/14 (time and spectrum), 12 (RMS), 13 (kurtosis), 16-17 (FRF), 18 (sidebands) into ``out``."""
    from ..features import kurtosis, rms
    from ..plotting import save, subplots
    files = []
    techs = [t for t in C.RESIDUALS if f"{t}_rms" in rows[0]]
    for key, ylabel, what, fig_no, name in (
            ("rms_change_pct", "RMS change of residual (%)", "RMS change", 12, "paper2_fig12_rms"),
            ("kurtosis", "kurtosis of residual (-)", "kurtosis", 13, "paper2_fig13_kurtosis")):
        fig, axes = subplots(1, len(techs), figsize=(4.2 * len(techs), 3.6), squeeze=False)
        for ax, t in zip(axes[0], techs, strict=True):
            _indicator_panel(ax, rows, f"{t}_{key}", ylabel, f"{what.split()[0]}, residual by {TECHNIQUE_LABEL[t]}")
        fig.suptitle(f"Paper II Fig. {fig_no} reproduced: {what} vs crack level (set A, 6 DOF, SNR 20 dB)",
                     fontsize=10)
        files.append(save(fig, os.path.join(out, name + ".png")))

    fig, axes = subplots(1, 2, figsize=(9, 3.6))
    for ax, key, lab in ((axes[0], "sideband_peak", "SNR 20 dB"), (axes[1], "sideband_peak_clean", "noise-free")):
        for sc in dict.fromkeys(r["scenario"] for r in rows):
            cl, y = column(rows, sc, key)
            ax.plot(cl, y * 1e9, "o-", ms=3, label=SCENARIO_LABEL.get(sc, sc))
        ax.set_xlabel("crack level CL (%)")
        ax.set_ylabel("largest sideband amplitude (nm)")
        ax.set_title(f"sideband peak, yp spectrum, {lab}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Paper II Fig. 18 reproduced: sideband peak vs crack level", fontsize=10)
    files.append(save(fig, os.path.join(out, "paper2_fig18_sidebands.png")))

    fs, x, res = sig["fs"], sig["yp"], sig["residual"]
    n = x.shape[1]
    t = np.arange(n) / fs * 1e3
    n1 = round(fs * 2 * math.pi / sig["system"].speed_p)      # one revolution shown in time
    f = np.fft.rfftfreq(n, 1 / fs)
    fig, axes = subplots(2, 2, figsize=(11, 6.5))
    for xi, ri, lab in zip(x, res, sig["labels"], strict=True):
        axes[0, 0].plot(t[:n1], xi[:n1] * 1e6, lw=0.5, label=lab)
        axes[0, 1].plot(t[:n1], ri[:n1] * 1e6, lw=0.5,
                        label=f"{lab}: RMS {float(rms(ri)) * 1e9:.1f} nm, kurt {float(kurtosis(ri)):.2f}")
        axes[1, 0].semilogy(f / 1e3, 2 * np.abs(np.fft.rfft(xi - xi.mean())) / n * 1e9, lw=0.5, label=lab)
        axes[1, 1].semilogy(f / 1e3, 2 * np.abs(np.fft.rfft(ri - ri.mean())) / n * 1e9, lw=0.5, label=lab)
    for ax, ti in zip(axes[0], ("original signal yp (SNR 20 dB), first kept revolution",
                                "residual (subtraction of healthy), same revolution"), strict=True):
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("displacement (µm)")
        ax.set_title(ti, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    for ax, ti in zip(axes[1], ("spectrum of yp (3 revolutions)", "spectrum of residual"), strict=True):
        ax.set_xlabel("frequency (kHz)")
        ax.set_ylabel("amplitude (nm)")
        ax.set_xlim(0, 20)
        ax.set_ylim(1e-2, None)
        ax.set_title(ti, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.suptitle("Paper II Figs. 11/14 reproduced: depth_and_length scenario, healthy vs case 20", fontsize=10)
    files.append(save(fig, os.path.join(out, "paper2_fig11_14_signals.png")))

    fig = C.draw_segment_frfs(frf_panels, "Paper II Figs. 16-17 reproduced: FRFs at the segment Km extremes")
    files.append(save(fig, os.path.join(out, "paper2_fig16_17_frf.png")))
    return files


# -------------------------------------------------------------------------------------------- run


def run(out, *, seed: int = 0) -> list[str]:
    """The whole Paper II study into ``out``: indicators and ordering CSVs, the summary, five figures."""
    t0 = time.perf_counter()
    rows = data(seed=seed)
    summ = summary(rows)
    sig = signals(seed=seed)
    return C.save_study(out, "paper2", {"paper2_indicators.csv": rows, "paper2_ordering.csv": summ},
                        figures(rows, sig, frfs(sig), out), markdown(rows, summ), t0)
