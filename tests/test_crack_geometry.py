"""One crack geometry for the PEM, the FEM and the dataset labels: the path lies in the metal.

Oracle: the tooth's boundary as the FEM meshes it (:func:`gearbench.fem.outline.gear_outline`, built from the
rack-generation formulas independently of :func:`gearbench.crack.in_metal`), tested point by point with
matplotlib's polygon containment.  Tolerances: points are tested 1 µm inside the path's ends (the mouth lies on
the boundary); the mouth from the dense fillet table and the FEM's 801-point polyline agree to 1 µm (chord error
of the polyline, about 0.05 µm, with margin).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path as PolyPath

import gearbench as gb
from gearbench import crack as C
from gearbench import datasets as D
from gearbench.fem.outline import gear_outline
from gearbench.stiffness.tooth import ToothBeam

PRESETS = ("A", "B")
#: every start rule and the ends of the per-unit start range (tangent angles in rad)
STARTS = ("iso30", "base", "root", math.radians(25.0), math.radians(35.0))
#: the largest dataset depth (the built-in leaderboard config: 2.4 mm, set A); set B: its table's largest check depth
LARGEST = {"A": 2.4e-3, "B": 1.6e-3}


def _outline(gear):
    pieces = gear_outline(gear, teeth=range(-1, 2))
    return PolyPath(np.vstack([p.xy for p in pieces]))


def _inside_fraction(poly, path):
    t = np.linspace(1e-6, path.depth - 1e-6, 801)
    pts = np.column_stack([path.mouth.h - t * math.sin(path.angle), path.mouth.u + t * math.cos(path.angle)])
    return float(np.mean(poly.contains_points(pts)))


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("start", STARTS, ids=["iso30", "base", "root", "tangent25", "tangent35"])
def test_every_preset_and_start_gives_a_path_in_metal_or_a_refusal(preset, start):
    """Each start at the crack angles of the dataset range (65–75°) and depths 0.1 mm … the largest: the path
    lies wholly in the meshed tooth (so q0 is the depth in the metal) or is refused naming why; the root-circle
    start (fillet tangent 83–85°) is refused at every such angle, its first 0.1 mm lying in the tooth gap."""
    gear = gb.presets.get(preset).pinion
    poly = _outline(gear)
    for deg in (65.0, 70.0, 75.0):
        for q in np.linspace(0.1e-3, LARGEST[preset], 6):
            crack = C.Crack(float(q), math.radians(deg))
            if start == "root":
                with pytest.raises(ValueError, match=r"not in the metal.*tooth gap"):
                    C.crack_path(gear, crack, start)
                bad = C.CrackPath(C.crack_mouth(gear, start), 0.0, 0.0, crack.angle, 0.1e-3)
                assert _inside_fraction(poly, bad) < 0.5
                continue
            path = C.crack_path(gear, crack, start)
            assert path.depth == crack.depth
            assert _inside_fraction(poly, path) == 1.0, (preset, start, deg, q)


def test_a_path_leaving_the_metal_is_refused_and_the_oracle_agrees():
    """Set B, iso30, 70°: 3.5 mm runs out through the other flank (refused); 3.0 mm stays in (accepted)."""
    gear = gb.presets.get("B").pinion
    poly = _outline(gear)
    with pytest.raises(ValueError, match="other flank"):
        C.crack_path(gear, C.Crack(3.5e-3), "iso30")
    mouth = C.crack_mouth(gear, "iso30")
    assert _inside_fraction(poly, C.CrackPath(mouth, 0, 0, C.DEFAULT_ANGLE, 3.5e-3)) < 1.0
    assert _inside_fraction(poly, C.crack_path(gear, C.Crack(3.0e-3), "iso30")) == 1.0


def test_start_rules_name_the_fillet_points():
    """iso30: the fillet tangent is 30° to the centre line (the mouth on the generated fillet, r between the root
    and form circles); base: the mouth radius is rb; an impossible tangent or a base circle off the fillet is
    refused naming the range."""
    for preset in PRESETS:
        g = gb.presets.get(preset).pinion
        m = C.crack_mouth(g, "iso30")
        assert math.degrees(m.tangent) == pytest.approx(30.0, abs=1e-6)
        assert g.root_radius < m.radius < g.form_radius
        assert C.crack_mouth(g, "base").radius == pytest.approx(g.base_radius, rel=1e-9)
        with pytest.raises(ValueError, match="allowed range"):
            C.crack_mouth(g, math.radians(89.9))
    with pytest.raises(ValueError, match="base circle"):
        C.crack_mouth(gb.presets.get("B").gear, "base")          # 90 teeth: rb < rf
    with pytest.raises(ValueError, match="crack_start"):
        C.crack_mouth(gb.presets.get("A").pinion, "tip")


def test_pem_and_fem_use_the_same_mouth():
    """The PEM beam's crack point (hc, u_c) and the FEM's slit mouth are the rule's fillet point (1 µm)."""
    from gearbench.fem.tooth import crack_segment

    for preset in PRESETS:
        system = gb.presets.get(preset)
        for start in ("iso30", "base", math.radians(27.0)):
            m = C.crack_mouth(system.pinion, start)
            beam = ToothBeam.of(system.pinion, system.root_model, start)
            assert (beam.h_crack, beam.u_crack) == pytest.approx((m.h, m.u), abs=1e-12)
            mouth, _tip = crack_segment(system.pinion, C.Crack(1e-3), m.radius)
            assert np.hypot(*(mouth - np.array([m.h, m.u]))) < 1e-6


def test_the_pem_refuses_a_crack_in_the_gap():
    """mesh_stiffness with a root-circle start refuses the 70° crack (it is not in the metal), every method."""
    system = gb.presets.get("A").with_(crack_start="root")
    for method in (1, 3, "fem"):
        with pytest.raises(ValueError, match="not in the metal"):
            gb.mesh_stiffness(system, gb.Crack(0.2e-3), method=method, points_per_mesh=20, n_slices=2)


def test_units_draw_their_crack_and_records_carry_it():
    """Each unit draws its start tangent, angle and length per depth inside the declared ranges (not all equal);
    its records' columns carry them, and the labelled crack lies in the metal of the unit's pinion."""
    spec = D.DatasetSpec(name="walk", scenarios=["uniform", "depth_and_length"], depths_mm=[0.0, 0.2, 2.4],
                         speeds_rpm=[3000.0], loads_nm=[60.0], snr_db=[20.0], units=5, revolutions=1)
    cv = spec.variability.crack
    units = [D.make_unit(spec, i) for i in range(spec.units)]
    for u in units:
        assert cv.start_tangent_deg[0] <= math.degrees(u.crack_start) <= cv.start_tangent_deg[1]
        assert cv.angle_deg[0] <= math.degrees(u.crack_angle) <= cv.angle_deg[1]
        assert cv.length_per_depth[0] <= u.length_per_depth <= cv.length_per_depth[1]
    assert len({u.crack_angle for u in units}) == spec.units
    ref = gb.presets.get("A").crack_reference_thickness
    for shard in range(len(spec.shards())):
        system, cracks, labels = D.shard_cases(spec, shard)
        unit = units[spec.shards()[shard][0]]
        assert system.crack_start == unit.crack_start
        poly = _outline(system.pinion)
        for crack, (_sc, d) in zip(cracks, labels, strict=True):
            cols = D.crack_columns(crack, system.pinion.face_width, ref, C.DEFAULT_ANGLE, unit, system.pinion)
            assert cols["crack_start_tangent_deg"] == pytest.approx(math.degrees(unit.crack_start))
            assert cols["crack_angle_deg"] == pytest.approx(math.degrees(unit.crack_angle))
            if crack is not None:
                assert cols["depth_mm"] == pytest.approx(d)
                path = C.crack_path(system.pinion, crack, system.crack_start)
                assert path.mouth.radius * 1e3 == pytest.approx(cols["crack_mouth_radius_mm"])
                assert _inside_fraction(poly, path) == 1.0


def test_a_spec_whose_crack_range_leaves_the_metal_is_refused():
    """A start range reaching the root-circle side (85°) puts the 70° crack in the gap: the spec is refused."""
    with pytest.raises(ValueError, match="not in the metal"):
        D.DatasetSpec(name="bad", scenarios=["uniform"], depths_mm=[0.0, 0.2], speeds_rpm=[3000.0], loads_nm=[60.0],
                      snr_db=[20.0], variability={"crack": {"start_tangent_deg": (30.0, 82.0)}})
