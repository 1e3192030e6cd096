"""Static stiffness of one tooth pair at given contact points of the path of contact.

The same terms as :func:`gearbench.stiffness.mesh_stiffness` (seed Paper II eq. 13), evaluated at
LOA coordinates s instead of an angle grid, one pair carrying the load:

    c_pair(s) = 1/Kh + 1/Ktp(s) + 1/Kfp(s) + 1/Ktg(s) + 1/Kfg(s)

Used to compare the potential-energy method with the finite-element reference (:mod:`gearbench.fem`).
"""

from __future__ import annotations

import numpy as np

from ..presets import GearSystem
from .fillet import fillet_compliance, hertz_compliance
from .tooth import ToothBeam, tooth_terms


def pair_terms(system: GearSystem, s, cracks=(None,), settings=None, *, method=None, n_slices=None,
               method3_exponent: float | None = None) -> dict:
    """Compliances (m/N) at LOA coordinates ``s`` (m) under the system's modelling choices.

    ``settings``, ``method``, ``n_slices``: the cracked-tooth method and the width slices, as in
    :func:`gearbench.mesh_stiffness` (:class:`~gearbench.stiffness.StiffnessSettings`, None: the table's
    defaults; the PEM comparisons pass ``FINE_GRID.replace(method=1)``).

    Returns a dict with ``tooth_p`` (n_cases, n), ``fillet_p``, ``tooth_g``, ``fillet_g`` (n,),
    ``hertz`` (scalar) and ``pair`` (n_cases, n) = their sum.  ``method="fem"``: the FEM table's
    compliances (:func:`gearbench.stiffness.fem_table.fem_compliances`: ``pinion``, ``tooth_p``,
    ``local_p``, ``tooth_g``, ``local_g``, ``gap``, ``pair``).
    """
    from .mesh import stiffness_settings

    st = stiffness_settings(settings, method=method, n_slices=n_slices)
    method, n_slices = st.method, st.n_slices
    s = np.atleast_1d(np.asarray(s, dtype=float))
    if method == "fem":
        from .fem_table import fem_compliances

        return fem_compliances(system, s, list(cracks), n_slices)
    pair = system.pair
    mat = system.material
    e_mod, g_mod = mat.youngs_modulus, mat.shear_modulus
    a1p, a1g = pair.load_angles_at(s)
    tp = tooth_terms(ToothBeam.of_system(system, "pinion"), a1p, list(cracks), method, e_mod, g_mod,
                     n_slices, method3_exponent)
    tg = tooth_terms(ToothBeam.of_system(system, "gear"), a1g, [None], 1, e_mod, g_mod, 1)
    out = {"tooth_p": 1.0 / tp["tooth"], "tooth_g": 1.0 / tg["tooth"][0],
           "fillet_p": fillet_compliance(pair.pinion, a1p, e_mod, system.fillet_angle, system.fillet_distance),
           "fillet_g": fillet_compliance(pair.gear, a1g, e_mod, system.fillet_angle, system.fillet_distance),
           "hertz": hertz_compliance(pair.pinion.face_width, e_mod, mat.poisson_ratio)}
    out["pair"] = out["hertz"] + out["tooth_p"] + out["fillet_p"][None] + out["tooth_g"][None] + out["fillet_g"][None]
    return out
