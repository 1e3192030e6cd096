"""Cached FEM reference results (``gearbench/data/fem/*.json``, package data).

Written by ``experiments/fem_reference.py``, read without the ``fem`` extra (NumPy and JSON only).

A file holds, for one gear set, the tooth compliances of the pinion (healthy and cracked) and of
the gear at the same contact points, for plane strain (the reference) and plane stress, with the
inputs that made them: the geometry and material of the preset, the load, the mesh settings, the
crack start and the code version :data:`FEM_VERSION`.  :func:`inputs` rebuilds those inputs from
the current code and :func:`check` compares their digest with the stored one, so a stale file is
detected (a test does this).

Pair compliance from the FEM (per contact point, whole face width), exact for a Hertzian pressure
p(s) shared by the two flanks: the approach of the two gear bodies is the pressure-weighted mean of
the two flanks' displacements plus the mean initial gap s²/(2R) under p, ⟨s²⟩/(2R) = b²/(8R) =
F(1 − ν²)/(π·E·W) (b² = 4F'R/(πE*)), so

    c_pair = c_contact,pinion + c_contact,gear + (1 − ν²)/(π·E·W).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .. import paths

#: bump when the FEM's numbers change for the same inputs (part of the cache digest)
FEM_VERSION = "2"
#: folder of the cached results (the package data folder ``gearbench/data/fem``, :func:`gearbench.paths.data_dir`)
DATA_DIR = paths.data_dir("fem")
#: contact points per tooth, evenly spaced over the path of contact (ends included)
POSITIONS = 16
PLANES = ("strain", "stress")
#: crack depths (mm) of the uniform through cracks at the scenario angle (set B: the tip would cross
#: the centre line beyond about 1.7 mm)
DEPTHS_MM = {"A": (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8), "B": (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6)}
#: mesh-convergence study: refinement factors (all sizes divided by it) and sector sizes
REFINE = (0.5, 1.0, 2.0, 4.0)
NEIGHBOURS = (0, 1, 2, 4)


#: the FEM stiffness table (``data/fem/table_<set>.json``, read by :mod:`gearbench.stiffness.fem_table`):
#: contact points per tooth (not the reference's 16, so that the validation tests the interpolation in s)
TABLE_POSITIONS = 17
#: crack depths in the metal (mm) of the table at the nominal crack; the validation depths lie between them
TABLE_DEPTHS_MM = {"A": (0.05, 0.15, 0.25, 0.35, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9, 2.1, 2.3, 2.5, 2.7),
                   "B": (0.05, 0.15, 0.25, 0.35, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9, 2.1)}
#: depths (mm) of the four variation arms (start tangent ± 5°, crack angle ± 5° about the nominal)
ARM_DEPTHS_MM = {"A": (0.15, 0.35, 0.7, 1.1, 1.5, 1.9, 2.3, 2.7), "B": (0.35, 1.1, 2.1)}
#: nominal crack of the table: start rule and angle (deg); the arms: start tangents and angles (deg)
TABLE_NOMINAL = {"start_deg": 30.0, "angle_deg": 70.0}
TABLE_ARMS = {"start_deg": (25.0, 35.0), "angle_deg": (65.0, 75.0)}
#: held-out checks of the table (iso30 start, 70°, the reference's 16 points; base start: set_<X>.json)
CHECK_DEPTHS_MM = {"A": (0.1, 0.2, 0.4, 0.6, 1.0, 1.2, 1.4, 1.8, 2.2, 2.4), "B": (0.1, 0.2, 0.4, 0.6, 1.0, 1.4, 1.6)}
#: off-node checks of the variation (start tangent, angle, depth mm) between the arms
CHECK_OFF_NODE = ((27.5, 72.5, 1.0), (33.0, 66.0, 1.8))


def reference_mesh():
    """Mesh settings of the reference: the defaults on the whole gear."""
    from .tooth import MeshSettings

    return MeshSettings(neighbours=None)


def reference_inputs(name: str) -> dict:
    """The inputs of ``data/fem/<name>.json`` (set_A, set_B, convergence) under the current code."""
    from .. import crack as crack_mod
    from .. import presets

    if name in ("set_A", "set_B"):
        key = name[-1]
        return inputs(presets.get(key), reference_mesh(), POSITIONS, DEPTHS_MM[key], crack_mod.DEFAULT_ANGLE,
                      None, PLANES)
    if name == "convergence":
        return inputs(presets.get("A"), reference_mesh(), 5, [0.0, 1.2], crack_mod.DEFAULT_ANGLE, None, ["strain"],
                      extra={"refine": list(REFINE), "neighbours": list(NEIGHBOURS)})
    if name in ("table_A", "table_B", "check_A", "check_B"):
        key = name[-1]
        from .. import presets

        if name.startswith("table"):
            extra = {"nominal": TABLE_NOMINAL, "arms": {k: list(v) for k, v in TABLE_ARMS.items()},
                     "arm_depths_mm": list(ARM_DEPTHS_MM[key]), "base_start": True}
            return inputs(presets.get(key), reference_mesh(), TABLE_POSITIONS, TABLE_DEPTHS_MM[key],
                          math.radians(TABLE_NOMINAL["angle_deg"]), None, ["strain"], extra=extra)
        extra = {"nominal": TABLE_NOMINAL, "off_node": [list(c) for c in CHECK_OFF_NODE]}
        return inputs(presets.get(key), reference_mesh(), POSITIONS, CHECK_DEPTHS_MM[key],
                      math.radians(TABLE_NOMINAL["angle_deg"]), None, ["strain"], extra=extra)
    raise ValueError(f"name = {name!r} is not one of ['check_A', 'check_B', 'convergence', 'set_A', 'set_B', "
                     "'table_A', 'table_B']")


def inputs(system, mesh, positions: int, depths_mm, crack_angle: float, crack_start_radius, planes,
           extra=None) -> dict:
    """Everything that determines a reference file's numbers, as plain JSON data."""
    def gear(g):
        return {k: getattr(g, k) for k in ("n_teeth", "module", "pressure_angle", "face_width", "bore_radius",
                                            "addendum_coef", "dedendum_coef", "cutter_tip_radius_coef")}

    return {"fem_version": FEM_VERSION, "preset": system.name, "pinion": gear(system.pinion),
            "gear": gear(system.gear), "material": asdict(system.material), "load_torque": system.load_torque,
            "mesh": asdict(mesh), "positions": int(positions), "depths_mm": [float(d) for d in depths_mm],
            "crack_angle": float(crack_angle),
            "crack_start_radius": None if crack_start_radius is None else float(crack_start_radius),
            "planes": list(planes), "extra": extra or {}}


def digest(inp: dict) -> str:
    """SHA-256 of the canonical JSON of the inputs."""
    return hashlib.sha256(json.dumps(inp, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def path(name: str) -> Path:
    """Path of the cached reference result ``name`` (``data/fem/<name>.json``)."""
    return DATA_DIR / f"{name}.json"


def load(name: str) -> dict:
    """The cached file ``data/fem/<name>.json`` as a dict (arrays as lists)."""
    p = path(name)
    if not p.exists():
        raise FileNotFoundError(f"no FEM reference {str(p)!r}: run python experiments/fem_reference.py")
    return json.loads(p.read_text())


def check(name: str, expected_inputs: dict) -> None:
    """Raise ValueError if the cached file was made from other inputs than ``expected_inputs``."""
    data = load(name)
    want = digest(expected_inputs)
    if data.get("digest") != want or digest(data.get("inputs", {})) != data.get("digest"):
        raise ValueError(f"FEM reference {name!r} is stale (stored digest {data.get('digest', '')[:12]}, "
                         f"inputs now {want[:12]}): run python experiments/fem_reference.py")


def case(data: dict, member: str, plane: str = "strain", depth_mm: float = 0.0, start=None, angle_deg=None) -> dict:
    """The arrays of one case of a loaded file (member pinion/gear, crack depth in mm, 0 = healthy).

    ``start`` (a rule name or the start tangent in deg) and ``angle_deg`` select among the cracks of a
    table or check file (None: the file's only crack of that depth, or its nominal one).
    """
    for c in data["cases"]:
        if start is not None and depth_mm > 0 and c.get("start", "base") != start:
            continue
        if angle_deg is not None and depth_mm > 0 and not math.isclose(c.get("angle_deg", 70.0), angle_deg):
            continue
        if (start is None and depth_mm > 0 and "start" in c
                and (c["start"], c["angle_deg"]) != (TABLE_NOMINAL["start_deg"], TABLE_NOMINAL["angle_deg"])):
            continue
        if c["member"] == member and c["plane"] == plane and math.isclose(c["depth_mm"], depth_mm, abs_tol=1e-9):
            return {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in c.items()}
    raise KeyError(f"no case member={member!r} plane={plane!r} depth_mm={depth_mm!r}")


def pair_compliance(data: dict, depth_mm: float = 0.0, plane: str = "strain", c_pinion=None, c_gear=None):
    """FEM pair compliance (m/N) at the file's contact points (see module doc)."""
    mat = data["inputs"]["material"]
    w = data["inputs"]["pinion"]["face_width"]
    cp = case(data, "pinion", plane, depth_mm)["contact_compliance"] if c_pinion is None else c_pinion
    cg = case(data, "gear", plane, 0.0)["contact_compliance"] if c_gear is None else c_gear
    return cp + cg + (1 - mat["poisson_ratio"] ** 2) / (math.pi * mat["youngs_modulus"] * w)
