"""Benchmark of the feature code: standard set, diagnostic set, segment-STFT batching, feature table.

    python experiments/perf/bench_features.py [--records 1000] [--revs 3] [--table-records 448]
                                              [--repeat 1] [--out docs/features/bench_features.txt]

A. ``StandardFeatures`` on 1000 synthetic set A records of 3 revolutions (200 kHz, 40 Hz pinion,
   25 teeth → 15 000 samples): gearbench (fit = NA4 baseline pass, transform) against a plain
   NumPy/SciPy reference that computes the same 29 features record by record (scipy.stats for the
   moments, a full complex FFT per record and per TSA, explicit order masks); both must agree.
   Also ``transform`` against its bare computation (``_compute``: the transform before the
   per-record finiteness/constant checks were added), so the cost of the checks shows.
B. ``DiagnosticFeatures`` (demodulation, energy operator, wavelet packets, kurtogram, envelope
   spectrum) on the same records.
C. Segment-STFT drop features of the benchmark table on quick-like records (50 kHz, 2400 and
   3000 rpm, 2 revolutions, random start angle): the per-record loop of FEATURES_VERSION 1 (one
   record at a time, ``scipy.signal.find_peaks`` per block, 8192-point zoom; reproduced below)
   against the batched version (all records of a speed at once, one FFT per block, a numba peak
   kernel) with the same 8192-point zoom — both must give the same numbers — and with the table's
   zoom grid of 24.4 Hz (2048 points at 50 kHz, FEATURES_VERSION 2).
D. The whole feature table (:func:`gearbench.bench.featurize.feature_rows`) on those records.

Times are the minimum over ``--repeat`` runs; ratios are from the same run.
"""

from __future__ import annotations

import argparse
import io
import math
import time

import numpy as np
import scipy.stats

from gearbench.bench.featurize import (
    STFT_BAND,
    align_to_tachometer,
    aligned_revolutions,
    feature_rows,
    stft_drop_table,
    zoom_nfft,
)
from gearbench.features import DiagnosticFeatures, StandardFeatures
from gearbench.features.stft import contact_segments, peak_frequency
from gearbench.signals import add_noise

FS, FR, Z, SPR = 200e3, 40.0, 25, 5000
H, K = 3, 3
CR = 1.63


def synthetic(n_records: int, n_revs: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n_revs * SPR) / FS
    theta = 2 * np.pi * FR * t
    depth = rng.uniform(0, 1, (n_records, 1))             # crack severity per record
    bump = np.exp(-((np.mod(theta, 2 * np.pi) - 0.2) ** 2) / 0.01)
    x = np.zeros((n_records, t.size))
    for h in range(1, 6):
        x += (1.0 / h) * (1 + 0.3 * depth * bump) * np.cos(h * Z * theta + 0.4 * h)
    return add_noise(x, 20.0, rng)


def reference(X: np.ndarray) -> np.ndarray:
    """The same features with plain NumPy/SciPy, one record at a time."""
    n = X.shape[1]
    R = n // SPR
    drop_d = {0, 1} | {h * Z + m for h in range(1, SPR // (2 * Z) + 1) for m in (-1, 0, 1)}
    drop_r = {0, 1} | {h * Z for h in range(1, SPR // (2 * Z) + 1)}

    def stats6(x):
        c = x - x.mean()
        pk = np.max(np.abs(c))
        rms = np.std(x)
        return [rms, scipy.stats.kurtosis(x, fisher=False), pk / rms, scipy.stats.skew(x), pk, np.ptp(x)]

    def drop(spec, orders):
        s = spec.copy()
        for o in orders:
            if o <= SPR // 2:
                s[o] = 0
                s[-o] = 0
        return np.real(np.fft.ifft(s))

    rows, res_var = [], []
    for x in X:
        s = x[: R * SPR].reshape(R, SPR).mean(axis=0)
        S = np.fft.fft(s)
        amp = 2 * np.abs(S) / SPR
        d = drop(S, drop_d)
        r = drop(S, drop_r)
        reg = s - d - s.mean()
        fm0 = np.ptp(s) / sum(amp[h * Z] for h in range(1, (SPR - 1) // 2 // Z + 1))
        A = 2 * np.abs(np.fft.fft(x)) / n
        sb = []
        for h in range(1, H + 1):
            ks = list(range(-K, 0)) + list(range(1, K + 1))
            bins = [round(float((h * Z * FR + k * FR) * n / FS)) for k in ks]
            sb += [A[bins].max(), A[bins].sum()]
        m2 = np.mean((d - d.mean()) ** 2)
        row = (stats6(x) + stats6(s) + [fm0, scipy.stats.kurtosis(d, fisher=False),
               np.mean((d - d.mean()) ** 6) / m2**3, np.mean((d - d.mean()) ** 8) / m2**4,
               np.std(d) / np.sqrt(np.mean(reg**2))]
               + stats6(r)[:3] + [np.mean((r - r.mean()) ** 4)] + sb
               + [(amp[Z - 1] + amp[Z + 1]) / 2, (amp[Z - 1] + amp[Z + 1]) / np.std(s)])
        rows.append(row)
        res_var.append(np.var(r))
    out = np.array(rows)
    out[:, 20] /= np.mean(res_var) ** 2          # NA4 baseline: the same records (fit = transform set)
    return out


# ------------------------------------------------------------------ C: quick-like records, STFT

QFS, QREVS = 50e3, 2


def quick_like(n_records: int, speed_rpm: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Records like the quick benchmark's: mesh harmonics, a 10–12.6 kHz mode rung at every tooth
    entry (softer at the cracked tooth in half of the records), noise at 20 dB, random start angle."""
    rng = np.random.default_rng(seed)
    spr = round(float(QFS * 60 / speed_rpm))
    n = QREVS * spr
    start = rng.uniform(0, 2 * np.pi, n_records)
    theta = start[:, None] + 2 * np.pi * np.arange(n)[None, :] / spr
    x = sum((1.0 / h) * np.cos(h * Z * theta + 0.4 * h) for h in range(1, 4))
    tooth_phase = np.mod(theta * Z / (2 * np.pi), 1.0) / (Z * speed_rpm / 60)       # s since the last tooth entry
    tooth = np.floor(np.mod(theta, 2 * np.pi) * Z / (2 * np.pi))
    cracked = (rng.uniform(size=n_records) < 0.5)[:, None] & (tooth == 0)
    f = np.where(cracked, 10.1e3, 12.6e3)
    x = x + 0.3 * np.exp(-800 * tooth_phase) * np.sin(2 * np.pi * f * tooth_phase)
    return add_noise(x, 20.0, rng), start


def stft_per_record_v1(x, start, fs, spr):
    """FEATURES_VERSION 1: one record at a time, the block loop with scipy peaks (as it was)."""
    from scipy.signal import get_window

    seg = contact_segments(CR, Z)
    kinds = np.array(seg.kind)
    e = seg.sample_edges(spr)
    out = []
    for xi, a in zip(x, start, strict=True):
        xa = align_to_tachometer(xi, float(a), spr)[None, :]
        row = {}
        for name, method, sync in (("seed", "fft", False), ("zoom", "zoom", True)):
            R = xa.shape[1] // spr if sync else 1
            rev = xa[:, : R * spr].reshape(1, R, spr).mean(axis=1)
            f = np.full(seg.n_blocks, np.nan)
            for b in range(seg.n_blocks):
                blk = rev[:, e[b]: e[b + 1]]
                nb = blk.shape[1]
                blk = blk - blk.mean(axis=1, keepdims=True)
                n_fft = nb if method == "fft" else 8192
                w = np.ones(nb) if method == "fft" else get_window("hann", nb, fftbins=False)
                amp = np.abs(np.fft.rfft(blk * w, n=n_fft, axis=1))
                freqs = np.fft.rfftfreq(n_fft, 1.0 / fs)
                f[b] = peak_frequency(freqs, amp[0], STFT_BAND, 1, 0.05, interpolate=method == "zoom")
            for kind in ("single", "double"):
                fk = f[kinds == kind]
                ok = np.isfinite(fk)
                row[f"stft_{name}_drop_{kind}"] = float(np.max(np.median(fk[ok]) - fk[ok])) if ok.sum() >= 3 else 0.0
        out.append(row)
    return {k: np.array([r[k] for r in out]) for k in out[0]}


def stft_batched(x, start, fs, spr, nfft=None):
    first, mean = aligned_revolutions(x, start, spr)
    return stft_drop_table(first, mean, fs, spr, CR, Z, nfft=nfft)


def _best(fn, repeat):
    best, got = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        got = fn()
        best = min(best, time.perf_counter() - t0)
    return best, got


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--records", type=int, default=1000, help="set A records of parts A and B")
    ap.add_argument("--revs", type=int, default=3, help="revolutions per record of parts A and B")
    ap.add_argument("--table-records", type=int, default=448, help="quick-like records per speed (parts C, D)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per timing (the minimum is kept)")
    ap.add_argument("--out", default=None, help="also write the report to this file")
    args = ap.parse_args(argv)
    buf = io.StringIO()

    def say(text=""):
        print(text)
        buf.write(text + "\n")

    X = synthetic(args.records, args.revs)
    say(f"A/B: {args.records} records × {X.shape[1]} samples ({X.nbytes / 2**20:.0f} MiB), fs = {FS:g} Hz, "
        f"{args.revs} revolutions each")
    est = StandardFeatures(fs=FS, shaft_frequency=FR, n_teeth=Z)
    diag = DiagnosticFeatures(fs=FS, shaft_frequency=FR, n_teeth=Z)
    est.fit(X[:8]).transform(X[:8])      # warm-up (imports)
    diag.fit(X[:8]).transform(X[:8])
    t_fit, _ = _best(lambda: est.fit(X), args.repeat)
    t_tr, got = _best(lambda: est.transform(X), args.repeat)
    t_bare, bare = _best(lambda: est._compute(X), args.repeat)
    t_ref, want = _best(lambda: reference(X), args.repeat)
    t_diag, dvals = _best(lambda: diag.fit(X).transform(X), args.repeat)
    err = np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-12))
    g = t_fit + t_tr
    say(f"{'A. standard set (29 features)':52s} {'time (s)':>9s} {'records/s':>10s}")
    for label, t in (("gearbench StandardFeatures.fit", t_fit), ("gearbench StandardFeatures.transform", t_tr),
                     ("  of which the bare computation (_compute)", t_bare), ("gearbench fit + transform", g),
                     ("NumPy/SciPy per-record reference", t_ref)):
        say(f"{label:52s} {t:9.3f} {args.records / t:10.0f}")
    say(f"ratio reference / gearbench (fit + transform): {t_ref / g:.1f}x; max relative difference {err:.2e}; "
        f"record checks cost {100 * (t_tr / t_bare - 1):+.1f} % of transform; identical to the bare computation: "
        f"{np.array_equal(got, bare)}")
    say(f"{'B. diagnostic set (' + str(dvals.shape[1]) + ' features), fit + transform':52s} {t_diag:9.3f} "
        f"{args.records / t_diag:10.0f}")
    say()

    parts, total = [], {"v1": 0.0, "batched": 0.0, "grid": 0.0, "table": 0.0}
    diff, n_tab = 0.0, 0
    for k, speed in enumerate((2400.0, 3000.0)):
        spr = round(float(QFS * 60 / speed))
        x, start = quick_like(args.table_records, speed, seed=10 + k)
        stft_batched(x[:4], start[:4], QFS, spr)            # warm-up (numba kernel from cache)
        feature_rows(x[:4], start[:4], QFS, speed / 60, Z, CR)
        t1, old = _best(lambda x=x, start=start, spr=spr: stft_per_record_v1(x, start, QFS, spr), args.repeat)
        t2, new = _best(lambda x=x, start=start, spr=spr: stft_batched(x, start, QFS, spr, 8192), args.repeat)
        t4, _ = _best(lambda x=x, start=start, spr=spr: stft_batched(x, start, QFS, spr), args.repeat)
        t3, tab = _best(lambda x=x, start=start, speed=speed: feature_rows(x, start, QFS, speed / 60, Z, CR),
                        args.repeat)
        diff = max(diff, max(float(np.max(np.abs(old[c] - new[c]))) for c in old))
        total["v1"] += t1
        total["batched"] += t2
        total["grid"] += t4
        total["table"] += t3
        n_tab = tab.shape[1]
        parts.append(speed)
    n = 2 * args.table_records
    say(f"C/D: {n} quick-like records ({args.table_records} per speed at {', '.join(f'{s:g}' for s in parts)} rpm), "
        f"fs = {QFS:g} Hz, {QREVS} revolutions, random start angle")
    say(f"{'C. segment-STFT drop features (4 columns)':52s} {'time (s)':>9s} {'records/s':>10s}")
    say(f"{'per-record loop (FEATURES_VERSION 1)':52s} {total['v1']:9.3f} {n / total['v1']:10.0f}")
    say(f"{'batched per speed, same 8192-point zoom':52s} {total['batched']:9.3f} {n / total['batched']:10.0f}")
    say(f"{'batched, 24.4 Hz zoom grid (' + str(zoom_nfft(QFS)) + ' points: the table)':52s} {total['grid']:9.3f} "
        f"{n / total['grid']:10.0f}")
    say(f"speed-up {total['v1'] / total['batched']:.1f}x at the same definition (max |difference| {diff:.3g} Hz), "
        f"{total['v1'] / total['grid']:.1f}x with the table's grid")
    say(f"{'D. whole feature table (' + str(n_tab) + ' columns per record)':52s} {total['table']:9.3f} "
        f"{n / total['table']:10.0f}")
    if args.out:
        from gearbench._io import write_text

        write_text(args.out, buf.getvalue())
        print(f"wrote {args.out}")
    return 0 if err < 1e-6 and diff == 0.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
