"""Wavelet-packet band energies (PyWavelets).

The wavelet-packet transform splits every node of the previous level into its approximation and
detail by one discrete wavelet step (``pywt.dwt``), so level L holds 2^L nodes that tile
[0, fs/2] in bands of width fs/2^(L+1) (Coifman & Wickerhauser 1992).  Nodes are returned in
frequency order: the natural (Paley) node of frequency band i is the Gray code i XOR (i >> 1),
the order of ``pywt.WaveletPacket.get_level(L, order="freq")``.  Energy of a node = Σ c²; with an
orthogonal wavelet and ``mode="periodization"`` on a record whose length is a multiple of 2^L
the energies add up to Σ x² (Parseval), which is why periodization (exact for a periodic TSA)
is the default.  Computed for all records at once along the last axis.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as v
from ._checks import as_records, restore


def frequency_order(level: int) -> np.ndarray:
    """Natural-order index of the node in each frequency band of ``level`` (Gray code)."""
    i = np.arange(2 ** v.integer("level", level, lo=0))
    return i ^ (i >> 1)


def wavelet_packet_energies(x, wavelet: str = "db4", level: int = 3, mode: str = "periodization",
                            relative: bool = True) -> np.ndarray:
    """Energies Σ c² of the 2^``level`` wavelet-packet nodes of each record, in frequency order.

    (n_records, 2^level) or (2^level,); divided by their sum when ``relative``.
    """
    import pywt

    xa, one_d = as_records("x", x, min_length=2)
    level = v.integer("level", level, lo=1, hi=10)
    v.choice("wavelet", wavelet, pywt.wavelist(kind="discrete"))
    v.choice("mode", mode, pywt.Modes.modes)
    nodes = [xa]
    for _ in range(level):
        nodes = [c for a in nodes for c in pywt.dwt(a, wavelet, mode=mode, axis=-1)]
    e = np.stack([np.einsum("ij,ij->i", c, c) for c in nodes], axis=1)[:, frequency_order(level)]
    if relative:
        tot = e.sum(axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            e = np.where(tot > 0, e / np.where(tot > 0, tot, 1.0), np.nan)
    return restore(e, one_d)


__all__ = ["frequency_order", "wavelet_packet_energies"]
