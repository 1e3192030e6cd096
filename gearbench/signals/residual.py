"""Residual signals: what is left when the regular meshing vibration is removed.

Three techniques of the seed (thesis §4.1, Paper II), plus the classical order-domain signals:

(a) :func:`subtract_reference` — time-domain subtraction e = x − x_healthy of a phase-aligned
    healthy record (exact alignment is free in simulation; with a tachometer in practice).
(b) :func:`comb_filter` — removal of the mesh harmonics k·f_mesh from the spectrum (with
    f0 = f_shaft it removes every shaft harmonic, i.e. the whole synchronous part, leaving the
    non-synchronous content; to drop only chosen shaft orders use :func:`order_filter`).  On a record
    holding an integer number of mesh periods (set A: 15 000 samples = 75 mesh periods) the FFT
    method zeroes exactly those bins: the harmonics vanish to round-off.  ``method="iir"`` is the
    causal alternative (scipy ``iircomb`` notch comb run forward and backward).
    :func:`order_filter` does the same on synchronous signals (TSA or integer revolutions) in the
    order domain: bin b of a record of R revolutions is order b / R.
(c) :class:`ARResidual` / :func:`burg` / :func:`ar_residual` — an AR(p) model fitted on healthy
    data by Burg's method (p = 400 in the seed); the residual is the one-step prediction error
    e[n] = Σ_{k=0}^{p} a_k x[n−k], a_0 = 1 (Wang & Wong 2002).

Order-domain signals on a TSA s (orders = cycles per pinion revolution, Z teeth):

- regular signal: mean, shaft orders (default 1), mesh harmonics k·Z and their sidebands
  k·Z ± m, m ≤ n_sidebands (default 1) (Stewart 1977; Lebold et al. 2000);
- difference signal d = s − regular (input of FM4, M6A, M8A);
- residual signal r: s without mean, shaft orders and mesh harmonics, sidebands kept
  (input of NA4).  The Stewart "residual" that also drops the first-order sidebands is
  ``residual_signal(s, Z, n_sidebands=1)`` (= the difference signal without the shaft orders).
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as v
from ._checks import as_records, restore

# ----------------------------------------------------------------------------------- (a) subtraction


def subtract_reference(x, reference, *, max_shift: int = 0) -> np.ndarray:
    """Time-domain residual e = x − reference.

    ``reference`` has shape (n,) (one healthy record for all) or that of ``x``.  With
    ``max_shift > 0`` the reference is first circularly shifted by the integer lag |ℓ| ≤ max_shift
    maximising the circular cross-correlation with each record: only meaningful for synchronous
    (TSA / whole-revolution) signals, where a circular shift is a rotation of the gear.
    """
    xa, one_d = as_records("x", x)
    ra, shared = as_records("reference", reference)
    if ra.shape[1] != xa.shape[1] or (not shared and ra.shape[0] != xa.shape[0]):
        raise ValueError(f"reference must have shape ({xa.shape[1]},) or {xa.shape}, "
                         f"got {np.shape(reference)}")
    max_shift = v.integer("max_shift", max_shift, lo=0, hi=xa.shape[1] // 2)
    ref = np.broadcast_to(ra, xa.shape)
    if max_shift:
        n = xa.shape[1]
        cc = np.fft.irfft(np.fft.rfft(xa, axis=1) * np.conj(np.fft.rfft(ref, axis=1)), n=n, axis=1)
        lags = np.r_[0: max_shift + 1, n - max_shift: n]
        best = lags[np.argmax(cc[:, lags], axis=1)]
        ref = np.stack([np.roll(ref[i], best[i]) for i in range(xa.shape[0])])
    return restore(xa - ref, one_d)


# ----------------------------------------------------------------------------------- (b) order / comb


def order_mask(n_samples: int, n_revs: int, n_teeth: int, *, mesh: bool = True, n_sidebands: int = 0,
               shaft_orders=(), dc: bool = False) -> np.ndarray:
    """Boolean mask over the rfft bins of the regular meshing components of a record.

    Bin b is order b/n_revs of a record of ``n_revs`` revolutions.  Selected: the mean (``dc``), the
    ``shaft_orders``, the mesh harmonics k·Z (``mesh``) and their sidebands k·Z ± m for m =
    1..n_sidebands, all up to the Nyquist order.
    """
    n_samples = v.integer("n_samples", n_samples, lo=2)
    n_revs = v.integer("n_revs", n_revs, lo=1)
    n_teeth = v.integer("n_teeth", n_teeth, lo=1)
    n_sidebands = v.integer("n_sidebands", n_sidebands, lo=0)
    nb = n_samples // 2 + 1
    mask = np.zeros(nb, dtype=bool)
    mask[0] = bool(dc)
    for q in shaft_orders:
        q = v.integer("shaft_orders[]", q, lo=1)
        if q * n_revs < nb:
            mask[q * n_revs] = True
    if mesh or n_sidebands:
        for k in range(1, (nb - 1) // (n_teeth * n_revs) + 2):
            c = k * n_teeth
            offs = range(-n_sidebands, n_sidebands + 1) if mesh else \
                [m for m in range(-n_sidebands, n_sidebands + 1) if m]
            for m in offs:
                b = (c + m) * n_revs
                if 0 < b < nb:
                    mask[b] = True
    return mask


def order_filter(x, mask, *, keep: bool = False) -> np.ndarray:
    """Zero (``keep=False``) or keep only (``keep=True``) the rfft bins selected by ``mask``."""
    xa, one_d = as_records("x", x)
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != (xa.shape[1] // 2 + 1,):
        raise ValueError(f"mask must have shape ({xa.shape[1] // 2 + 1},) for {xa.shape[1]} samples, "
                         f"got {mask.shape}")
    spec = np.fft.rfft(xa, axis=1)
    spec[:, ~mask if keep else mask] = 0.0
    return restore(np.fft.irfft(spec, n=xa.shape[1], axis=1), one_d)


def regular_signal(x, n_teeth: int, *, n_revs: int = 1, n_sidebands: int = 1, shaft_orders=(1,)):
    """Regular meshing signal of a synchronous record (mean + shaft orders + mesh harmonics ± sidebands)."""
    xa, one_d = as_records("x", x)
    m = order_mask(xa.shape[1], n_revs, n_teeth, n_sidebands=n_sidebands, shaft_orders=shaft_orders, dc=True)
    return restore(order_filter(xa, m, keep=True), one_d)


def difference_signal(x, n_teeth: int, *, n_revs: int = 1, n_sidebands: int = 1, shaft_orders=(1,)):
    """Difference signal d = x − regular_signal(x): input of FM4, M6A, M8A."""
    xa, one_d = as_records("x", x)
    m = order_mask(xa.shape[1], n_revs, n_teeth, n_sidebands=n_sidebands, shaft_orders=shaft_orders, dc=True)
    return restore(order_filter(xa, m), one_d)


def residual_signal(x, n_teeth: int, *, n_revs: int = 1, n_sidebands: int = 0, shaft_orders=(1,)):
    """Residual signal: x without mean, shaft orders and mesh harmonics (and sidebands ≤ n_sidebands): input of NA4."""
    return difference_signal(x, n_teeth, n_revs=n_revs, n_sidebands=n_sidebands, shaft_orders=shaft_orders)


def comb_filter(x, fs: float, f0: float, *, bandwidth: float = 0.0, method: str = "fft",
                quality: float = 30.0, keep_dc: bool = True) -> np.ndarray:
    """Remove the harmonics k·f0 (k >= 1, up to fs/2) of a time signal.

    method="fft": zero every rfft bin within ±bandwidth (Hz) of a harmonic (at least the nearest
    bin).  Exact (the harmonics vanish to round-off) when the record holds an integer number of
    periods 1/f0; otherwise leakage leaves part of the harmonic outside the zeroed bins.
    method="iir": ``scipy.signal.iircomb(f0, quality, 'notch', fs)`` applied with ``filtfilt``
    (zero phase); needs fs/f0 integer; the notches have -3 dB width f0/quality and the ends of
    the record carry the filter transient, time constant quality/(π·f0) (Q = 10 at 1 kHz:
    3.2 ms; allow ~5 time constants for 40 dB).
    """
    xa, one_d = as_records("x", x)
    fs = v.positive("fs", fs)
    f0 = v.real("f0", f0, lo=0.0, lo_open=True, hi=fs / 2)
    bandwidth = v.non_negative("bandwidth", bandwidth)
    v.choice("method", method, ("fft", "iir"))
    if method == "iir":
        from scipy.signal import filtfilt, iircomb
        r = fs / f0
        if abs(r - round(r)) > 1e-9 * r:
            raise ValueError(f"method='iir' needs fs / f0 integer, got {r!r}")
        quality = v.positive("quality", quality)
        b, a = iircomb(f0, quality, ftype="notch", fs=fs)
        out = filtfilt(b, a, xa, axis=1)
        if keep_dc:
            out += xa.mean(axis=1, keepdims=True) - out.mean(axis=1, keepdims=True)
        return restore(out, one_d)
    n = xa.shape[1]
    f = np.fft.rfftfreq(n, 1.0 / fs)
    spec = np.fft.rfft(xa, axis=1)
    df = fs / n
    for k in range(1, math.floor((fs / 2) / f0) + 1):
        fk = k * f0
        sel = np.abs(f - fk) <= max(bandwidth, 0.5 * df * (1 + 1e-9))
        spec[:, sel] = 0.0
    if not keep_dc:
        spec[:, 0] = 0.0
    return restore(np.fft.irfft(spec, n=n, axis=1), one_d)


# ----------------------------------------------------------------------------------- (c) AR / Burg


def burg(x, order: int = 400):
    """AR(p) model by Burg's method (maximum-entropy; minimises forward + backward errors).

    x : (n,) one record or (n_seg, n) segments sharing one model (the sums of the reflection
    coefficients run over all segments).  The mean is *not* removed.  Returns ``(a, sigma2)``:
    prediction polynomial a (p+1,), a_0 = 1, so that x[n] + Σ_{k=1}^{p} a_k x[n−k] = e[n], and the
    final prediction-error power σ² = E_p.  O(n_seg·n·p) in a numba kernel (p = 400, n = 15 000:
    about 10 ms).
    """
    from . import _kernels
    xa, _ = as_records("x", x, min_length=2)
    order = v.integer("order", order, lo=1)
    if order >= xa.shape[1]:
        raise ValueError(f"order = {order} must be smaller than the signal length {xa.shape[1]}")
    a, e, _ = _kernels.burg(np.ascontiguousarray(xa), order)
    return a, float(e)


def ar_residual(x, a, *, mode: str = "valid") -> np.ndarray:
    """Prediction error e[n] = Σ_{k=0}^{p} a_k x[n−k] of the AR model ``a`` (a_0 = 1).

    mode="valid" returns n ≥ p only (length N − p, no start-up transient); mode="same" returns
    length N with x[n<0] = 0 (the first p samples carry the transient).
    """
    from scipy.signal import lfilter
    xa, one_d = as_records("x", x)
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)) or a[0] != 1.0:
        raise ValueError(f"a must be a finite 1-D prediction polynomial with a[0] = 1, got shape {a.shape}")
    v.choice("mode", mode, ("valid", "same"))
    p = a.size - 1
    if p >= xa.shape[1]:
        raise ValueError(f"AR order {p} must be smaller than the signal length {xa.shape[1]}")
    e = lfilter(a, [1.0], xa, axis=1)
    return restore(e[:, p:] if mode == "valid" else e, one_d)


def ljung_box(e, lags: int = 20):
    """Ljung–Box portmanteau statistic Q and its p-value.

    Q = N(N+2) Σ_{k=1}^{h} ρ_k² / (N − k), p-value against χ²(h) (white noise gives Q ≈ h).  ρ_k:
    normalised autocorrelation of the mean-removed record.  Returns (Q, p) arrays of shape
    (n_records,) (scalars for 1-D input).
    """
    from scipy.stats import chi2
    ea, one_d = as_records("e", e, min_length=3)
    lags = v.integer("lags", lags, lo=1, hi=ea.shape[1] - 2)
    n = ea.shape[1]
    z = ea - ea.mean(axis=1, keepdims=True)
    m = 1 << math.ceil(math.log2(2 * n))
    sp = np.fft.rfft(z, n=m, axis=1)
    ac = np.fft.irfft(sp * np.conj(sp), n=m, axis=1)[:, : lags + 1]
    rho = ac[:, 1:] / ac[:, :1]
    k = np.arange(1, lags + 1)
    q = n * (n + 2) * np.sum(rho**2 / (n - k), axis=1)
    p = chi2.sf(q, lags)
    return (q[0], p[0]) if one_d else (q, p)


try:  # scikit-learn is an optional extra ("ml"); the functions above do not need it
    from sklearn.base import BaseEstimator, TransformerMixin
    from sklearn.utils.validation import check_is_fitted, validate_data
    _BASES = (TransformerMixin, BaseEstimator)
except ModuleNotFoundError:  # pragma: no cover
    _BASES = (object,)

    def validate_data(*args, **kwargs):
        """Stand-in when scikit-learn is missing: raise ``ModuleNotFoundError`` naming the extra."""
        raise ModuleNotFoundError("ARResidual needs scikit-learn: pip install 'gearbench[ml]'")

    check_is_fitted = validate_data


class ARResidual(*_BASES):
    """AR residual as a scikit-learn transformer.

    ``fit`` on healthy records (rows of X, one shared Burg model of order ``order``), ``transform``
    returns the prediction error e (n_records, n_samples − order) (``mode="valid"``) or (n_records,
    n_samples) (``mode="same"``).

    Fitted attributes: ``coef_`` (order+1,), prediction polynomial; ``noise_variance_`` (σ²);
    ``n_features_in_``.
    """

    def __init__(self, order: int = 400, mode: str = "valid"):
        self.order = order
        self.mode = mode

    def fit(self, X, y=None):
        """Fit one Burg AR model of order ``order`` to the healthy records X; return self."""
        X = validate_data(self, X, dtype=np.float64)
        if X.shape[1] <= self.order:
            raise ValueError(f"n_features = {X.shape[1]} (samples per record) must exceed "
                             f"order = {self.order}")
        self.coef_, self.noise_variance_ = burg(X, self.order)
        return self

    def transform(self, X):
        """Prediction error of the fitted AR model on the records X."""
        check_is_fitted(self, "coef_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return ar_residual(X, self.coef_, mode=self.mode)

    def get_feature_names_out(self, input_features=None):
        """Names ``ar_residual<i>`` of the output samples."""
        check_is_fitted(self, "coef_")
        n = self.n_features_in_ - (self.order if self.mode == "valid" else 0)
        return np.asarray([f"ar_residual{i}" for i in range(n)], dtype=object)
