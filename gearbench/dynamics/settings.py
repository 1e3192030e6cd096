"""What determines a simulated signal, besides the gear system and the cracks: one frozen value object.

:class:`SimulationSettings` is shared by :func:`gearbench.simulate`, the datasets, the maintenance
environment and the physics-based estimators, so that one canonical hash names simulated data
everywhere: :meth:`SimulationSettings.digest` is the SHA-256 of the canonical JSON of the settings
and :data:`SIMULATOR_VERSION` (bumped whenever the simulator's numbers change for the same inputs).

What is *not* in it: the gear system (:class:`gearbench.GearSystem`, the physics), the crack cases,
the measurement noise (``snr_db``, ``seed``: added after the simulation) and what only changes how the
result is computed or returned (``parallel``, ``dofs``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields, replace

from .. import _settings as T
from .. import _validate as v
from ..stiffness.settings import FIELDS as STIFFNESS_FIELDS
from ..stiffness.settings import StiffnessSettings
from .models import check_model

#: bump when the simulator's numbers change for the same settings (part of every cache key)
SIMULATOR_VERSION = "6"

INTEGRATORS = T.INTEGRATORS
ACCURACY_CHECKS = T.ACCURACY_CHECKS
#: allowed output sampling rate (Hz): the settings table's row ``fs``
FS_RANGE = T.bounds("fs")
#: allowed measurement-noise SNR (dB), here and in the dataset specs: the settings table's row ``snr_db``
SNR_DB_RANGE = T.bounds("snr_db")
INITIAL_STATES = T.INITIAL_STATES


def _f(name: str):
    return T.TABLE[name].dataclass_field()


@dataclass(frozen=True)
class SimulationSettings:
    """Numerical and modelling choices of one simulation (validated on construction).

    One flat object; the defaults, bounds and units of its fields are the rows of the settings table
    (:data:`gearbench._settings.TABLE`), and :attr:`stiffness` is its stiffness part, the argument of
    :func:`gearbench.mesh_stiffness`.

    Parameters
    ----------
    model : {"6dof", "8dof", "8to6dof", "12dof"}
        Models 1–4 of the seed (Paper IV), see :mod:`gearbench.dynamics.models`.
    revolutions : float
        Simulated pinion revolutions (> 0), of which the first ``drop_revolutions`` are dropped.
    fs : float
        Output sampling rate (Hz), at least twice the highest eigenfrequency, at most 10 MHz.
    drop_revolutions : float
        Leading revolutions dropped (transient), in [0, revolutions).
    method : {1, 2, 3, "fem"}
        Cracked-tooth stiffness: a thickness-reduction method of Paper III, or ``"fem"``, the tooth
        compliances tabulated from our FEM (the default, :data:`gearbench.stiffness.mesh.DEFAULT_METHOD`).
    points_per_mesh, n_slices : int
        Mesh-stiffness grid (see :class:`gearbench.stiffness.StiffnessSettings`; the defaults come from
        ``experiments/convergence.py``).
    integrator : {"dp5", "rk4"}
        Fixed-step Dormand–Prince 5 or classical RK4.
    substeps : int or None
        Integrator steps per output sample, at most (None: automatic); steps also end at every
        mesh event.
    rtol : float
        Target of the Richardson error estimate (relative to the vibration of yp).
    accuracy_check : {"representative", "first", "all", "none"}
        Which cases the error check runs on, before the batch: the one with the lowest Km, case 0,
        every case, or none.
    gyroscopic : bool
        Gyroscopic terms of model 4.
    angle_feedback : bool
        Look Km up at ωp·t + θp instead of the nominal ωp·t.
    initial : {"static", "zero"}
        Start from the static equilibrium at t = 0 or from rest at q = 0.
    km_constant : float or None
        Hold Km constant (N/m) (tests, static checks).
    steady_state_tol : float or None
        Once the state at a revolution boundary repeats the one a revolution earlier to this
        fraction of each component's peak-to-peak, the remaining revolutions are copies (the
        response is periodic); None integrates every revolution.  Needs an integer number of
        samples per revolution (else ignored).
    """

    model: str = _f("model")
    revolutions: float = _f("revolutions")
    fs: float = _f("fs")
    drop_revolutions: float = _f("drop_revolutions")
    method: int | str = _f("method")
    points_per_mesh: int = _f("points_per_mesh")
    n_slices: int = _f("n_slices")
    integrator: str = _f("integrator")
    substeps: int | None = _f("substeps")
    rtol: float = _f("rtol")
    accuracy_check: str = _f("accuracy_check")
    gyroscopic: bool = _f("gyroscopic")
    angle_feedback: bool = _f("angle_feedback")
    initial: str = _f("initial")
    km_constant: float | None = _f("km_constant")
    steady_state_tol: float | None = _f("steady_state_tol")

    def __post_init__(self):
        if not isinstance(self.model, str):
            raise TypeError(f"model must be a string, got {type(self.model).__name__} {self.model!r}")
        check_model(self.model)
        for f in fields(self):
            object.__setattr__(self, f.name, T.check(f.metadata["setting"], getattr(self, f.name)))
        # the one bound that depends on another field
        v.real("drop_revolutions", self.drop_revolutions, lo=T.row("drop_revolutions").lo, hi=self.revolutions,
               hi_open=True)

    @property
    def stiffness(self) -> StiffnessSettings:
        """The stiffness part (method and grid): the argument of :func:`gearbench.mesh_stiffness`."""
        return StiffnessSettings(**{name: getattr(self, name) for name in STIFFNESS_FIELDS})

    def replace(self, **changes) -> SimulationSettings:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - set(self.as_dict()))
        if unknown:
            raise TypeError(f"SimulationSettings has no field(s) {unknown}; fields: {sorted(self.as_dict())}")
        return replace(self, **changes)

    def as_dict(self) -> dict:
        """The settings as a plain dict."""
        return asdict(self)

    def canonical_json(self) -> str:
        """Sorted-key compact JSON of every field (the identity of the settings)."""
        return json.dumps(self.as_dict(), sort_keys=True, separators=(",", ":"))

    def digest(self) -> str:
        """SHA-256 of the canonical JSON and :data:`SIMULATOR_VERSION`: the cache key of simulated data."""
        h = hashlib.sha256()
        h.update(self.canonical_json().encode())
        h.update(b"\0simulator-version=")
        h.update(SIMULATOR_VERSION.encode())
        if self.method == "fem":       # the FEM tables are inputs of the simulation: their bytes key it too
            from ..fem import reference

            for name in ("table_A", "table_B"):
                h.update(hashlib.sha256(reference.path(name).read_bytes()).hexdigest().encode())
        return h.hexdigest()
