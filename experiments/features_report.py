"""Generated facts of the README's "Signals and features" section.

    python experiments/features_report.py [--config quick] [--out docs/features]
                                          [--trials 200] [--skip-screen]

Writes, under ``--out``:

- ``columns.md``: the columns of the benchmark feature table by group (computed by
  :func:`gearbench.bench.featurize.feature_rows` on two synthetic records) and FEATURES_VERSION;
- ``screen_full.md``: every column of the feature table of the config's first dataset as a single
  threshold indicator: its orientation (larger = cracked, or the opposite) is taken from the
  training units (even unit index), its AUROC (cracked vs healthy) from the other units, overall
  and at the smallest crack depth; sorted, new columns of FEATURES_VERSION 2 marked;
  ``screen.md``: its first ``--top`` rows and the new columns recommended as threshold detectors
  (the best new columns of each indicator family by held-out AUROC);
- ``stft_resolution.md``: what the segment-STFT can resolve (Paper VI): the block-FFT grid, three
  close tones read by the plain FFT and the zoomed spectrum, two tones 1 kHz apart, the standard
  deviation of the zoom and matrix-pencil estimates at 20 dB SNR against the Cramér–Rao bound
  (``--trials`` noise draws), and the revolutions a synchronous average needs for a 1 Hz standard
  deviation.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from gearbench._io import write_text
from gearbench.bench import featurize as FZ
from gearbench.features import stft

FS = 200e3
NEW_GROUPS = ("demod_", "energy_operator", "_wp_energy_", "sk_", "ses_order", "residual_m2", "residual_m4")


def _group(col: str) -> str:
    for prefix, name in (("raw_", "raw record statistics"), ("tsa_sideband", "TSA sidebands"),
                         ("tsa_energy", "energy operator"), ("residual_energy", "energy operator"),
                         ("tsa_", "TSA statistics"), ("difference_", "difference signal"),
                         ("residual_wp", "wavelet packets (residual)"), ("residual_m", "residual moments (NA4*)"),
                         ("residual_", "residual statistics"), ("sb_", "raw-spectrum sidebands"),
                         ("demod_", "narrowband demodulation (TSA, dominant mesh harmonic)"),
                         ("sk_", "fast kurtogram (raw record)"), ("ses_", "squared envelope spectrum (kurtogram band)"),
                         ("stft_", "segment STFT (Paper VI)"), ("op_", "operating point")):
        if col.startswith(prefix):
            return name
    return "other"


def columns_md() -> str:
    rng = np.random.default_rng(0)
    spr = 1250
    x = rng.standard_normal((2, 2 * spr)) + np.cos(2 * np.pi * 25 * np.arange(2 * spr) / spr)
    cols = [*FZ.feature_rows(x, [0.0, 1.0], 50e3, 40.0, 25, 1.63).columns, "op_speed_rpm", "op_load_nm"]
    groups: dict[str, list[str]] = {}
    for c in cols:
        groups.setdefault(_group(c), []).append(c)
    lines = [f"Feature table `FEATURES_VERSION = {FZ.FEATURES_VERSION}`: {len(cols)} columns "
             f"({sum(_is_new(c) for c in cols)} new in version 2).", "", "| group | columns |", "|---|---|"]
    lines += [f"| {g} | {', '.join(f'`{c}`' for c in cs)} |" for g, cs in groups.items()]
    return "\n".join(lines) + "\n"


def _is_new(col: str) -> bool:
    return any(p in col for p in NEW_GROUPS)


FAMILIES = (("demodulation", "demod_"), ("energy operator", "energy_operator"), ("wavelet packets", "_wp_energy_"),
            ("kurtogram", "sk_"), ("envelope spectrum", "ses_order"), ("residual moments", "residual_m"))


def screen_md(config: str, top: int) -> tuple[str, str]:
    from gearbench.bench.config import load_config
    from gearbench.bench.metrics import auroc
    from gearbench.datasets import Dataset, build

    cfg = load_config(config)
    name, spec = next(iter(cfg.datasets.items()))
    ds = Dataset.open(build(spec, cfg.datasets_dir, progress=False))
    table = FZ.featurize(ds, progress=False)
    meta = ds.meta
    train = (meta["unit"] % 2 == 0).to_numpy()
    y = meta["cracked"].to_numpy()
    d_min = min(d for d in spec.depths_mm if d > 0)
    early = (~y) | (meta["depth_mm"].to_numpy() == d_min)
    rows = []
    for c in table.columns:
        if c.startswith("op_"):
            continue
        v = table[c].to_numpy()
        sign = 1.0 if np.median(v[train & y]) >= np.median(v[train & ~y]) else -1.0
        te = ~train
        rows.append((auroc(y[te], sign * v[te]), auroc(y[te & early], sign * v[te & early]), c, sign))
    rows.sort(key=lambda r: -r[0])
    head = [f"Single-column AUROC on dataset `{name}` ({ds.spec.n_records} recordings, {spec.units} units; "
             f"orientation from the {int(train.sum())} recordings of the even units, AUROC on the "
             f"{int((~train).sum())} of the odd units; early = healthy vs depth {d_min:g} mm).  "
             "**new** = FEATURES_VERSION 2.", "",
             "| column | larger means | AUROC | AUROC early |", "|---|---|---|---|"]
    body = [f"| `{c}`{' **new**' if _is_new(c) else ''} | {'cracked' if sign > 0 else 'healthy'} | "
            f"{a:.3f} | {ae:.3f} |" for a, ae, c, sign in rows]
    best = []
    for family, key in FAMILIES:
        cand = [r for r in rows if key in r[2] and _is_new(r[2])]
        if cand:
            a, ae, c, _ = cand[0]
            best.append((a, f"`{c}` ({family}: {a:.3f}, early {ae:.3f})"))
    rec = [t for a, t in sorted(best, reverse=True) if a > 0.6]
    short = [*head, *body[:top], "", f"(first {top} of {len(body)} columns; all in `docs/features/screen_full.md`.)",
             "", "Best new column of each family, by held-out AUROC (recommended as threshold detectors where "
             "above 0.6): " + ("; ".join(rec) if rec else "none above 0.6") + "."]
    return "\n".join(short) + "\n", "\n".join(head + body) + "\n"


def stft_resolution_md(trials: int) -> str:
    n = 74
    seg = stft.segments_from_edges([0, n, 2 * n], samples_per_rev=2 * n)

    def one_block(y, method, **kw):
        rev = np.r_[y, np.zeros(y.size)][None]
        return stft.block_peak_frequencies(rev, FS, 2 * y.size, seg, method=method, band=(5000, 20000), rank=1,
                                           **kw)[0, 0]

    def tone(f0, phase=0.3):
        return np.cos(2 * np.pi * f0 * np.arange(n) / FS + phase)

    fft = {f0: one_block(tone(f0), "fft") for f0 in (8000.0, 8002.0, 8050.0)}
    zoom = {f0: one_block(tone(f0), "zoom") for f0 in (8000.0, 8002.0, 8050.0)}
    pair = one_block(tone(8000.0) + tone(9000.0, 1.1), "zoom")
    rng = np.random.default_rng(1)
    snr = 100.0
    crlb = FS * math.sqrt(12 / ((2 * math.pi) ** 2 * snr * n * (n**2 - 1)))
    z_est, p_est = [], []
    for _ in range(trials):
        y = tone(8000.0, rng.uniform(0, 2 * math.pi)) + math.sqrt(0.5 / snr) * rng.standard_normal(n)
        z_est.append(one_block(y, "zoom"))
        p_est.append(stft.matrix_pencil(y, FS, 1)[0][0])
    sz, sp = float(np.std(z_est)), float(np.std(p_est))
    lines = [f"Segment-STFT resolution on one single-contact block of set A ({n} samples at {FS / 1e3:g} kHz):", "",
             "| quantity | value |", "|---|---|",
             f"| block-FFT bin spacing fs/N | {FS / n:.0f} Hz |",
             "| tones at 8000 / 8002 / 8050 Hz read by the block FFT (the seed) | "
             + " / ".join(f"{fft[f]:.0f}" for f in fft) + " Hz |",
             "| the same read by the zoomed spectrum (Hann, 8192-point padding, parabolic peak) | "
             + " / ".join(f"{zoom[f]:.0f}" for f in zoom) + " Hz |",
             f"| two equal tones at 8000 and 9000 Hz, zoomed spectrum: first peak | {pair:.0f} Hz (one merged peak) |",
             f"| 20 dB SNR, one 8 kHz tone, {trials} noise draws: standard deviation, zoom | {sz:.1f} Hz |",
             f"| same, matrix pencil (1 component) | {sp:.1f} Hz |",
             f"| Cramér–Rao bound | {crlb:.1f} Hz |",
             f"| revolutions averaged for a 1 Hz standard deviation (pencil: σ²/1 Hz²) | {math.ceil(sp**2):d} |"]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--config", default="quick",
                    help="benchmark config whose first dataset is screened")
    ap.add_argument("--out", default="docs/features", help="folder of the generated files")
    ap.add_argument("--trials", type=int, default=200, help="noise draws of the resolution study")
    ap.add_argument("--top", type=int, default=12, help="rows of screen.md")
    ap.add_argument("--skip-screen", action="store_true", help="do not build/featurize the dataset (no screen.md)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    files = {"columns.md": columns_md(), "stft_resolution.md": stft_resolution_md(args.trials)}
    if not args.skip_screen:
        files["screen.md"], files["screen_full.md"] = screen_md(args.config, args.top)
    for name, text in files.items():
        write_text(out / name, text)
        print(f"wrote {out / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
