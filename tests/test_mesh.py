"""The mesh-stiffness event grid: breakpoints from the geometry, exact one-sided values, the quintic
spline between them (mesh events exact, Km between breakpoints converged)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gearbench as gb
from gearbench.crack import paper2_cases
from gearbench.stiffness import FINE_GRID, MeshGrid, spline
from gearbench.stiffness.mesh import pitch_phase

A = gb.presets.get("A")
B = gb.presets.get("B")
CASE20 = paper2_cases("depth_and_length")[19]


@pytest.mark.parametrize("system", [A, B], ids=["A", "B"])
def test_breakpoints_are_the_contact_events(system):
    """Every tooth j enters at j·θm, leaves at j·θm + CR·θm and crosses the pitch point at
    j·θm + (s_pitch − s_start)/rb1: exactly the segment boundaries (to round-off), nothing else."""
    pair = system.pair
    grid = MeshGrid.of(pair, 25)
    tm, n1 = pair.mesh_angle, pair.pinion.n_teeth
    events = np.concatenate([np.arange(n1) * tm + off for off in
                             (0.0, pair.engagement_angle, (pair.s_pitch - pair.s_start) / pair.pinion.base_radius)])
    events = np.sort(np.mod(events, 2 * math.pi))
    np.testing.assert_allclose(grid.breakpoints[:-1], events, rtol=0, atol=1e-14)
    assert grid.breakpoints[-1] == 2 * math.pi
    assert sorted(grid.cycle_events) == ["entry", "exit", "pitch"]


def test_nodes_are_exact_one_sided_values():
    """A breakpoint node appears twice: at an entry the right node has one pair more, whose stiffness
    is the pair stiffness at phase 0; Km there equals a direct evaluation of the pairs in contact
    (no snapping to a grid)."""
    ms = gb.mesh_stiffness(A, None, FINE_GRID, points_per_mesh=25)
    g = ms.grid
    entry = g.node0[g.cycle_segments]              # first node of cycle 1: tooth 1 enters
    left = entry - 1
    assert ms.angle[left] == pytest.approx(ms.angle[entry], abs=1e-15)
    assert ms.n_pairs[entry] == ms.n_pairs[left] + 1
    k_entry = ms.terms["pair_healthy"][0]          # the pair stiffness at engagement phase 0
    assert ms.phase[0] == 0.0
    assert ms.km[0, entry] - ms.km[0, left] == pytest.approx(k_entry, rel=1e-9)


def test_spline_interpolates_and_is_c4():
    """The not-a-knot quintic: node values reproduced, derivatives 1–4 continuous at the interior
    nodes (to 1e-12 of their size), any quintic polynomial reproduced to round-off."""
    n = 9
    x = np.arange(n + 1.0)
    y = np.stack([np.sin(0.6 * x), np.polyval([0.002, -0.01, 0.07, 0.5, -1.2, 0.3], x)], axis=1)
    a = spline.coefficients(y)                      # (n, 6, 2)
    np.testing.assert_allclose(spline.evaluate(np.moveaxis(a, 2, 0), -0.5), y[:-1].T, atol=1e-14)
    np.testing.assert_allclose(spline.evaluate(np.moveaxis(a, 2, 0), 0.5), y[1:].T, atol=1e-12)
    for k in range(1, 5):
        w = [math.factorial(j) / math.factorial(j - k) for j in range(k, 6)]
        left = sum(w[j - k] * a[:-1, j] * 0.5 ** (j - k) for j in range(k, 6))
        right = sum(w[j - k] * a[1:, j] * (-0.5) ** (j - k) for j in range(k, 6))
        assert np.max(np.abs(left - right)) <= 1e-12 * np.max(np.abs(left)), k
    xs = np.linspace(0, n, 301)
    i = np.minimum(xs.astype(int), n - 1)
    poly = spline.evaluate(a[i, :, 1], xs - i - 0.5)
    ref = np.polyval([0.002, -0.01, 0.07, 0.5, -1.2, 0.3], xs)
    np.testing.assert_allclose(poly, ref, rtol=0, atol=1e-13 * np.max(np.abs(ref)))


@pytest.mark.parametrize(("method", "tol"), [(1, 2e-7), (3, 1.5e-6)])
def test_km_between_breakpoints_is_converged_at_25_points_per_mesh(method, tol):
    """Km of case 20 from the spline on the 25-points-per-mesh grid against Km computed directly at
    the nodes of an 800-points grid (on the same side of each breakpoint), relative; tolerances 10x the
    achieved 1.7e-8 (method 1) and 1.4e-7 (method 3, whose limiting curve is less smooth in the contact
    position); the linear interpolation of the old grid was off by up to 0.74 cell at the steps."""
    lo = gb.mesh_stiffness(A, CASE20, FINE_GRID, method=method, points_per_mesh=25)
    hi = gb.mesh_stiffness(A, CASE20, FINE_GRID, method=method, points_per_mesh=800)
    seg = lo.grid.segment_of(hi.angle)
    at_end = hi.grid.local == hi.grid.n_cells[hi.grid.segment]          # left-side nodes of a breakpoint
    seg = np.where(at_end, (seg - 1) % lo.grid.n_segments, seg)
    got = lo.grid.evaluate(lo.grid.coefficients(lo.km[0]), hi.angle, seg)
    assert np.max(np.abs(got / hi.km[0] - 1)) < tol


def test_km_at_is_right_continuous():
    ms = gb.mesh_stiffness(A, None, FINE_GRID, points_per_mesh=25)
    g = ms.grid
    bp = g.breakpoints[g.cycle_segments]            # entry of tooth 1
    after, before = ms.km_at([bp, bp - 1e-12])
    assert after - before > 1e8                     # a pair more just after the entry
    assert pitch_phase(A.pair) == pytest.approx((A.pair.s_pitch - A.pair.s_start) / A.pinion.base_radius)
