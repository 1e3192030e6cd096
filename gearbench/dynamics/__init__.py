"""Dynamic simulator: the four lumped-parameter gear models of the seed.

The models have 6, 8, 8→6 and 12 DOF; event-aligned numba Runge–Kutta kernels batched over crack
cases, modal analysis, FRF and Campbell diagram.

``simulate(system, cracks, settings)`` is the entry point (also ``gearbench.simulate``); measurement
noise comes from :func:`gearbench.signals.add_noise`.
"""

from .modal import Campbell, Modes, campbell, frf, highest_frequency, modes, peak_frequencies
from .models import MODELS, Model, assemble
from .records import Record
from .settings import SIMULATOR_VERSION, SimulationSettings
from .simulate import DivergenceError, prepare, simulate, static_state

__all__ = ["MODELS", "SIMULATOR_VERSION", "Campbell", "DivergenceError", "Model", "Modes", "Record",
           "SimulationSettings", "assemble", "campbell", "frf", "highest_frequency", "modes", "peak_frequencies",
           "prepare", "simulate", "static_state"]
