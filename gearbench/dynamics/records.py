"""The result record of one simulated case."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..crack import Crack


@dataclass(frozen=True)
class Record:
    """One simulated case (SI units).

    Attributes
    ----------
    yp : ndarray (n,)
        Pinion y displacement along the line of action (m), noisy if ``snr_db`` is set.
    angle : ndarray (n,)
        Tachometer pinion angle (rad) at each sample: the nominal angle ωp·t, unwrapped (it starts
        at 2π·drop_revolutions; take it modulo 2π for the angle within the revolution; pinion tooth
        0, the cracked one, enters mesh at angle 0 mod 2π).  One read-only array shared by the
        records of a ``simulate`` call.
    fs : float
        Sampling rate (Hz).
    speed_p : float
        Pinion speed (rad/s).
    load_torque : float
        Load torque on the driven gear (N m).
    crack : Crack or None
    model : str
    method : int
        Mesh-stiffness method (1, 2, 3).
    seed : int
        Noise seed; the noise of case i is drawn from ``numpy.random.default_rng([seed, i])``.
    snr_db : float or None
    states : dict of ndarray or None
        Every DOF (noise-free), keyed by DOF name (``xp, yp, thp, ...``; m or rad), when requested.
    provenance : dict
        Package version and every parameter of the run.
    case_index : int
        Position of this case in the batch.
    """

    yp: np.ndarray
    angle: np.ndarray
    fs: float
    speed_p: float
    load_torque: float
    crack: Crack | None
    model: str
    method: int
    seed: int
    snr_db: float | None
    states: dict | None = None
    provenance: dict = field(default_factory=dict, compare=False)
    case_index: int = 0

    @property
    def time(self) -> np.ndarray:
        """Sample times (s) from the start of the simulation."""
        return self.angle / self.speed_p

    @property
    def n_samples(self) -> int:
        """Number of samples of the record."""
        return int(self.yp.size)
