"""The settings table: every simulation setting declared once, with its default, bounds, unit and meaning.

One row per setting.  The settings objects read their defaults and bounds from here and nowhere else:

* :class:`gearbench.stiffness.StiffnessSettings` (``method``, ``points_per_mesh``, ``n_slices``), the
  argument of :func:`gearbench.mesh_stiffness`;
* :class:`gearbench.SimulationSettings` (one flat object: the stiffness rows, the model, the duration, the
  integrator, ...; :attr:`~gearbench.SimulationSettings.stiffness` is its stiffness part), the argument of
  :func:`gearbench.simulate`;
* :class:`gearbench.datasets.DatasetSpec` (its ``model``, ``method``, ``points_per_mesh``, ``n_slices``
  are these rows; its ``revolutions`` and ``fs`` are the rows ``dataset.revolutions`` and ``dataset.fs``:
  kept revolutions per record and recorded rate, different quantities with their own defaults);
* :class:`gearbench.envs.measurement.MeasurementSettings` (a :class:`~gearbench.SimulationSettings` and
  the row ``snr_db``).

A setting whose value differs in one context (the environment simulates 6 revolutions at 50 kHz) gets
there a *value* of the settings object, never a second declaration.  ``tests/test_settings_tree.py`` walks
the settings classes and the public signatures of the package and fails when a default or a bound of a
row is written anywhere else.

Bounds follow :mod:`gearbench._validate` ("name = value is outside the allowed range [lo, hi]").
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from dataclasses import field as _dc_field

from . import _validate as v

#: the dynamic models (seed Paper IV models 1-4, :mod:`gearbench.dynamics.models`)
MODELS = ("6dof", "8dof", "8to6dof", "12dof")
#: the cracked-tooth stiffness methods: Paper III's thickness-reduction methods 1-3 and the FEM tables
METHODS = (1, 2, 3, "fem")
#: the fixed-step integrators
INTEGRATORS = ("dp5", "rk4")
ACCURACY_CHECKS = ("representative", "first", "all", "none")
INITIAL_STATES = ("static", "zero")


@dataclass(frozen=True)
class Setting:
    """One row of the table: a named setting with its default, its allowed values, its unit and meaning.

    ``kind`` is "real", "int", "bool" or "choice"; ``lo``/``hi`` are inclusive unless ``lo_open``/``hi_open``;
    ``optional``: None is allowed too (it switches the setting off).
    """

    name: str
    kind: str
    default: object
    unit: str
    doc: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple = ()
    optional: bool = False

    @property
    def key(self) -> str:
        """The field name the row stands for (the part after a context prefix such as ``dataset.``)."""
        return self.name.rsplit(".", 1)[-1]

    def check(self, value, name: str | None = None):
        """``value`` validated against this row (normalised: a NumPy integer becomes an int), or raise.

        ``ValueError``/``TypeError`` naming ``name`` (default: the row's key), the value and the range.
        """
        name = name or self.key
        if value is None and self.optional:
            return None
        if self.kind == "real":
            return v.real(name, value, lo=self.lo, hi=self.hi, lo_open=self.lo_open, hi_open=self.hi_open)
        if self.kind == "int":
            return v.integer(name, value, lo=self.lo, hi=self.hi)
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise TypeError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
            return value
        # a choice: a string choice or an integer of any integer type (normalised), never a bool
        if isinstance(value, str) and value in self.choices:
            return str(value)
        if not isinstance(value, (str, bool)) and hasattr(value, "__index__") and int(value) in self.choices:
            return int(value)
        raise ValueError(f"{name} = {value!r} is not one of {list(self.choices)}")

    def pydantic_field(self, **extra):
        """A pydantic ``Field`` with this row's default, bounds and doc (the row's name in the JSON schema extra)."""
        from pydantic import Field

        clash = sorted(set(extra) & {"default", "ge", "gt", "le", "lt", "description"})
        if clash:
            raise TypeError(f"{self.name}: {clash} come from the settings table, not from the field")
        kw = dict(extra)
        if self.kind in ("real", "int"):
            if self.lo is not None:
                kw["gt" if self.lo_open else "ge"] = self.lo
            if self.hi is not None:
                kw["lt" if self.hi_open else "le"] = self.hi
        if self.kind == "real":
            kw["allow_inf_nan"] = False
        return Field(self.default, description=f"{self.doc} ({self.unit})" if self.unit else self.doc,
                     json_schema_extra={"setting": self.name}, **kw)

    def dataclass_field(self):
        """A dataclass ``field`` with this row's default (the row's name in the field's metadata)."""
        return _dc_field(default=self.default, metadata={"setting": self.name})


def _rows(*rows: Setting) -> dict[str, Setting]:
    return {r.name: r for r in rows}


#: the table (name -> row); the one declaration of every simulation setting
TABLE: dict[str, Setting] = _rows(
    # -- the stiffness grid (gearbench.stiffness.StiffnessSettings)
    Setting("method", "choice", "fem", "",
            "cracked-tooth stiffness: a thickness-reduction method of Paper III (1, 2, 3) or 'fem', the tooth "
            "compliances tabulated from our FEM (checked against held-out FEM solutions, docs/fem/validation.md)",
            choices=METHODS),
    Setting("points_per_mesh", "int", 25, "cells per mesh cycle",
            "mesh-stiffness grid along the pinion angle, shared out over the event segments (default from "
            "experiments/convergence.py)", lo=10, hi=100000),
    Setting("n_slices", "int", 10, "slices",
            "slices across the face width of the cracked-tooth integrals (default from experiments/convergence.py)",
            lo=1, hi=10000),
    # -- the dynamics (gearbench.SimulationSettings)
    Setting("model", "choice", "6dof", "", "dynamic model: models 1-4 of the seed (Paper IV)", choices=MODELS),
    Setting("revolutions", "real", 4.0, "rev", "simulated pinion revolutions, the dropped ones included",
            lo=0.0, lo_open=True),
    Setting("fs", "real", 200e3, "Hz", "output sampling rate of the simulation, at least twice the highest "
            "eigenfrequency", lo=0.0, hi=1.0e7, lo_open=True),
    Setting("drop_revolutions", "real", 1.0, "rev", "leading revolutions dropped (the transient), below "
            "revolutions", lo=0.0),
    Setting("integrator", "choice", "dp5", "", "fixed-step Dormand-Prince 5 or classical RK4", choices=INTEGRATORS),
    Setting("substeps", "int", None, "steps per sample", "integrator steps per output sample, at most "
            "(None: automatic)", lo=1, hi=10000, optional=True),
    Setting("rtol", "real", 5e-4, "-", "target of the Richardson error estimate, relative to the vibration of yp",
            lo=0.0, lo_open=True),
    Setting("accuracy_check", "choice", "representative", "", "the cases the error check runs on before the batch",
            choices=ACCURACY_CHECKS),
    Setting("gyroscopic", "bool", True, "", "gyroscopic terms of model 4"),
    Setting("angle_feedback", "bool", False, "", "look Km up at the perturbed pinion angle"),
    Setting("initial", "choice", "static", "", "initial state: the static equilibrium or rest at q = 0",
            choices=INITIAL_STATES),
    Setting("km_constant", "real", None, "N/m", "hold Km constant (None: the computed Km)", lo=0.0,
            lo_open=True, optional=True),
    Setting("steady_state_tol", "real", 1e-9, "-", "periodic steady state: revolutions repeat once the state "
            "agrees to this fraction of its peak-to-peak (None: integrate every revolution)", lo=0.0, hi=1e-3,
            lo_open=True, optional=True),
    # -- measurement noise (added after the simulation)
    Setting("snr_db", "real", 10.0, "dB", "white measurement noise on yp: signal-to-noise ratio per record "
            "(the environment's default; dataset specs list theirs)", lo=-20.0, hi=80.0),
    # -- the benchmark's intervals
    Setting("n_boot", "int", 1000, "resamples", "bootstrap resamples of the benchmark's intervals: "
            "[benchmark] n_boot and gearbench leaderboard --n-boot", lo=100, hi=100000),
    # -- a dataset's records (gearbench.datasets.DatasetSpec): other quantities under the same TOML keys
    Setting("dataset.revolutions", "int", 3, "rev", "revolutions kept per record (the simulation adds the "
            "transient and the random phase)", lo=1, hi=100),
)
#: the recorded rate of a dataset: the bounds of ``fs``, its own default
TABLE["dataset.fs"] = replace(TABLE["fs"], name="dataset.fs", default=50e3,
                              doc="sampling rate of the records (field tier: the ADC rate)")


def row(name: str) -> Setting:
    """The row ``name`` of :data:`TABLE` (KeyError naming the known rows)."""
    try:
        return TABLE[name]
    except KeyError:
        raise KeyError(f"no setting {name!r} in the settings table; known: {sorted(TABLE)}") from None


def default(name: str):
    """The default of setting ``name``."""
    return row(name).default


def check(name: str, value, *, label: str | None = None):
    """``value`` validated against setting ``name`` (see :meth:`Setting.check`)."""
    return row(name).check(value, label)


def bounds(name: str) -> tuple:
    """(lo, hi) of setting ``name`` (None: unbounded on that side)."""
    r = row(name)
    return r.lo, r.hi
