"""Signal processing: measurement noise, angular resampling and TSA, residual signals.

See :mod:`.noise`, :mod:`.tsa`, :mod:`.residual`; generic demodulation and transient analysis in
:mod:`.demodulation` (narrowband AM/PM), :mod:`.envelope` (band analytic signal, squared-envelope
spectrum), :mod:`.kurtogram` (spectral kurtosis, fast kurtogram), :mod:`.energy_operator`
(Teager–Kaiser), :mod:`.wavelet` (wavelet-packet energies), :mod:`.spectrum` (amplitude
spectrum).  All functions take one record (n_samples,) or
a batch (n_records, n_samples) along the last axis and return the same layout.
"""

from .demodulation import Demodulated, narrowband_demodulation
from .energy_operator import teager_kaiser
from .envelope import band_analytic, squared_envelope_spectrum
from .kurtogram import Kurtogram, kurtogram, spectral_kurtosis
from .noise import add_noise, measured_snr_db, noise_std
from .residual import (
    ARResidual,
    ar_residual,
    burg,
    comb_filter,
    difference_signal,
    ljung_box,
    order_filter,
    order_mask,
    regular_signal,
    residual_signal,
    subtract_reference,
)
from .spectrum import amplitude_spectrum
from .tsa import angular_resample, tsa, tsa_attenuation
from .wavelet import wavelet_packet_energies

__all__ = ["ARResidual", "Demodulated", "Kurtogram", "add_noise", "amplitude_spectrum", "angular_resample",
           "ar_residual", "band_analytic", "burg", "comb_filter", "difference_signal", "kurtogram", "ljung_box",
           "measured_snr_db", "narrowband_demodulation", "noise_std", "order_filter", "order_mask",
           "regular_signal", "residual_signal", "spectral_kurtosis", "squared_envelope_spectrum",
           "subtract_reference", "teager_kaiser", "tsa", "tsa_attenuation", "wavelet_packet_energies"]
