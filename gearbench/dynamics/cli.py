"""Sub-commands ``simulate``, ``modal`` and ``campbell`` of the ``gearbench`` command."""

from __future__ import annotations

import json
import logging

import numpy as np

log = logging.getLogger(__name__)


def _floats(text: str, name: str) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError as exc:
        raise ValueError(f"{name} = {text!r}: expected comma-separated numbers") from exc
    if not vals:
        raise ValueError(f"{name} = {text!r}: give at least one value")
    return vals


def cmd_simulate(args) -> int:
    """Run ``gearbench simulate``: simulate cases of a scenario, print a summary, save and plot."""
    from .. import presets
    from ..crack import case_series, parse_case_numbers
    from .settings import SimulationSettings
    from .simulate import simulate
    system = presets.get(args.preset)
    all_cases = case_series(args.scenario, system)
    idx = parse_case_numbers(args.cases, len(all_cases))
    run_idx = idx if 1 in idx else [1, *idx]       # the healthy case for the residual
    cracks = [all_cases[i - 1] for i in run_idx]
    if not args.revs > 1:
        raise ValueError(f"--revs = {args.revs:g}: the first revolution is dropped (start-up transient), so "
                         "give more than 1 (e.g. --revs 1.5)")
    settings = SimulationSettings(model=args.model, revolutions=args.revs, fs=args.fs, method=args.method)
    recs = simulate(system, cracks, settings, snr_db=args.snr, seed=args.seed)
    healthy = recs[run_idx.index(1)]
    shown = [recs[run_idx.index(i)] for i in idx]
    for i, r in zip(idx, shown, strict=True):
        res = r.yp - healthy.yp
        print(f"case {i:2d}: {r.crack.describe() if r.crack else 'healthy'}; yp mean "
              f"{r.yp.mean():.4e} m, RMS(yp − mean) {np.std(r.yp):.4e} m, residual RMS "
              f"{np.sqrt(np.mean((res - res.mean()) ** 2)):.4e} m")
    prov = recs[0].provenance
    print(f"{len(recs)} cases, {recs[0].n_samples} samples each at {args.fs:g} Hz; substeps "
          f"{prov['substeps']}, error estimate {prov['error_estimate']}; {prov['wall_time_s']:.2f} s")
    if args.out:
        from .._io import atomic_path
        # a file object: savez would append ".npz" to the temporary name
        with atomic_path(args.out) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(
                fh, yp=np.stack([r.yp for r in shown]), healthy=healthy.yp, angle=shown[0].angle,
                fs=args.fs, cases=np.array(idx), provenance=json.dumps(prov, default=str))
        print(f"wrote {args.out}")
    if args.plot:
        from .plots import plot_records
        for p in plot_records(shown, healthy, args.plot, labels=[f"case {i}" for i in idx], fmax=args.fmax):
            print(f"wrote {p}")
    return 0


def cmd_modal(args) -> int:
    """Run ``gearbench modal``: eigenfrequencies and FRF peaks at each mesh stiffness, and a plot."""
    from .. import presets
    from .modal import frf, modes, peak_frequencies
    system = presets.get(args.preset)
    kms = _floats(args.km, "km")
    freqs = np.linspace(10.0, args.fmax, 8000)
    curves = {}
    for km in kms:
        md = modes(system, args.model, km)
        f, h = frf(system, args.model, km, freqs)
        curves[f"Km = {km:.3g} N/m"] = (f, h)
        print(f"Km = {km:.4g} N/m: eigenfrequencies (Hz) "
              + ", ".join(f"{x:.1f}" for x in md.frequencies if x > 0)
              + "; FRF peaks (Hz) " + ", ".join(f"{x:.1f}" for x in peak_frequencies(f, h)))
    if args.plot:
        from .plots import plot_frf
        print(f"wrote {plot_frf(curves, args.plot)}")
    return 0


def cmd_campbell(args) -> int:
    """Run ``gearbench campbell``: eigenfrequencies against pinion speed, and a plot."""
    from .. import presets
    from .modal import campbell
    system = presets.get(args.preset)
    speeds = np.linspace(0.0, args.speed_factor * system.speed_p, 41)
    cb = campbell(system, speeds, model=args.model, gyroscopic=not args.no_gyro)
    var = np.ptp(cb.frequencies, axis=0)
    for j, (f0, dv) in enumerate(zip(cb.frequencies[0], var, strict=True)):
        print(f"mode {j + 1:2d}: {f0:10.1f} Hz at rest, varies by {dv:8.2f} Hz up to "
              f"{speeds[-1] * 60 / (2 * np.pi):.0f} rpm")
    if args.plot:
        from .plots import plot_campbell
        print(f"wrote {plot_campbell(cb, args.plot, system)}")
    return 0


def register(subparsers) -> None:
    """Add the dynamics sub-commands to the ``gearbench`` command."""
    import argparse

    from .. import _settings as T
    from ..crack import SCENARIOS
    from ..stiffness.mesh import DEFAULT_METHOD, parse_method
    from .modal import GYROSCOPIC_MODEL
    from .models import MODELS
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = subparsers.add_parser("simulate", help="simulate crack cases and write signals / plots", formatter_class=fmt,
                              description="Simulate cases of the preset's case series with a lumped dynamic "
                                          "model; print a summary, optionally save the signals and plot them.")
    p.add_argument("--preset", default="A", help="parameter set (A, B)")
    p.add_argument("--scenario", default="depth_and_length", choices=SCENARIOS, help="crack propagation scenario")
    p.add_argument("--cases", default="1,12,20",
                   help="case numbers ('1,12,20', '1-5,20' or 'all'; 1-based) of the preset's case series "
                        "(gearbench.crack.case_series: Paper II for A, the Paper IV grid for B)")
    p.add_argument("--model", default=T.default("model"), choices=MODELS, help="dynamic model (degrees of freedom)")
    p.add_argument("--revs", type=float, default=T.default("revolutions"), help="pinion revolutions (first dropped)")
    p.add_argument("--fs", type=float, default=T.default("fs"), help="sampling rate (Hz)")
    p.add_argument("--snr", type=float, default=None, help="measurement noise SNR (dB)")
    p.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    p.add_argument("--method", type=parse_method, default=DEFAULT_METHOD, choices=T.METHODS,
                   help="cracked-tooth stiffness: fem (FEM table) or PEM method 1, 2, 3")
    p.add_argument("--out", default=None, help="write signals to this .npz")
    p.add_argument("--plot", default=None, metavar="DIR", help="write time/spectrum/residual PNGs")
    p.add_argument("--fmax", type=float, default=None,
                   help="upper frequency of the spectrum plot, Hz (None: 15 kHz, at most Nyquist)")
    p.set_defaults(func=cmd_simulate)

    p = subparsers.add_parser("modal", help="eigenfrequencies and FRF at given mesh stiffnesses", formatter_class=fmt,
                              description="Eigenfrequencies and the receptance yp/Fy of a model at constant "
                                          "mesh stiffnesses.")
    p.add_argument("--preset", default="A", help="parameter set (A, B)")
    p.add_argument("--model", default=T.default("model"), choices=MODELS, help="dynamic model (degrees of freedom)")
    p.add_argument("--km", default="3.55e8,1.99e8", help="comma-separated Km values (N/m)")
    p.add_argument("--fmax", type=float, default=20e3, help="highest FRF frequency (Hz)")
    p.add_argument("--plot", default=None, help="write the FRF plot (PNG)")
    p.set_defaults(func=cmd_modal)

    p = subparsers.add_parser("campbell", help="Campbell diagram of the 12-DOF model", formatter_class=fmt,
                              description="Eigenfrequencies against pinion speed (gyroscopic terms of the "
                                          "12-DOF model).")
    p.add_argument("--preset", default="B", help="parameter set (A, B)")
    p.add_argument("--model", default=GYROSCOPIC_MODEL, choices=MODELS, help="dynamic model (degrees of freedom)")
    p.add_argument("--speed-factor", type=float, default=10.0,
                   help="highest speed as a multiple of the preset speed")
    p.add_argument("--no-gyro", action="store_true", help="switch the gyroscopic terms off")
    p.add_argument("--plot", default=None, help="write the diagram (PNG)")
    p.set_defaults(func=cmd_campbell)
