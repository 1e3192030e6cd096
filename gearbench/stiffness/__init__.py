"""Time-varying mesh stiffness by the potential energy method (see :mod:`.tooth`, :mod:`.fillet`, :mod:`.mesh`)."""

from .fillet import fillet_compliance, hertz_compliance, sainsot_coefficient
from .mesh import METHODS, MeshGrid, MeshStiffness, mesh_stiffness
from .settings import FINE_GRID, StiffnessSettings
from .tooth import ToothBeam

__all__ = ["FINE_GRID", "METHODS", "MeshGrid", "MeshStiffness", "StiffnessSettings", "ToothBeam",
           "fillet_compliance", "hertz_compliance", "mesh_stiffness", "sainsot_coefficient"]
