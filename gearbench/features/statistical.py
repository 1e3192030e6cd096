"""Statistical condition indicators (scikit-learn transformers, one output column each).

Definitions (x̄ the record mean, m_j = (1/N) Σ (x − x̄)^j, N samples):

================  =========================================================  ==================
name              equation                                                   default signal
================  =========================================================  ==================
rms               sqrt(m2)  (seed: RMS of the mean-removed signal)            raw
kurtosis          m4 / m2² = N Σ(x−x̄)⁴ / (Σ(x−x̄)²)²  (non-excess)            raw
skewness          m3 / m2^1.5                                                raw
peak              max |x − x̄|                                                raw
peak_to_peak      max x − min x                                              raw
crest_factor      peak / rms                                                 raw
m6a               m6 / m2³ of the difference signal d (Martin 1989)          difference
m8a               m8 / m2⁴ of d                                              difference
fm4               m4 / m2² of d (Stewart 1977)                               difference
fm0               PP(s) / Σ_h A_s(h·Z), A_s the amplitude of the TSA s at    tsa
                  mesh order h·Z, h = 1..n_harmonics (all below Nyquist by
                  default) (Stewart 1977)
na4               m4(r) / (⟨m2(r_j)⟩_fit)², r the residual signal; the       residual
                  denominator is the mean residual variance of the records
                  passed to ``fit`` (baseline run history) (Zakrajsek 1993)
na4_star          m4(r) / M̃2², M̃2 the mean residual variance of the healthy   residual
                  records (label 0) given to ``fit`` (Decker et al. 1994)
energy_ratio      rms(d) / rms(regular − mean) (Swansson 1980)               difference
energy_operator_  m4/m2² of ψ(n) = x(n)² − x(n−1)x(n+1), circular on the     tsa
kurtosis          synchronous signals (Teager–Kaiser; Ma 1995)
================  =========================================================  ==================

The seed's crest factor is max|x|/RMS; here the peak is taken from the mean-removed record, since
yp carries the static deflection under load as an offset (decision; identical for zero-mean
signals).  "signal" selects the input: raw / tsa / difference / residual, see
:class:`gearbench.features.base.SynchronousMixin`; other residuals (reference subtraction, AR)
are obtained by putting :class:`gearbench.signals.ARResidual` etc. before the feature in a
``sklearn.pipeline.Pipeline`` and using signal="raw".
"""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .. import _validate as v
from ..signals.energy_operator import teager_kaiser
from . import _stats
from .base import SIGNALS, SignalFeature, SynchronousMixin, synchronous_signals


class _Statistic(SynchronousMixin, SignalFeature):
    """One statistic of one signal of each record.

    Parameters: ``signal`` (raw, tsa, difference, residual), ``fs`` (Hz), ``shaft_frequency`` (Hz)
    or ``samples_per_rev``, ``n_teeth``, ``n_sidebands`` and ``shaft_orders`` (of the regular
    signal).
    """

    name = ""
    _default_signal = "raw"

    def __init__(self, signal=None, *, fs=None, shaft_frequency=None, samples_per_rev=None, n_teeth=None,
                 n_sidebands=1, shaft_orders=(1,)):
        self.signal = signal
        self.fs = fs
        self.shaft_frequency = shaft_frequency
        self.samples_per_rev = samples_per_rev
        self.n_teeth = n_teeth
        self.n_sidebands = n_sidebands
        self.shaft_orders = shaft_orders

    @property
    def _signal(self):
        return self._default_signal if self.signal is None else self.signal

    def _check_params(self, X):
        v.choice("signal", self._signal, SIGNALS)
        if self._signal != "raw":
            self._check_sync(X, need_teeth=self._signal != "tsa")

    def _input(self, X, extra=()):
        sig = self._signal
        if sig == "raw" and not extra:
            return {"raw": X}
        spr = self._resolved_spr()
        out = synchronous_signals(X, spr, self.n_teeth, {sig, *extra}, n_sidebands=self.n_sidebands,
                                  shaft_orders=self.shaft_orders)
        out["raw"] = X
        return out

    def _names(self):
        return [f"{self._signal}_{self.name}"]

    def _compute(self, X):
        return self._func(self._input(X)[self._signal])


def _make(name, func, default="raw", doc=""):
    cls = type(name.title().replace("_", ""), (_Statistic,), {
        "name": name, "_default_signal": default, "_func": staticmethod(func),
        "__doc__": f"{doc}\n\n{_Statistic.__doc__}"})
    cls.__module__ = __name__
    return cls


RMS = _make("rms", _stats.rms, doc="RMS = sqrt(mean((x − x̄)²)).")
Kurtosis = _make("kurtosis", _stats.kurtosis, doc="Kurtosis N Σ(x−x̄)⁴ / (Σ(x−x̄)²)² (non-excess).")
Skewness = _make("skewness", _stats.skewness, doc="Skewness m3 / m2^1.5.")
Peak = _make("peak", _stats.peak, doc="Peak max|x − x̄|.")
PeakToPeak = _make("peak_to_peak", _stats.peak_to_peak, doc="Peak-to-peak max x − min x.")
CrestFactor = _make("crest_factor", _stats.crest_factor, doc="Crest factor max|x − x̄| / RMS.")
M6A = _make("m6a", _stats.m6a, "difference", "M6A = m6 / m2³ of the difference signal.")
M8A = _make("m8a", _stats.m8a, "difference", "M8A = m8 / m2⁴ of the difference signal.")
FM4 = _make("fm4", _stats.kurtosis, "difference", "FM4 = kurtosis m4 / m2² of the difference signal.")
M6A.__name__, M8A.__name__, FM4.__name__ = "M6A", "M8A", "FM4"
M6A.__qualname__, M8A.__qualname__, FM4.__qualname__ = "M6A", "M8A", "FM4"
RMS.__name__ = RMS.__qualname__ = "RMS"


def fm0_from(tsa_sig, tsa_amp, n_teeth, n_harmonics=None):
    """FM0 = (max s − min s) / Σ_{h=1}^{H} A_s(h·Z)."""
    hmax = ((tsa_sig.shape[-1] - 1) // 2) // n_teeth     # harmonics strictly below Nyquist
    h = hmax if n_harmonics is None else min(int(n_harmonics), hmax)
    return _stats.peak_to_peak(tsa_sig) / tsa_amp[:, n_teeth * np.arange(1, h + 1)].sum(axis=1)


class FM0(_Statistic):
    """FM0: peak-to-peak of the TSA over the sum of its mesh-harmonic amplitudes.

    FM0 = PP(s) / Σ_{h=1}^{H} A_s(h·Z) of the TSA s (H = ``n_harmonics``, all mesh harmonics
    below the Nyquist order by default).
    """

    name = "fm0"
    _default_signal = "tsa"

    def __init__(self, signal=None, *, fs=None, shaft_frequency=None, samples_per_rev=None, n_teeth=None,
                 n_sidebands=1, shaft_orders=(1,), n_harmonics=None):
        super().__init__(signal, fs=fs, shaft_frequency=shaft_frequency, samples_per_rev=samples_per_rev,
                         n_teeth=n_teeth, n_sidebands=n_sidebands, shaft_orders=shaft_orders)
        self.n_harmonics = n_harmonics

    def _check_params(self, X):
        if self._signal != "tsa":
            raise ValueError(f"signal = {self._signal!r}: FM0 is defined on the TSA only (signal='tsa')")
        self._check_sync(X)
        if self.n_harmonics is not None:
            v.integer("n_harmonics", self.n_harmonics, lo=1)

    def _compute(self, X):
        s = self._input(X, extra=("tsa_amp",))
        return fm0_from(s["tsa"], s["tsa_amp"], self.n_teeth, self.n_harmonics)


class NA4(_Statistic):
    """NA4 = m4(r) / (⟨m2(r_j)⟩)², ⟨·⟩ over the records given to ``fit`` (fitted ``baseline_m2_``)."""

    name = "na4"
    _default_signal = "residual"

    def _fit(self, X):
        r = self._input(X)[self._signal]
        self.baseline_m2_ = float(np.mean(_stats.central_moments(r, (2,))[2]))
        if not self.baseline_m2_ > 0:
            raise ValueError("NA4 baseline residual variance is zero: fit on records with a residual")

    def _compute(self, X):
        r = self._input(X)[self._signal]
        return _stats.central_moments(r, (2, 4))[4] / self.baseline_m2_**2

    def transform(self, X):
        """NA4 of the records of X (needs the baseline residual variance of ``fit``)."""
        check_is_fitted(self, "baseline_m2_")
        return super().transform(X)


def healthy_rows(y, n: int) -> np.ndarray:
    """Rows of the baseline: all when ``y`` is None, else those with label 0 / False (healthy)."""
    if y is None:
        return np.arange(n)
    y = np.asarray(y)
    if y.shape != (n,):
        raise ValueError(f"y must have shape ({n},) (one label per record, 0 = healthy), got {y.shape}")
    rows = np.flatnonzero(y == 0)
    if rows.size == 0:
        raise ValueError("y has no healthy record (label 0): the baseline needs at least one")
    return rows


class NA4Star(NA4):
    """NA4*: kurtosis of the residual normalised by the variance of a healthy baseline.

    NA4* = m4(r) / M̃2², M̃2 the mean residual variance of a healthy baseline (Decker, Handschuh &
    Zakrajsek 1994, NASA TM-106553): ``fit(X, y)`` takes the baseline from the records with label 0
    (healthy) of the training set, all of X when ``y`` is None; fitted ``baseline_m2_``.  Unlike
    NA4's running average over the recordings of a run, the baseline is fixed once fitted (fit one
    per operating point).
    """

    name = "na4_star"
    _uses_y = True

    def _fit(self, X, y=None):
        r = self._input(X[healthy_rows(y, X.shape[0])])[self._signal]
        self.baseline_m2_ = float(np.mean(_stats.central_moments(r, (2,))[2]))
        if not self.baseline_m2_ > 0:
            raise ValueError("NA4* baseline residual variance is zero: fit on healthy records with a residual")


def energy_operator_kurtosis(x, circular: bool) -> np.ndarray:
    """Kurtosis m4/m2² of the Teager–Kaiser energy operator ψ of each record (Ma 1995)."""
    return _stats.kurtosis(teager_kaiser(x, circular=circular))


class EnergyOperator(_Statistic):
    """EOP: kurtosis of the Teager–Kaiser energy operator of the signal.

    EOP = kurtosis m4/m2² of ψ[x](n) = x(n)² − x(n−1)x(n+1) (Teager–Kaiser energy operator,
    :func:`gearbench.signals.teager_kaiser`; Ma 1995, Lebold et al. 2000).  Synchronous signals
    (TSA, difference, residual: one revolution, periodic) are processed circularly.
    """

    name = "energy_operator_kurtosis"
    _default_signal = "tsa"

    def _compute(self, X):
        return energy_operator_kurtosis(self._input(X)[self._signal], self._signal != "raw")


class EnergyRatio(_Statistic):
    """ER: energy of the difference signal against the regular meshing components.

    ER = rms(d) / rms(y_regular − mean): energy of the difference signal against the regular
    meshing components (mesh harmonics, ±n_sidebands sidebands and shaft_orders).
    """

    name = "energy_ratio"
    _default_signal = "difference"

    def _check_params(self, X):
        if self._signal != "difference":
            raise ValueError(f"signal = {self._signal!r}: the energy ratio uses signal='difference'")
        self._check_sync(X)

    def _compute(self, X):
        s = self._input(X, extra=("regular",))
        return _stats.rms(s["difference"]) / _stats.rms(s["regular"])


__all__ = ["FM0", "FM4", "M6A", "M8A", "NA4", "RMS", "CrestFactor", "EnergyOperator", "EnergyRatio", "Kurtosis",
           "NA4Star", "Peak", "PeakToPeak", "Skewness", "energy_operator_kurtosis", "healthy_rows"]
