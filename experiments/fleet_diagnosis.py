"""Why ``gearbench/GearFleet-v0`` leaves little headroom: crack timing, observability, where the cost goes.

    nice -n 10 python experiments/fleet_diagnosis.py [--episodes 100] [--out docs/policies/fleet_diagnosis.md]

Four measurements, all from the environment's own model (:class:`gearbench.envs.fleet.FleetModel`):

1. arrest and failure depths of every growth table (nominal and peak stress of each load);
2. steps to failure from a given depth at each (speed, load), median Paris C, load peaks included;
3. the depth from which the monitoring features separate from a healthy gearbox at each operating point:
   Mahalanobis distance of the bank's mean feature vector from the healthy one > 3 (all features, healthy
   covariance of the bank's noise draws) and the same for the average of n records (covariance / n, the
   noise of a longer averaged measurement); and the inspection's probability of detection at those depths;
4. where the cost goes for the true-state bound, the belief reference and the best heuristic, with the
   parameters tuned in ``docs/policies/fleet.md`` (v0) and ``docs/policies/fleet_v1.md`` (v1), evaluated on
   ``--episodes`` episodes of evaluation bank 1: failures, replacements, inspections, lost production split
   into stand-stills (replacements, inspections), down units waiting and derating / unserved requests.
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import logging  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import baselines.policies  # noqa: E402,F401  (registers the fleet policies)
from gearbench.envs import fleet_evaluation as fe  # noqa: E402
from gearbench.envs import policies as registry  # noqa: E402
from gearbench.envs.degradation import CrackState, EpisodeMaterial  # noqa: E402
from gearbench.envs.fleet import V1_DEFAULTS, FleetModel  # noqa: E402

log = logging.getLogger("fleet_diagnosis")
INF = float("inf")
#: The tuned parameters published in docs/policies/fleet.md (v0) and docs/policies/fleet_v1.md (v1).
TUNED = {
    "v0": {"fleet_true_state": {"derate_depth": 0.2e-3, "replace_depth": 0.2e-3},
           "fleet_belief": {"replace_threshold": 0.5, "derate_threshold": 2.0, "inspect_threshold": 0.05,
                            "inspect_gap_hours": 24.0, "lookahead": 6},
           "fleet_condition": {"feature": "residual_rms", "threshold": 1.03, "smoothing": 0.5,
                               "depth_threshold": 0.0, "derate_threshold": INF, "age_hours": INF,
                               "inspect_every": INF}},
    "v1": {"fleet_true_state": {"derate_depth": 0.2e-3, "replace_depth": 0.2e-3},
           "fleet_belief": {"replace_threshold": 0.5, "derate_threshold": 2.0, "inspect_threshold": 0.05,
                            "inspect_gap_hours": 8.0, "lookahead": 6},
           "fleet_condition": {"feature": "residual_rms", "threshold": 1.05, "smoothing": 1.0,
                               "depth_threshold": 0.0, "derate_threshold": INF, "age_hours": INF,
                               "inspect_every": 24.0, "inspect_from_age": 100.0}},
}
DEPTHS_MM = (0.1, 0.2, 0.3, 0.6, 1.0)


def _steps_to_failure(m, a0: float, speed: int, lvl: int, limit: int = 3000) -> int | None:
    g = m.growth
    cs = CrackState(g, EpisodeMaterial(g.paris_c_median, a0, 0.0), m.tables)
    hp = m.step_hours * m.peak_fraction
    for n in range(1, limit + 1):
        failed, _ = cs.advance(hp, m.cph[speed], m.stresses[len(m.loads) + lvl])
        if not failed:
            failed, _ = cs.advance(m.step_hours - hp, m.cph[speed], m.stresses[lvl])
        if failed:
            return n
    return None


def _detect_depth(m, op: int, n_records: int, z: float = 3.0) -> float:
    vals = m.bank.values[op]  # (depths, draws, features)
    mu0 = vals[0].mean(axis=0)
    cov = np.cov(vals[0].T) / n_records
    icov = np.linalg.inv(cov + 1e-12 * np.eye(len(mu0)))
    dm = vals.mean(axis=1) - mu0
    dist = np.sqrt(np.einsum("df,fg,dg->d", dm, icov, dm))
    hit = np.flatnonzero(dist > z)
    return float(m.bank.depths[hit[0]]) if hit.size else float("nan")


def _pod(m, a: float) -> float:
    return 1.0 / (1.0 + (a / m.pod_a50) ** (-1.0 / m.pod_beta)) if a > 0 else 0.0


def physics_tables(m) -> list[str]:
    n_l = len(m.loads)
    lines = ["**1. Arrest and failure depths**", "",
             "| load (N m) | nominal stress (MPa) | arrest depth (mm) | peak stress (MPa) | peak arrest depth (mm) |",
             "|---|---|---|---|---|"]
    for lvl, t in enumerate(m.loads):
        lines.append(f"| {t:g} | {m.stresses[lvl]:.0f} | {1e3 * m.arrest[lvl]:.3f} | {m.stresses[n_l + lvl]:.0f} | "
                     f"{1e3 * m.arrest[n_l + lvl]:.3f} |")
    lines += ["", f"Failure depth {1e3 * m.fail[0]:.2f} mm; initial flaw median "
              f"{1e3 * m.growth.initial_depth_median:.3f} mm.", "",
              "**2. Steps to failure from a depth (median Paris C, load peaks included)**", "",
              "| speed (rpm) | load (N m) | " + " | ".join(f"from {d:g} mm" for d in DEPTHS_MM) + " |",
              "|---|---|" + "---|" * len(DEPTHS_MM)]
    for s, rpm in enumerate(m.speeds_rpm):
        for lvl, t in enumerate(m.loads):
            cells = []
            for d in DEPTHS_MM:
                n = _steps_to_failure(m, d * 1e-3, s, lvl)
                cells.append("> 3000 (arrested)" if n is None else str(n))
            lines.append(f"| {rpm:g} | {t:g} | " + " | ".join(cells) + " |")
    recs = (1, 4, 16, 64)
    lines += ["", f"One step = {m.step_hours:g} h.", "",
              "**3. Where the features and the inspection see the crack**", "",
              "Depth (mm) from which the bank's mean feature vector is more than 3 Mahalanobis units from the "
              "healthy one (healthy noise covariance; for n records averaged, covariance / n).", "",
              "| speed (rpm) | load (N m) | " + " | ".join(f"n = {r}" for r in recs) + " |",
              "|---|---|" + "---|" * len(recs)]
    for o, (rpm, t) in enumerate(m.bank.ops):
        lines.append(f"| {rpm:g} | {t:g} | " + " | ".join(f"{1e3 * _detect_depth(m, o, r):.2f}" for r in recs) + " |")
    v1 = FleetModel(**V1_DEFAULTS)
    at = (0.05, *DEPTHS_MM)
    lines += ["", "Probability of detection of an inspection:", "",
              "| depth (mm) | " + " | ".join(f"{d:g}" for d in at) + " |", "|---|" + "---|" * len(at)]
    for label, mod in (("v0", m), ("v1", v1)):
        cells = " | ".join(f"{_pod(mod, d * 1e-3):.2f}" for d in at)
        lines.append(f"| {label} (a50 = {1e3 * mod.pod_a50:g} mm) | {cells} |")
    return lines


def breakdown(episodes: int, tuned: dict, env: dict, label: str) -> list[str]:
    tune_vec = fe.make_vector(8, fe.TUNING_BANK, **env)
    vec = fe.make_vector(episodes, fe.EVALUATION_BANKS[0], **env)
    seeds = fe.evaluation_seeds(fe.EVALUATION_BANKS[0], episodes)
    m = vec.model
    lines = [f"| {label}: policy | cost | failures | replacements | inspections | stand-still: replacements | "
             "stand-still: inspections | down, waiting | derated / unserved |", "|---|---|---|---|---|---|---|---|---|"]
    for name, params in tuned.items():
        r = fe.rollout(registry.build(name, params).fit(tune_vec), vec, seeds)
        c, f, rep, ins = (float(r[k].mean()) for k in ("cost", "failures", "replacements", "inspections"))
        lost = c - f * m.cost_failure - rep * m.cost_replacement - ins * m.cost_inspection
        down = float(r["down_steps"].mean()) * m.price_per_hour * m.step_hours
        st_r = rep * m.price_per_hour * m.step_hours
        st_i = ins * m.price_per_hour * m.inspection_hours  # nothing-found inspections; a find stops the step
        lines.append(f"| {name} | {c:.2f} | {f * m.cost_failure:.2f} | {rep * m.cost_replacement:.2f} | "
                     f"{ins * m.cost_inspection:.2f} | {st_r:.2f} | {st_i:.2f} | {down:.2f} | "
                     f"{lost - st_r - st_i - down:.2f} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--out", default="docs/policies/fleet_diagnosis.md")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    m = FleetModel()
    from gearbench.dynamics.settings import SIMULATOR_VERSION

    lines = [f"<!-- generated by `python experiments/fleet_diagnosis.py --episodes {args.episodes}`; "
             f"simulator_version={SIMULATOR_VERSION} -->", "",
             "Crack timing, observability and where the cost goes (`gearbench/GearFleet-v0` physics, shared by v1).",
             ""]
    lines += physics_tables(m)
    lines += ["", "**4. Where the cost goes (cost units per episode, evaluation bank 1, "
              f"{args.episodes} episodes)**", "",
              "Event costs (failures, replacements, inspections) and the lost production split by cause "
              "(stand-still of a replacement: one step; of an inspection that found nothing: its inspection "
              "hours, a find stops the unit for the step and falls under 'derated / unserved'; down: broken "
              "units waiting for the crew or a spare; the rest: derated running, unserved requests run at the "
              "lowest load, finds).", ""]
    lines += breakdown(args.episodes, TUNED["v0"], {}, "v0")
    lines += ["", *breakdown(args.episodes, TUNED["v1"], dict(V1_DEFAULTS), "v1")]
    lines.append("")
    Path(args.out).write_text("\n".join(lines))
    log.info("wrote %s", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
