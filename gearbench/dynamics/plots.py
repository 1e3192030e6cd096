"""Plots of the dynamic simulator (PNG through :mod:`gearbench.plotting`: no pyplot state)."""

from __future__ import annotations

import os

import numpy as np

from ..plotting import save, subplots


def spectrum(x, fs):
    """One-sided amplitude spectrum of the mean-removed ``x`` (Hann window): (f Hz, |X| m)."""
    x = np.asarray(x, float) - np.mean(x)
    w = np.hanning(x.size)
    spec = np.abs(np.fft.rfft(x * w)) * 2.0 / w.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs), spec


#: default upper frequency of the spectrum plot (Hz): above set A's 6.7 and 12.6 kHz modes and the
#: first mesh harmonics at the datasets' speeds
SPECTRUM_FMAX = 15e3


def spectrum_limit(fs: float, fmax: float | None = None) -> float:
    """Upper frequency (Hz) of the spectrum plot: ``fmax`` (default :data:`SPECTRUM_FMAX`), at most Nyquist."""
    limit = SPECTRUM_FMAX if fmax is None else float(fmax)
    if not limit > 0:
        raise ValueError(f"fmax = {fmax!r} Hz is outside the allowed range (0, fs/2 = {fs / 2:g}]")
    return min(limit, fs / 2)


def plot_records(records, healthy, out_dir, labels=None, fmax=None):
    """Write time signal, spectrum and residual PNGs of each record into ``out_dir``; return the paths.

    The spectrum is drawn on a log amplitude scale up to :func:`spectrum_limit` (so the structural modes
    beside the mesh harmonics show); the residual is cracked − healthy, time-aligned (seed Paper II
    Figs. 11 and 14).
    """
    os.makedirs(out_dir, exist_ok=True)
    labels = labels or [f"case {r.case_index + 1}" for r in records]
    paths = []
    for name in ("time", "spectrum", "residual"):
        fig, axes = subplots(len(records), 1, figsize=(8, 2.2 * len(records)), squeeze=False)
        for ax, rec, lab in zip(axes[:, 0], records, labels, strict=True):
            t = rec.time
            if name == "time":
                ax.plot(t, rec.yp * 1e6, lw=0.5)
                ax.set_ylabel("yp (µm)")
            elif name == "spectrum":
                f, a = spectrum(rec.yp, rec.fs)
                m = (f > 0) & (f <= spectrum_limit(rec.fs, fmax))
                ax.semilogy(f[m], np.maximum(a[m], 1e-30) * 1e6, lw=0.6)
                ax.set_ylabel("|Yp| (µm)")
            else:
                ax.plot(t, (rec.yp - healthy.yp) * 1e6, lw=0.5)
                ax.set_ylabel("residual (µm)")
            ax.set_title(lab, fontsize=9)
        axes[-1, 0].set_xlabel("frequency (Hz)" if name == "spectrum" else "time (s)")
        fig.tight_layout()
        paths.append(save(fig, os.path.join(out_dir, f"{name}.png"), dpi=110))
    return paths


def plot_frf(curves, path, eig=None):
    """Receptance curves {label: (f, H)} on a log scale (seed Paper II Figs. 16–17)."""
    fig, ax = subplots(figsize=(8, 4))
    for lab, (f, h) in curves.items():
        ax.semilogy(f, np.abs(h), lw=0.8, label=lab)
    for fr in eig or ():
        ax.axvline(fr, color="0.8", lw=0.5, zorder=0)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|receptance| yp/Fy (m/N)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path, dpi=110)


def plot_campbell(cb, path, system=None):
    """Campbell diagram: eigenfrequencies against pinion speed (seed Paper IV Fig. 9)."""
    fig, ax = subplots(figsize=(7, 5))
    rpm = cb.speeds * 60 / (2 * np.pi)
    for j in range(cb.frequencies.shape[1]):
        ax.plot(rpm, cb.frequencies[:, j], lw=1.0)
    if system is not None:
        ax.axvline(system.speed_p * 60 / (2 * np.pi), color="k", ls="--", lw=0.6, label="running speed")
        ax.plot(rpm, cb.speeds / (2 * np.pi) * system.pinion.n_teeth, "k:", lw=0.8, label="mesh frequency")
        ax.legend(fontsize=8)
    ax.set_xlabel("pinion speed (rpm)")
    ax.set_ylabel("eigenfrequency (Hz)")
    ax.set_title("gyroscopic terms " + ("on" if cb.gyroscopic else "off"), fontsize=9)
    fig.tight_layout()
    return save(fig, path, dpi=110)
