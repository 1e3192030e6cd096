"""Paper VI: segment STFT of one revolution and the third-peak shift; how small a crack it detects.

Set A, model 1, depth_and_length cases of Paper VI Table 1 (q0 = 0 … 1.0 mm), SNR 20 dB.

Decisions (the seed leaves them open; none was tuned to match its figures):

* Blocks: :func:`gearbench.features.contact_segments` with the model's contact ratio (1.633 for set A):
  50 blocks per revolution, double (126 samples) and single (74 samples); the cracked tooth 0 is in
  contact in blocks 0 (double, entering), 1 (single, alone) and 2 (double, leaving).
* "Third peak" band: from the 6-DOF eigenfrequencies (``gearbench.dynamics.modes``).  Of the five
  non-rigid modes only three give FRF peaks in yp; the third peak is the highest mode, the one Km
  moves most.  With f3(Km) its frequency and f2 the second FRF peak, band =
  [(f2 + f3(Km_min))/2, 1.15·f3(Km_max)], Km_min/Km_max the extremes over every case of the series;
  the third peak is the lowest qualifying peak in that band (rank 1).  Written to ``paper6_band.csv``.
* Estimators: ``fft`` = the seed's method (rectangular window, FFT of the block length, no
  interpolation, one revolution; its search band is widened by one bin spacing of the shortest block
  on each side, otherwise a band narrower than the bin grid may hold no local maximum); ``zoom`` =
  Hann window, zero padding to 8192, parabolic interpolation
  (:func:`gearbench.features.block_peak_frequencies`), on the block averaged over R revolutions.
* Noise of the detection study: the simulated response is exactly periodic with one pinion
  revolution after the transient (tested), so the average of R noisy revolutions is the noise-free
  revolution plus Gaussian noise of standard deviation σ/√R, σ the noise of SNR 20 dB for that record
  (:func:`gearbench.signals.noise_std`).  That is drawn directly (from
  ``default_rng([seed, DETECTION_STREAM])``) instead of simulating R revolutions: identical in
  distribution, and R = 300 costs nothing.
* Detection statistic: the third-peak shift summed over the three cracked blocks 0–2 (Hz; a stiffness
  loss lowers the frequency, so the test is one-sided); reference = median over healthy draws.
  Threshold: the 1 % quantile of the healthy statistic over ``n_healthy`` draws (false-alarm rate
  1 %); detection probability = fraction of ``n_draws`` draws of the case beyond the threshold; a case
  counts as detected when that probability is ≥ 0.5.  The RMS and kurtosis of the subtraction
  residual (3 revolutions) get the same treatment (threshold at the 99 % quantile of healthy draws,
  one-sided upwards).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from . import common as C

#: estimator configurations of the detection study: (method, revolutions averaged)
CONFIGS = (("fft", 1), ("fft", 300), ("zoom", 1), ("zoom", 3), ("zoom", 50), ("zoom", 300))
ESTIMATOR_LABEL = {"fft": "seed's block FFT", "zoom": "zero-padded, interpolated",
                   "residual_rms": "RMS of the subtraction residual (3 revolutions)",
                   "residual_kurtosis": "kurtosis of the subtraction residual (3 revolutions)"}
#: noise stream of the detection study's draws (see :mod:`.common` for streams 0 and 1)
DETECTION_STREAM = 6
#: cases shown in the STFT maps (0-based): healthy and cases 6, 7, 9, 11 of Table 1
SHOWN = (0, 5, 6, 8, 10)


# ------------------------------------------------------------------------------------------- data


def third_peak_band(system, km_min: float, km_max: float, model: str | None = None, fs: float = C.FS) -> dict:
    """Band (Hz) of the third FRF peak from the eigenfrequencies (see the module docstring)."""
    from ..dynamics import frf, modes, peak_frequencies
    f = np.linspace(100.0, fs / 10, 8000)
    p_lo = peak_frequencies(*frf(system, model, km_min, f))
    p_hi = peak_frequencies(*frf(system, model, km_max, f))
    f3_lo = float(modes(system, model, km_min).frequencies.max())
    f3_hi = float(modes(system, model, km_max).frequencies.max())
    f2 = float(max(p_lo[1], p_hi[1]))
    return {"km_min": km_min, "km_max": km_max, "f2_peak_hz": f2, "f3_at_km_min_hz": f3_lo,
            "f3_at_km_max_hz": f3_hi, "frf_peaks_km_min_hz": " ".join(f"{x:.0f}" for x in p_lo),
            "frf_peaks_km_max_hz": " ".join(f"{x:.0f}" for x in p_hi),
            "band_lo_hz": 0.5 * (f2 + f3_lo), "band_hi_hz": 1.15 * f3_hi}


def signals(case_indices=None, *, seed: int = 0) -> dict:
    """Records of series("paper6") at the 0-based ``case_indices`` (default all 11).

    Returns noise-free ``clean`` and ``noisy`` (SNR 20 dB) 3-revolution records (n, N), the last
    noise-free revolution ``rev`` (n, spr), the system, cracks, case numbers, mesh stiffness ``ms``,
    samples per revolution ``spr`` and the contact ``segments``.
    """
    from ..crack import series
    from ..dynamics import simulate
    from ..features import contact_segments
    from ..presets import get
    from ..stiffness import mesh_stiffness
    system = get("A")
    cracks, numbers = C.select(series("paper6"), case_indices)
    st = C.settings()
    ms = mesh_stiffness(system, cracks, points_per_mesh=st.points_per_mesh, n_slices=st.n_slices)
    clean = np.array([r.yp for r in simulate(system, cracks, st, stiffness=ms)])
    spr = round(st.fs * 2 * math.pi / system.speed_p)
    seg = contact_segments(system.pair.contact_ratio, system.pinion.n_teeth)
    return {"system": system, "cracks": cracks, "cases": numbers, "ms": ms, "spr": spr, "fs": st.fs,
            "clean": clean, "noisy": C.measure(clean, C.SNR_DB, seed, numbers), "rev": clean[:, -spr:],
            "segments": seg}


def method_band(method: str, band, seg, spr: int, fs: float = C.FS) -> tuple:
    """The search band (Hz) of ``method``.

    The seed's "fft" is widened by one bin spacing of the shortest block on each side (fs/74 = 2.7 kHz for
    set A); other methods use ``band``.
    """
    if method != "fft":
        return tuple(band)
    df = fs / int(np.diff(seg.sample_edges(spr)).min())
    return (max(0.0, band[0] - df), band[1] + df)


def peaks(rev, segments, method: str, band, fs: float = C.FS) -> np.ndarray:
    """Third-peak frequency (Hz) of every block of ``segments`` in each revolution of ``rev`` (n, spr)."""
    from ..features import block_peak_frequencies
    return block_peak_frequencies(rev, fs, rev.shape[1], segments, method=method,
                                  band=method_band(method, band, segments, rev.shape[1], fs), rank=1,
                                  synchronous_average=False)


def shift_study(sig: dict, band, *, configs=CONFIGS, n_healthy: int = 1000, n_draws: int = 200,
                far: float = 0.01, seed: int = 0, rms_draws: int | None = None) -> tuple[list[dict], list[dict]]:
    """Third-peak shift per case (noise-free and at SNR 20 dB) and detection at false-alarm rate ``far``.

    Returns (shift rows, detection rows); see the module docstring for the noise model and the statistic.
    ``rms_draws`` (default ``n_draws``): draws for the RMS / kurtosis comparison.
    """
    from ..features import kurtosis, rms, segments_from_edges
    from ..signals import noise_std
    rng = np.random.default_rng([seed, DETECTION_STREAM])
    spr, rev, seg = sig["spr"], sig["rev"], sig["segments"]
    seg3 = segments_from_edges(seg.edges[:4])          # the three cracked-tooth blocks 0, 1, 2
    sigma = noise_std(sig["clean"], C.SNR_DB)           # SNR of the 3-revolution record
    n_cases = rev.shape[0]
    q0 = [C.depth_mm(c) for c in sig["cracks"]]
    shift_rows = [{"case": n, "q0_mm": q, "cl_pct": C.crack_level(c, sig["system"])}
                  for n, q, c in zip(sig["cases"], q0, sig["cracks"], strict=True)]
    det_rows = []
    for method in sorted({m for m, _ in configs}):
        f0 = peaks(rev, seg3, method, band)
        for i in range(n_cases):
            for b in range(3):
                shift_rows[i][f"{method}_clean_b{b}_hz"] = float(f0[i, b] - f0[0, b])
            shift_rows[i][f"{method}_clean_b1_abs_hz"] = float(f0[i, 1])
    for method, R in configs:
        h = peaks(rev[0] + sigma[0] / math.sqrt(R) * rng.standard_normal((n_healthy, spr)), seg3, method, band)
        ref = np.nanmedian(h, axis=0)
        stat_h = np.nansum(h - ref, axis=1)
        stat_h = np.where(np.isnan(h).all(axis=1), 0.0, stat_h)
        thr = float(np.quantile(stat_h, far))
        far_emp = float(np.mean(stat_h < thr))
        name = f"{method}_R{R}"
        for i in range(n_cases):
            d = h[:n_draws] if i == 0 else peaks(
                rev[i] + sigma[i] / math.sqrt(R) * rng.standard_normal((n_draws, spr)), seg3, method, band)
            sh = d - ref
            st = np.nansum(sh, axis=1)
            shift_rows[i][f"{name}_b1_median_hz"] = float(np.nanmedian(sh[:, 1]))
            shift_rows[i][f"{name}_b1_std_hz"] = float(np.nanstd(sh[:, 1]))
            shift_rows[i][f"{name}_sum_median_hz"] = float(np.median(st))
            det_rows.append({"estimator": name, "case": sig["cases"][i], "q0_mm": q0[i], "threshold_hz": thr,
                             "far_empirical": far_emp, "p_detect": float(np.mean(st < thr))})
    nd = n_draws if rms_draws is None else rms_draws
    clean = sig["clean"]
    n = clean.shape[1]

    def resid(i, k):
        x = clean[i] + sigma[i] * rng.standard_normal((k, n))
        return x - (clean[0] + sigma[0] * rng.standard_normal((k, n)))
    rh = resid(0, n_healthy)
    for name, fn in (("residual_rms", rms), ("residual_kurtosis", kurtosis)):
        vh = fn(rh)
        thr = float(np.quantile(vh, 1 - far))
        for i in range(n_cases):
            vals = vh[:nd] if i == 0 else fn(resid(i, nd))
            det_rows.append({"estimator": name, "case": sig["cases"][i], "q0_mm": q0[i], "threshold_hz": thr,
                             "far_empirical": float(np.mean(vh > thr)), "p_detect": float(np.mean(vals > thr))})
    return shift_rows, det_rows


def smallest_detected(det_rows, p: float = 0.5) -> dict:
    """Smallest crack depth (mm) per estimator detected with probability ≥ ``p``, every larger case too.

    NaN where none is.
    """
    out = {}
    for est in dict.fromkeys(r["estimator"] for r in det_rows):
        sel = [r for r in det_rows if r["estimator"] == est and r["q0_mm"] > 0]
        ok = [r["p_detect"] >= p for r in sel]
        out[est] = next((sel[i]["q0_mm"] for i in range(len(ok)) if all(ok[i:])), math.nan)
    return out


def block_spectra(rev, seg, fs: float = C.FS) -> tuple[list, np.ndarray]:
    """Amplitude spectra (rectangular window, block length) of every block of one revolution ``rev``.

    Returns ([(freqs (Hz), amplitude) per block], sample edges).
    """
    e = seg.sample_edges(rev.size)
    out = []
    for b in range(seg.n_blocks):
        blk = rev[e[b]:e[b + 1]] - rev[e[b]:e[b + 1]].mean()
        out.append((np.fft.rfftfreq(blk.size, 1 / fs), 2 * np.abs(np.fft.rfft(blk)) / blk.size))
    return out, e


def maps(sig: dict, band) -> dict:
    """Figs. 7-9: block spectra of the shown cases and the third-peak shift of every block.

    Spectra of the seed's single noisy revolution (the first kept); shifts noise-free, by both estimators.
    """
    spr, seg = sig["spr"], sig["segments"]
    show = [i for i in SHOWN if i < sig["rev"].shape[0]]
    noisy_rev = sig["noisy"][:, :spr]
    shifts = {m: peaks(sig["rev"], seg, m, band) for m in ("fft", "zoom")}
    return {"show": show, "spectra": [block_spectra(noisy_rev[i], seg) for i in show],
            "shift": {m: f - f[0] for m, f in shifts.items()}, "fs": sig["fs"], "band": tuple(band),
            "q0_mm": [C.depth_mm(sig["cracks"][i]) for i in show], "cases": [sig["cases"][i] for i in show]}


def frfs(sig: dict) -> list[dict]:
    """Fig. 6: FRFs at the cracked-segment Km extremes, healthy and the largest case."""
    last = sig["ms"].km.shape[0] - 1
    return C.segment_frfs(sig["system"], sig["ms"], ((0, 2, "healthy"), (last, 3, f"case {sig['cases'][last]}")))


def markdown(bd: dict, shift_rows, det_rows) -> str:
    """The README summary: the band, the noise-free shift per case, the smallest detected depth per estimator."""
    cr = [r for r in shift_rows if r["q0_mm"] > 0]
    shift = C.markdown_table(["q0 (mm)"] + [C.fmt(r["q0_mm"]) for r in cr],
                             [[f"{ESTIMATOR_LABEL[m]} (Hz)"] + [C.fmt(r[f"{m}_clean_b1_hz"]) for r in cr]
                              for m in ("fft", "zoom")])
    s50, s90 = smallest_detected(det_rows), smallest_detected(det_rows, 0.9)
    rows = []
    for est in s50:
        m, _, R = est.partition("_R")
        label = (f"{ESTIMATOR_LABEL[m]}, {R} revolution{'s' if R != '1' else ''}" if R
                 else ESTIMATOR_LABEL[est])
        rows.append([label, C.fmt(s50[est]), C.fmt(s90[est])])
    det = C.markdown_table(["estimator", "smallest q0 detected, p ≥ 0.5 (mm)", "p ≥ 0.9 (mm)"], rows)
    n_cases = sum(1 for r in det_rows if r["estimator"] == det_rows[0]["estimator"])
    return (f"Third-peak band from the model's eigenfrequencies: {bd['band_lo_hz'] / 1e3:.1f}–"
            f"{bd['band_hi_hz'] / 1e3:.1f} kHz.  Shift of the third peak in the single-contact block of the "
            f"cracked tooth, noise-free:\n\n{shift}\n\n"
            f"Detection at SNR {C.fmt(C.SNR_DB, 0)} dB with 1 % false alarms ({n_cases} cases; the smallest depth "
            f"from which every larger case is detected; — = none):\n\n{det}")


# ---------------------------------------------------------------------------------------- figures


def figures(mp: dict, frf_panels, shift_rows, det_rows, out) -> list[str]:
    """STFT maps (Figs. 7-9), FRFs (Fig. 6), shift vs case and detection probability (Fig. 10) into ``out``."""
    from ..plotting import save, subplots
    fs, band, show = mp["fs"], mp["band"], mp["show"]
    fig, axes = subplots(2, len(show), figsize=(3.9 * len(show), 6.8), squeeze=False,
                         gridspec_kw={"height_ratios": [2, 1], "wspace": 0.45, "hspace": 0.35})
    all_db = [20 * np.log10(a + 1e-30) for specs, _ in mp["spectra"] for _, a in specs]
    vmax = float(max(d.max() for d in all_db))
    vmin = vmax - 50.0
    im = None
    for k, i in enumerate(show):
        specs, e = mp["spectra"][k]
        ax = axes[0, k]
        for b, (f, a) in enumerate(specs):
            t0, t1 = e[b] / fs * 1e3, e[b + 1] / fs * 1e3
            im = ax.pcolormesh([t0, t1], np.r_[f, f[-1] + f[1]] / 1e3 - f[1] / 2e3,
                               20 * np.log10(a[:, None] + 1e-30), vmin=vmin, vmax=vmax, cmap="viridis",
                               shading="flat")
        ax.set_ylim(0, 20)
        for fb in band:
            ax.axhline(fb / 1e3, c="w", ls=":", lw=0.8)
        ax.set_xlabel("time (ms), one revolution")
        ax.set_ylabel("frequency (kHz)")
        ax.set_title(f"case {mp['cases'][k]} (q0 = {mp['q0_mm'][k]:.1f} mm)\nseed block FFT, SNR 20 dB", fontsize=8)
        tm = 0.5 * (e[:-1] + e[1:]) / fs * 1e3
        ax2 = axes[1, k]
        ax2.plot(tm, mp["shift"]["fft"][i], "s", ms=3, label="fft (seed)")
        ax2.plot(tm, mp["shift"]["zoom"][i], "o", ms=2.5, label="zoom")
        ax2.set_xlabel("time (ms), one revolution")
        ax2.set_ylabel("3rd-peak shift (Hz)")
        ax2.set_ylim(-320, 40)
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=6, loc="lower right")
    fig.colorbar(im, ax=axes[0, :].tolist(), label="block amplitude (dB re 1 m)", shrink=0.8)
    fig.suptitle("Paper VI Figs. 7-9 reproduced: segment STFT of one revolution (dotted: third-peak band); "
                 "below: third-peak shift against healthy, every block (noise-free)", fontsize=9)
    files = [save(fig, os.path.join(out, "paper6_fig7_9_stft.png"))]

    fig = C.draw_segment_frfs(frf_panels, "Paper VI Fig. 6 reproduced: FRFs at the segment Km extremes", band=band)
    files.append(save(fig, os.path.join(out, "paper6_fig6_frf.png")))

    cases = [r["case"] for r in shift_rows]
    fig, axes = subplots(1, 2, figsize=(11, 3.8))
    ax = axes[0]
    ax.plot(cases, [r["fft_clean_b1_hz"] for r in shift_rows], "s-", label="fft (seed), noise-free")
    ax.plot(cases, [r["zoom_clean_b1_hz"] for r in shift_rows], "o-", label="zoom, noise-free")
    for key, lab in (("fft_R1", "fft, 1 rev, SNR 20 dB"), ("zoom_R1", "zoom, 1 rev, SNR 20 dB"),
                     ("zoom_R300", "zoom, 300-rev average, SNR 20 dB")):
        k = f"{key}_b1_median_hz"
        if k in shift_rows[0]:
            y = np.array([r[k] for r in shift_rows])
            s = np.array([r[f"{key}_b1_std_hz"] for r in shift_rows])
            ax.errorbar(cases, y, yerr=s, fmt=".--", capsize=2, lw=0.8, label=f"{lab} (median ± std)")
    ax.set_xlabel("crack case (Paper VI Table 1)")
    ax.set_ylabel("third-peak shift, block 1 (Hz)")
    ax.set_title("single-contact block of the cracked tooth", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    ax = axes[1]
    for est in dict.fromkeys(r["estimator"] for r in det_rows):
        sel = [r for r in det_rows if r["estimator"] == est]
        ax.plot([r["case"] for r in sel], [r["p_detect"] for r in sel], "o-", ms=3, label=est)
    ax.axhline(0.5, c="k", lw=0.6, ls=":")
    ax.set_xlabel("crack case (Paper VI Table 1)")
    ax.set_ylabel("detection probability at 1 % false alarms")
    ax.set_title("detection at SNR 20 dB", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    fig.suptitle("Paper VI Fig. 10 reproduced: third-peak shift vs crack case, and detectability", fontsize=10)
    files.append(save(fig, os.path.join(out, "paper6_fig10_shift.png")))
    return files


# -------------------------------------------------------------------------------------------- run


def run(out, *, seed: int = 0, n_healthy: int = 1000, n_draws: int = 200) -> list[str]:
    """The whole Paper VI study into ``out``: four CSV tables, the summary, three figures."""
    t0 = time.perf_counter()
    sig = signals(seed=seed)
    ms = sig["ms"]
    bd = third_peak_band(sig["system"], float(ms.km.min()), float(ms.km.max()))
    band = (bd["band_lo_hz"], bd["band_hi_hz"])
    shift_rows, det_rows = shift_study(sig, band, n_healthy=n_healthy, n_draws=n_draws, seed=seed)
    s50, s90 = smallest_detected(det_rows), smallest_detected(det_rows, 0.9)
    tables = {"paper6_band.csv": [bd], "paper6_shift.csv": shift_rows, "paper6_detection.csv": det_rows,
              "paper6_smallest_detected.csv": [{"estimator": k, "smallest_q0_mm_p50": v, "smallest_q0_mm_p90": s90[k]}
                                               for k, v in s50.items()]}
    return C.save_study(out, "paper6", tables, figures(maps(sig, band), frfs(sig), shift_rows, det_rows, out),
                        markdown(bd, shift_rows, det_rows), t0)
