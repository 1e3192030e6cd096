"""Checks of the FE machinery (mesher + P2 elasticity) against closed-form elasticity solutions.

* Cantilever with a parabolic end shear (Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed.
  1970, §21), plane stress, depth D, length L, end load P per unit thickness, x from the clamped end:
      u_x = −P·y/(6EI)·[(6L − 3x)·x + (2 + ν)(y² − D²/4)]
      u_y =  P/(6EI)·[3ν·y²(L − x) + (4 + 5ν)·D²x/4 + (3L − x)·x²]
  the exact field is prescribed on the clamped edge; the end deflection is
  PL³/(3EI) + (4 + 5ν)·PL/(2EA) (bending + shear).  Plane strain: E → E/(1 − ν²), ν → ν/(1 − ν).
* Thick ring (Lamé), bore r = a fixed, outer pressure p at r = b: u(r) = A·r + B/r with u(a) = 0
  and σ_r(b) = −p: A = −p/(2(λ + μ) + 2μ·a²/b²), B = −A·a² (λ → λ* for plane stress).
"""

from __future__ import annotations

import math

import numpy as np

from .elasticity import ElasticModel, lame
from .mesh import SizeField, triangulate


def _polygon(corners, h):
    pts = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        n = max(1, math.ceil(np.linalg.norm(b - a) / h))
        pts.append(a + (b - a) * np.linspace(0, 1, n + 1)[:-1, None])
    return np.vstack(pts)


def cantilever(plane: str = "stress", length: float = 10.0, depth: float = 2.0, youngs: float = 1000.0,
               nu: float = 0.3, h: float = 0.2):
    """(FEM end deflection, exact end deflection) of the Timoshenko–Goodier cantilever (units free)."""
    e, v = (youngs, nu) if plane == "stress" else (youngs / (1 - nu ** 2), nu / (1 - nu))
    p_load, d, L = 1.0, depth, length
    inertia = d ** 3 / 12
    corners = np.array([[0, -d / 2], [L, -d / 2], [L, d / 2], [0, d / 2]], dtype=float)
    tri = triangulate([_polygon(corners, h)], SizeField(h_max=h, grading=0.0))

    def exact(x, y):
        ux = -p_load * y / (6 * e * inertia) * ((6 * L - 3 * x) * x + (2 + v) * (y ** 2 - d ** 2 / 4))
        uy = p_load / (6 * e * inertia) * (3 * v * y ** 2 * (L - x) + (4 + 5 * v) * d ** 2 * x / 4
                                          + (3 * L - x) * x ** 2)
        return ux, uy

    import skfem

    mesh = skfem.MeshTri(tri.p.T.copy(), tri.t.T.copy())
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTriP2()))
    dofs = basis.get_dofs(lambda x: np.isclose(x[0], 0.0)).all()
    model = ElasticModel.build(tri, youngs, nu, plane, fixed_dofs=dofs)
    loc = model.basis.doflocs[:, model.fixed]
    ux, uy = exact(loc[0], loc[1])
    presc = np.where(model.component[model.fixed] == 0, ux, uy)
    f, mid = model.boundary_facets()
    end = f[np.isclose(mid[0], L)]
    load = model.facet_load(end, lambda x: np.array([0 * x[0], p_load / (2 * inertia) * (d ** 2 / 4 - x[1] ** 2)]))
    u = model.solve(load, prescribed=presc)
    fe = float((model.probes(np.array([[L], [0.0]])) @ u)[1])
    return fe, float(exact(L, 0.0)[1])


def ring(plane: str = "strain", a: float = 10e-3, b: float = 25e-3, youngs: float = 2e11, nu: float = 0.3,
         pressure: float = 1e6, n: int = 256):
    """(FEM, exact) radial displacement at r = (a + b)/2 and r = b of the Lamé ring."""
    ang = np.linspace(0, 2 * math.pi, n, endpoint=False)
    outer = b * np.column_stack([np.cos(ang), np.sin(ang)])
    inner = a * np.column_stack([np.cos(ang), np.sin(ang)])
    h = 2 * math.pi * a / n * 2
    tri = triangulate([outer, inner], SizeField(h_max=h, grading=0.0), holes=[(0.0, 0.0)])
    model = ElasticModel.build(tri, youngs, nu, plane, fixed_boundary=lambda x: np.hypot(x[0], x[1]) < a * 1.001)
    f, mid = model.boundary_facets()
    out = f[np.hypot(mid[0], mid[1]) > b * 0.999]

    def traction(x):
        r = np.hypot(x[0], x[1])
        return np.array([-pressure * x[0] / r, -pressure * x[1] / r])

    u = model.solve(model.facet_load(out, traction))
    lam, mu = lame(youngs, nu, plane)
    big_a = -pressure / (2 * (lam + mu) + 2 * mu * a ** 2 / b ** 2)
    big_b = -big_a * a ** 2
    r = 0.5 * (a + b)
    pts = np.array([[r * math.cos(0.3), r * math.cos(2.0)], [r * math.sin(0.3), r * math.sin(2.0)]])
    val = model.probes(pts) @ u
    ur_mid = np.mean([val[0] * math.cos(0.3) + val[2] * math.sin(0.3), val[1] * math.cos(2.0) + val[3] * math.sin(2.0)])
    p = model.mesh.p
    on = np.flatnonzero(np.abs(np.hypot(p[0], p[1]) - b) < 1e-9 * b)
    nd = model.basis.nodal_dofs
    ur_b = np.mean((u[nd[0, on]] * p[0, on] + u[nd[1, on]] * p[1, on]) / b)
    res = [(float(ur_mid), big_a * r + big_b / r), (float(ur_b), big_a * b + big_b / b)]
    return res


def all_checks():
    """[(name, FEM, exact)] for the documentation table."""
    out = []
    for plane in ("stress", "strain"):
        fe, ex = cantilever(plane)
        out.append((f"Timoshenko–Goodier cantilever L/D = 5, plane {plane}: end deflection", fe, ex))
    for plane in ("strain", "stress"):
        (m_fe, m_ex), (b_fe, b_ex) = ring(plane)
        out.append((f"Lamé ring a = 10, b = 25 mm, bore fixed, plane {plane}: u_r(mid)", m_fe, m_ex))
        out.append((f"Lamé ring, plane {plane}: u_r(b)", b_fe, b_ex))
    return out
