"""The stiffness part of the simulation settings: the cracked-tooth method and the mesh-stiffness grid.

:class:`StiffnessSettings` is the argument of :func:`gearbench.mesh_stiffness`; its three fields are rows of
the settings table (:mod:`gearbench._settings`: defaults, bounds, units) and the same three fields of
:class:`gearbench.SimulationSettings` (whose :attr:`~gearbench.SimulationSettings.stiffness` is one of these).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from .. import _settings as T

#: the settings of this object, in the order of its fields
FIELDS = ("method", "points_per_mesh", "n_slices")


@dataclass(frozen=True)
class StiffnessSettings:
    """Cracked-tooth method and grid of one mesh-stiffness computation (validated on construction).

    Defaults and bounds: the rows of :data:`gearbench._settings.TABLE`.

    Parameters
    ----------
    method : {1, 2, 3, "fem"}
        Thickness-reduction method of Paper III (:mod:`gearbench.stiffness.tooth`) or ``"fem"``, the
        FEM-tabulated compliances (:mod:`gearbench.stiffness.fem_table`).
    points_per_mesh : int
        Grid cells per mesh cycle, shared out over the event segments in proportion to their length
        (at least ``spline.MIN_CELLS`` each).
    n_slices : int
        Slices across the face width.
    """

    method: int | str = T.TABLE["method"].dataclass_field()
    points_per_mesh: int = T.TABLE["points_per_mesh"].dataclass_field()
    n_slices: int = T.TABLE["n_slices"].dataclass_field()

    def __post_init__(self):
        for name in FIELDS:
            object.__setattr__(self, name, T.check(name, getattr(self, name)))

    def replace(self, **changes) -> StiffnessSettings:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - set(FIELDS))
        if unknown:
            raise TypeError(f"StiffnessSettings has no field(s) {unknown}; fields: {list(FIELDS)}")
        return replace(self, **changes)

    def as_dict(self) -> dict:
        """The settings as a plain dict."""
        return asdict(self)


#: the finer grid of the stiffness figures, reproductions and validation studies (4x the simulation grid
#: along the mesh cycle, 2x across the width; the curves of ``gearbench stiffness`` and ``experiments/
#: stiffness_validation.py`` are drawn at it)
FINE_GRID = StiffnessSettings(points_per_mesh=100, n_slices=20)
