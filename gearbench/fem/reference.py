"""Cached FEM reference results (``data/fem/*.json``).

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

#: bump when the FEM's numbers change for the same inputs (part of the cache digest)
FEM_VERSION = "2"
#: folder of the cached results (the repository's data/fem)
DATA_DIR = Path(__file__).resolve().parents[2] / "data" / "fem"
#: contact points per tooth, evenly spaced over the path of contact (ends included)
POSITIONS = 16
PLANES = ("strain", "stress")
#: crack depths (mm) of the uniform through cracks at the scenario angle (set B: the tip would cross
#: the centre line beyond about 1.7 mm)
DEPTHS_MM = {"A": (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8), "B": (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6)}
#: mesh-convergence study: refinement factors (all sizes divided by it) and sector sizes
REFINE = (0.5, 1.0, 2.0, 4.0)
NEIGHBOURS = (0, 1, 2, 4)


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
    raise ValueError(f"name = {name!r} is not one of ['convergence', 'set_A', 'set_B']")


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


def case(data: dict, member: str, plane: str = "strain", depth_mm: float = 0.0) -> dict:
    """The arrays of one case of a loaded file (member pinion/gear, crack depth in mm, 0 = healthy)."""
    for c in data["cases"]:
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
