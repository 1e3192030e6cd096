"""Feature extractors: scikit-learn transformers X (n_records, n_samples) → (n_records, n_features).

The indicator functions themselves (``rms``, ``kurtosis``, ``skewness``, ``crest_factor``: along the last
axis of an array, seed definitions) are public too: every other module of the package uses these.

Registry: ``get(name, **params)`` builds a transformer, ``names()`` lists them.

==========================  ===========================================================
name                        transformer
==========================  ===========================================================
rms, kurtosis, skewness,    :mod:`.statistical` — one statistic of the raw, TSA,
peak, peak_to_peak,         difference or residual signal (``signal=`` parameter)
crest_factor, m6a, m8a,
fm0, fm4, na4, na4_star,
energy_ratio,
energy_operator
sidebands                   :class:`.sidebands.SidebandFeatures` (peak / sum per harmonic)
sideband_index,             TSA first-order sidebands of the mesh fundamental
sideband_level_factor
demodulation, nb4           :mod:`.demodulation_indicators` — narrowband AM/PM of the TSA (McFadden),
                            NB4 with a fitted healthy baseline
kurtogram,                  :mod:`.envelope_indicators` — best band of the fast kurtogram, squared
envelope_spectrum           envelope spectrum at the shaft orders
wavelet_packets             :mod:`.wavelet_indicators` — relative wavelet-packet band energies
segment_stft_shift          :class:`.stft.SegmentSTFTShift` (Paper VI third-peak shift)
standard                    :class:`.standard.StandardFeatures` (statistical + sidebands)
diagnostic                  :class:`.diagnostic.DiagnosticFeatures` (demodulation, energy
                            operator, wavelet packets, kurtogram, envelope spectrum)
==========================  ===========================================================

Records with NaN/inf samples or constant records give NaN rows and a :class:`FeatureWarning`
naming them (:func:`check_records` lists them).
"""

from __future__ import annotations

from .._lazy import lazy_names

# public name -> submodule; imported on first use (PEP 562), so that ``gearbench.features.cli``
# (and ``gearbench --help``) does not import scikit-learn
#: Version of the feature definitions: bump when a feature's definition changes.  Every cache and
#: record derived from features carries it (the benchmark's feature table, the environment's
#: feature banks); ``gearbench.bench.featurize.FEATURES_VERSION`` re-exports it.
FEATURES_VERSION = "2"

_LAZY = {
    "crest_factor": "._stats", "kurtosis": "._stats", "rms": "._stats", "skewness": "._stats",
    "FeatureWarning": ".base", "check_records": ".base",
    "NB4": ".demodulation_indicators", "NarrowbandDemodulation": ".demodulation_indicators",
    "DiagnosticFeatures": ".diagnostic",
    "EnvelopeSpectrum": ".envelope_indicators", "KurtogramFeatures": ".envelope_indicators",
    "SidebandFeatures": ".sidebands", "SidebandIndex": ".sidebands", "SidebandLevelFactor": ".sidebands",
    "StandardFeatures": ".standard",
    **dict.fromkeys(("FM0", "FM4", "M6A", "M8A", "NA4", "RMS", "CrestFactor", "EnergyOperator", "EnergyRatio",
                     "Kurtosis", "NA4Star", "Peak", "PeakToPeak", "Skewness"), ".statistical"),
    **dict.fromkeys(("ContactSegments", "SegmentSTFTShift", "block_peak_frequencies", "contact_segments",
                     "matrix_pencil", "peak_frequency", "segments_from_edges"), ".stft"),
    "WaveletPacketEnergy": ".wavelet_indicators",
}

_REGISTRY_NAMES = {
    "rms": "RMS", "kurtosis": "Kurtosis", "skewness": "Skewness", "peak": "Peak", "peak_to_peak": "PeakToPeak",
    "crest_factor": "CrestFactor", "m6a": "M6A", "m8a": "M8A", "fm0": "FM0", "fm4": "FM4", "na4": "NA4",
    "na4_star": "NA4Star", "energy_ratio": "EnergyRatio", "energy_operator": "EnergyOperator",
    "sidebands": "SidebandFeatures", "sideband_index": "SidebandIndex", "sideband_level_factor": "SidebandLevelFactor",
    "demodulation": "NarrowbandDemodulation", "nb4": "NB4", "kurtogram": "KurtogramFeatures",
    "envelope_spectrum": "EnvelopeSpectrum", "wavelet_packets": "WaveletPacketEnergy",
    "segment_stft_shift": "SegmentSTFTShift", "standard": "StandardFeatures", "diagnostic": "DiagnosticFeatures",
}


__getattr__, __dir__ = lazy_names(__name__, _LAZY)


def names() -> list[str]:
    """Registered feature names, sorted."""
    return sorted(_REGISTRY_NAMES)


def get(name: str, **params):
    """A new transformer ``name`` built with ``params`` (``ValueError`` for an unknown name)."""
    if name not in _REGISTRY_NAMES:
        raise ValueError(f"feature name = {name!r} is not one of {names()}")
    return __getattr__(_REGISTRY_NAMES[name])(**params)


__all__ = sorted([*_LAZY, "FEATURES_VERSION", "get", "names"])
