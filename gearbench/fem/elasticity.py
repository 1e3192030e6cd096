"""Linear elasticity on a triangle mesh with quadratic elements (scikit-fem).

Assemble once, factorise once, solve for many load cases.

Plane strain (ε_zz = 0): Lamé λ = Eν/((1 + ν)(1 − 2ν)), μ = E/(2(1 + ν)).  Plane stress (σ_zz = 0):
λ* = 2λμ/(λ + 2μ) = Eν/(1 − ν²), μ unchanged.  Everything is per metre of thickness: a force in N/m,
displacements in m.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from .mesh import TriMesh

log = logging.getLogger(__name__)

PLANE = ("strain", "stress")


def _skfem():
    try:
        import skfem
    except ModuleNotFoundError as exc:  # pragma: no cover - exercised only without the extra
        raise ModuleNotFoundError("gearbench.fem needs the 'fem' extra: pip install 'gearbench[fem]' "
                                  "(scikit-fem and triangle)") from exc
    return skfem


def lame(youngs_modulus: float, poisson_ratio: float, plane: str) -> tuple[float, float]:
    """(λ, μ) of plane strain or (λ*, μ) of plane stress (Pa)."""
    v.choice("plane", plane, set(PLANE))
    e, nu = youngs_modulus, poisson_ratio
    mu = e / (2 * (1 + nu))
    lam = e * nu / ((1 + nu) * (1 - 2 * nu))
    if plane == "stress":
        lam = 2 * lam * mu / (lam + 2 * mu)
    return lam, mu


@dataclass
class ElasticModel:
    """Assembled and factorised plane model; ``solve(F)`` for load matrices (n_dofs, n_loads)."""

    mesh: object        # skfem.MeshTri
    basis: object       # skfem.Basis, vector P2
    fixed: np.ndarray   # fixed dof indices (zero displacement)
    free: np.ndarray
    _lu: object
    n_dofs: int

    @classmethod
    def build(cls, tri: TriMesh, youngs_modulus: float, poisson_ratio: float, plane: str,
              fixed_boundary=None, fixed_dofs=None, order: int = 2) -> ElasticModel:
        """Assemble K, fix the boundary dofs and factorise K_ff (SuperLU).

        The fixed dofs: those of the boundary facets whose midpoints (2, n) satisfy
        ``fixed_boundary`` (callable → bool mask), and the ``fixed_dofs``.
        """
        skfem = _skfem()
        from scipy.sparse.linalg import splu
        from skfem.models.elasticity import linear_elasticity

        mesh = skfem.MeshTri(tri.p.T.copy(), tri.t.T.copy())
        elem = skfem.ElementTriP2() if order == 2 else skfem.ElementTriP1()
        basis = skfem.Basis(mesh, skfem.ElementVector(elem), intorder=2 * order)
        lam, mu = lame(youngs_modulus, poisson_ratio, plane)
        k = skfem.asm(linear_elasticity(lam, mu), basis)
        fixed = np.zeros(0, dtype=np.int64)
        if fixed_boundary is not None:
            bf = mesh.boundary_facets()
            mid = mesh.p[:, mesh.facets[:, bf]].mean(axis=1)
            sel = bf[np.asarray(fixed_boundary(mid), dtype=bool)]
            if sel.size == 0:
                raise ValueError("fixed_boundary selects no boundary facet")
            fixed = np.union1d(fixed, basis.get_dofs(facets=sel).all())
        if fixed_dofs is not None:
            fixed = np.union1d(fixed, np.asarray(fixed_dofs, dtype=np.int64))
        free = np.setdiff1d(np.arange(basis.N), fixed)
        kff = k[free][:, free].tocsc()
        lu = splu(kff, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
        log.debug("elastic model: %d nodes, %d elements, %d dofs", mesh.p.shape[1], mesh.t.shape[1], basis.N)
        obj = cls(mesh, basis, fixed, free, lu, basis.N)
        obj._k = k
        return obj

    def solve(self, loads, prescribed=None):
        """Displacements (n_dofs, n_loads) for load vectors (n_dofs, n_loads).

        ``prescribed``: values of the fixed dofs (default zero).
        """
        f = np.asarray(loads, dtype=float)
        one = f.ndim == 1
        f = f.reshape(self.n_dofs, -1)
        u = np.zeros_like(f)
        rhs = f[self.free]
        if prescribed is not None:
            up = np.asarray(prescribed, dtype=float).reshape(len(self.fixed), -1)
            u[self.fixed] = up
            rhs = rhs - (self._k[self.free][:, self.fixed] @ up)
        u[self.free] = self._lu.solve(np.ascontiguousarray(rhs))
        return u[:, 0] if one else u

    def facet_load(self, facets, traction, intorder: int = 12):
        """Consistent nodal load of a traction t(x) (N/m², callable x (2, ...) → (2, ...)) on facets."""
        skfem = _skfem()
        from skfem import LinearForm

        fb = skfem.FacetBasis(self.mesh, self.basis.elem, facets=np.asarray(facets), intorder=intorder)

        @LinearForm
        def form(vv, w):
            tx = traction(w.x)
            return tx[0] * vv[0] + tx[1] * vv[1]

        return skfem.asm(form, fb)

    def resultant(self, f):
        """(Fx, Fy) of a nodal load vector: the sums of its x and of its y entries."""
        comp = self.component
        return np.array([f[comp == 0].sum(), f[comp == 1].sum()])

    @property
    def component(self):
        """0 for the x dofs, 1 for the y dofs."""
        comp = np.zeros(self.n_dofs, dtype=int)
        for arr in (self.basis.nodal_dofs, self.basis.facet_dofs):
            if arr.size:
                comp[arr[1]] = 1
        return comp

    def probes(self, points):
        """Matrix (2·n_points, n_dofs): rows 0..n−1 give u_x, rows n..2n−1 u_y at the points (2, n)."""
        return self.basis.probes(np.asarray(points, dtype=float)).tocsr()

    def boundary_facets(self):
        """(indices, midpoints (2, n)) of the boundary facets."""
        f = self.mesh.boundary_facets()
        mid = self.mesh.p[:, self.mesh.facets[:, f]].mean(axis=1)
        return f, mid
