"""Build the cached FEM results: gearbench/data/fem/set_A.json, set_B.json, convergence.json (the reference) and
table_A.json, table_B.json, check_A.json, check_B.json (the stiffness table of ``method="fem"`` and its
held-out checks).

    python experiments/fem_reference.py [--only A,B,convergence,table_A,table_B,check_A,check_B]

Needs the ``fem`` extra (scikit-fem, triangle).  Each case is written as soon as it is solved
(atomically), and a file whose inputs digest matches is reused case by case, so an interrupted run
resumes.  See gearbench/fem/tooth.py for the model and gearbench/fem/reference.py for the format.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from dataclasses import replace

from tqdm import tqdm

import gearbench as gb
from gearbench._io import write_json
from gearbench.fem import reference as R
from gearbench.fem.tooth import load_positions, tooth_compliance

POSITIONS, PLANES, DEPTHS, REFINE = R.POSITIONS, R.PLANES, R.DEPTHS_MM, R.REFINE
MESH = R.reference_mesh()


def _record(res, member, plane, depth_mm):
    return {"member": member, "plane": plane, "depth_mm": depth_mm, "s": res.s.tolist(),
            "radius": res.radius.tolist(), "alpha1": res.alpha1.tolist(), "compliance": res.compliance.tolist(),
            "contact_compliance": res.contact_compliance.tolist(), "half_width": res.half_width.tolist(),
            "crack_opening": [None if math.isnan(x) else x for x in res.crack_opening.tolist()],
            "n_nodes": int(res.n_nodes), "n_elements": int(res.n_elements), "n_dofs": int(res.n_dofs),
            "seconds": round(res.seconds, 2)}


def _build(name, system, jobs, inp):
    """Solve ``jobs`` [(key, kwargs)], skipping those already in a matching file."""
    dig = R.digest(inp)
    p = R.path(name)
    data = {"inputs": inp, "digest": dig, "code": {"fem_version": R.FEM_VERSION, "gearbench": gb.__version__},
            "cases": []}
    if p.exists():
        old = json.loads(p.read_text())
        if old.get("digest") == dig:
            data = old
    done = {c["key"] for c in data["cases"]}
    for key, kw in tqdm(jobs, desc=name):
        if key in done:
            continue
        kw = dict(kw)
        meta = kw.pop("_meta", {})
        res = tooth_compliance(system, **kw)
        rec = _record(res, kw["member"], kw.get("plane", "strain"),
                      0.0 if kw.get("crack") is None else kw["crack"].depth * 1e3)
        rec["key"] = key
        rec.update(meta)
        data["cases"].append(rec)
        write_json(p, data, indent=1)
    return data


def build_set(name: str):
    system = gb.presets.get(name)
    s = load_positions(system, POSITIONS)
    angle = gb.crack.DEFAULT_ANGLE
    inp = R.reference_inputs(f"set_{name}")
    jobs = []
    for plane in PLANES:
        for member in ("pinion", "gear"):
            jobs.append((f"{member}-{plane}-0", {"member": member, "s": s, "plane": plane, "mesh": MESH}))
    for d in DEPTHS[name]:
        jobs.append((f"pinion-strain-{d}", {"member": "pinion", "s": s, "plane": "strain", "mesh": MESH,
                                            "crack": gb.Crack(d * 1e-3, angle)}))
    _build(f"set_{name}", system, jobs, inp)


def build_table(name: str, check: bool = False):
    """The FEM stiffness table of set ``name`` (or its held-out check file): pinion healthy and cracked, gear healthy.

    Cracks are uniform through cracks in plane strain; the nominal crack starts at the ISO 6336-3 30° tangent
    point at 70°, the arms at start tangents and angles ± 5° about it (``R.TABLE_ARMS``); the base-circle
    start at 70° is tabulated at every depth too.  The check file holds the nominal crack at the held-out
    depths ``R.CHECK_DEPTHS_MM`` and the off-node variations ``R.CHECK_OFF_NODE`` at the reference's 16 points.
    """
    system = gb.presets.get(name)
    fname = f"{'check' if check else 'table'}_{name}"
    inp = R.reference_inputs(fname)
    s = load_positions(system, R.POSITIONS if check else R.TABLE_POSITIONS)
    nom = R.TABLE_NOMINAL
    jobs = [] if check else [(f"{m}-0", {"member": m, "s": s, "mesh": MESH}) for m in ("pinion", "gear")]

    def crack_job(d, start_deg, angle_deg, start=None):
        rule = math.radians(start_deg) if start is None else start
        tag = start if start is not None else start_deg
        return (f"pinion-{tag}-{angle_deg}-{d}", {
            "member": "pinion", "s": s, "mesh": MESH, "crack": gb.Crack(d * 1e-3, math.radians(angle_deg)),
            "crack_start": rule, "_meta": {"start": tag, "angle_deg": angle_deg}})

    if check:
        jobs += [crack_job(d, nom["start_deg"], nom["angle_deg"]) for d in R.CHECK_DEPTHS_MM[name]]
        jobs += [crack_job(d, st, an) for st, an, d in R.CHECK_OFF_NODE]
    else:
        jobs += [crack_job(d, nom["start_deg"], nom["angle_deg"]) for d in R.TABLE_DEPTHS_MM[name]]
        jobs += [crack_job(d, 0, nom["angle_deg"], start="base") for d in R.TABLE_DEPTHS_MM[name]]
        for d in R.ARM_DEPTHS_MM[name]:
            jobs += [crack_job(d, st, nom["angle_deg"]) for st in R.TABLE_ARMS["start_deg"]]
            jobs += [crack_job(d, nom["start_deg"], an) for an in R.TABLE_ARMS["angle_deg"]]
    _build(fname, system, jobs, inp)


def build_convergence():
    """Set A pinion, healthy and 1.2 mm, at four mesh refinements; plus the sector size."""
    system = gb.presets.get("A")
    s = load_positions(system, 5)
    inp = R.reference_inputs("convergence")
    jobs = []
    for d in (0.0, 1.2):
        crack = None if d == 0 else gb.Crack(d * 1e-3)
        for f in REFINE:
            jobs.append((f"refine-{f}-{d}", {"member": "pinion", "s": s, "crack": crack, "mesh": MESH.refined(f),
                                             "_meta": {"refine": f, "neighbours": None}}))
        for nb in R.NEIGHBOURS:
            jobs.append((f"neighbours-{nb}-{d}", {"member": "pinion", "s": s, "crack": crack,
                                                  "mesh": replace(MESH, neighbours=nb),
                                                  "_meta": {"refine": 1.0, "neighbours": nb}}))
    _build("convergence", system, jobs, inp)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--only", default="A,B,convergence,table_A,table_B,check_A,check_B",
                    help="comma list of A, B, convergence, table_A, table_B, check_A, check_B")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    for part in args.only.split(","):
        if part in ("A", "B"):
            build_set(part)
        elif part in ("table_A", "table_B", "check_A", "check_B"):
            build_table(part[-1], check=part.startswith("check"))
        elif part == "convergence":
            build_convergence()
        else:
            raise ValueError(f"--only: {part!r} is not one of A, B, convergence, table_A, table_B, check_A, check_B")
    return 0


if __name__ == "__main__":
    sys.exit(main())
