"""Triangular meshes of the gear model (Shewchuk's Triangle) with a graded size field and a slit crack.

The domain is the ring between the bore and the outline of :mod:`.outline`.  Element size follows
a size field h(x) = min(h_max, h_bore, h_tooth + g·d_tooth(x), h_crack + g·d_crack(x),
h_tip + g·d_tip(x)): fine on the loaded tooth, finer along the crack and finest at the crack tip,
growing with slope g away from them.  Boundary pieces are sampled at that spacing, Triangle builds a
quality mesh (minimum angle 30°) and two refinement passes bring every triangle under its area
target (√3/4·h(centroid)²).

The crack is a straight segment from the mouth (a vertex of the +h fillet of the loaded tooth) to
the tip, inserted as a constrained segment; afterwards every node on it except the tip is
duplicated and the triangles on one side of it renumbered to the copies, so the two crack faces
are free boundaries (a slit; quadratic elements then get separate mid-side nodes as well).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _triangle():
    try:
        import triangle
    except ModuleNotFoundError as exc:  # pragma: no cover - exercised only without the extra
        raise ModuleNotFoundError("gearbench.fem needs the 'fem' extra: pip install 'gearbench[fem]' "
                                  "(scikit-fem and triangle)") from exc
    return triangle


@dataclass(frozen=True)
class SizeField:
    """Target element edge length h(x) (m): see the module doc.

    Attributes are the fine sizes (m) and the point sets they are measured from.
    """

    h_max: float
    grading: float
    features: tuple = field(default_factory=tuple)  # ((points (n,2), h0), ...)

    def __call__(self, x):
        """Target edge length (m) at points x (n, 2): min(h_max, h0 + grading·distance) over the features."""
        from scipy.spatial import cKDTree

        x = np.atleast_2d(x)
        h = np.full(x.shape[0], self.h_max)
        for pts, h0 in self.features:
            d, _ = cKDTree(pts).query(x)
            h = np.minimum(h, h0 + self.grading * d)
        return h


def resample(xy, size, keep_ends=True):
    """Points along the polyline ``xy`` spaced by the size field (both ends kept)."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    mid = 0.5 * (xy[:-1] + xy[1:])
    dens = np.concatenate([[0.0], np.cumsum(seg / size(mid))])  # number of elements up to s
    n = max(1, math.ceil(dens[-1] - 1e-9))
    targets = np.linspace(0.0, dens[-1], n + 1)
    st = np.interp(targets, dens, s)
    out = np.column_stack([np.interp(st, s, xy[:, 0]), np.interp(st, s, xy[:, 1])])
    out[0], out[-1] = xy[0], xy[-1]
    return out


@dataclass
class TriMesh:
    """A triangulation: nodes ``p`` (n, 2) (m), triangles ``t`` (m, 3), and what was cut.

    crack_nodes : pairs (node on the − side, its copy on the + side) along the crack, mouth first
    crack_tip : node index of the crack tip (−1 if no crack)
    """

    p: np.ndarray
    t: np.ndarray
    crack_nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    crack_tip: int = -1

    @property
    def n_nodes(self) -> int:
        """Number of mesh nodes."""
        return self.p.shape[0]


def triangulate(loops, size: SizeField, crack=None, holes=(), min_angle: float = 30.0,
                passes: int = 2) -> TriMesh:
    """Quality triangulation of the region bounded by closed ``loops`` (each (n, 2), not repeated).

    crack : None or (mouth (2,), tip (2,)): the mouth must be a vertex of one loop.
    holes : points inside holes (e.g. the bore centre).
    """
    tr = _triangle()
    verts, segs = [], []
    off = 0
    mouth_index = None
    for loop in loops:
        loop = np.asarray(loop, dtype=float)
        n = loop.shape[0]
        verts.append(loop)
        idx = off + np.arange(n)
        segs.append(np.column_stack([idx, np.roll(idx, -1)]))
        if crack is not None:
            d = np.linalg.norm(loop - np.asarray(crack[0]), axis=1)
            if d.min() < 1e-12:
                mouth_index = off + int(np.argmin(d))
        off += n
    if crack is not None:
        if mouth_index is None:
            raise ValueError("crack mouth is not a boundary vertex")
        mouth, tip = np.asarray(crack[0], float), np.asarray(crack[1], float)
        line = resample(np.vstack([mouth + (tip - mouth) * f for f in np.linspace(0, 1, 201)]), size)
        inner = line[1:]
        idx = np.concatenate([[mouth_index], off + np.arange(inner.shape[0])])
        verts.append(inner)
        segs.append(np.column_stack([idx[:-1], idx[1:]]))
        off += inner.shape[0]
    data = {"vertices": np.vstack(verts), "segments": np.vstack(segs)}
    if len(holes):
        data["holes"] = np.asarray(holes, dtype=float)
    q = f"pq{min_angle:g}"
    out = tr.triangulate(data, q)
    for _ in range(passes):
        p, t = out["vertices"], out["triangles"]
        target = math.sqrt(3) / 4 * size(p[t].mean(axis=1)) ** 2
        e1, e2 = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        if np.all(area <= 1.05 * target):
            break
        out = tr.triangulate({"vertices": p, "triangles": t, "segments": out["segments"],
                              "triangle_max_area": target}, "r" + q + "a")
    mesh = TriMesh(np.array(out["vertices"], dtype=float), np.array(out["triangles"], dtype=np.int64))
    if crack is not None:
        mesh = _slit(mesh, np.asarray(crack[0], float), np.asarray(crack[1], float))
    return mesh


def _slit(mesh: TriMesh, mouth, tip) -> TriMesh:
    """Duplicate the nodes on the segment mouth–tip (except the tip) for the triangles on its + side."""
    p, t = mesh.p, mesh.t.copy()
    d = tip - mouth
    length = float(np.linalg.norm(d))
    e = d / length
    nrm = np.array([-e[1], e[0]])
    rel = p - mouth
    along = rel @ e
    off = rel @ nrm
    tol = 1e-9 * length
    on = (np.abs(off) < tol) & (along > -tol) & (along < length - tol)
    tip_node = int(np.argmin(np.linalg.norm(p - tip, axis=1)))
    if np.linalg.norm(p[tip_node] - tip) > tol:
        raise RuntimeError("crack tip is not a mesh node")
    on[tip_node] = False
    nodes = np.flatnonzero(on)
    if nodes.size < 1:
        raise RuntimeError("no mesh node on the crack")
    copy = {int(k): p.shape[0] + i for i, k in enumerate(nodes[np.argsort(along[nodes])])}
    side = (p[t].mean(axis=1) - mouth) @ nrm > 0
    touched = np.isin(t, nodes)
    for j in np.flatnonzero(side & touched.any(axis=1)):
        t[j] = [copy.get(int(k), int(k)) for k in t[j]]
    order = nodes[np.argsort(along[nodes])]
    p_new = np.vstack([p, p[order]])
    pairs = np.column_stack([order, [copy[int(k)] for k in order]])
    return TriMesh(p_new, t, crack_nodes=pairs, crack_tip=tip_node)
