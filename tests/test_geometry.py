import math

import numpy as np
import pytest

from gearbench import presets
from gearbench.geometry import Gear, GearPair


def test_contact_ratio_of_presets_is_computed():
    """Physical validation, seed Table 3.1/3.2: CR 1.63 (set A) and 1.76 (set B), ±0.01 (rounding)."""
    assert presets.get("A").pair.contact_ratio == pytest.approx(1.63, abs=0.01)
    assert presets.get("B").pair.contact_ratio == pytest.approx(1.76, abs=0.01)


def test_radii_and_pitch_of_set_a():
    p = presets.get("A").pinion
    assert p.pitch_radius == pytest.approx(25e-3)
    assert p.base_radius == pytest.approx(25e-3 * math.cos(math.radians(20)))
    assert p.root_radius == pytest.approx(22.5e-3)
    assert p.tip_radius == pytest.approx(27e-3)
    pair = presets.get("A").pair
    assert pair.base_pitch == pytest.approx(math.pi * 2e-3 * math.cos(math.radians(20)))
    assert pair.centre_distance == pytest.approx(55e-3)


def test_profile_half_thickness_matches_circular_thickness_at_pitch_circle():
    """At the pitch circle the tooth thickness is π·m/2 for a standard gear."""
    g = presets.get("A").pinion
    h, _ = g.profile_point(g.pitch_radius)
    # chordal half thickness r·sin(π/(2N))
    assert float(h) == pytest.approx(g.pitch_radius * math.sin(math.pi / (2 * g.n_teeth)), rel=1e-12)


def test_load_angle_at_pitch_point_is_pressure_angle_minus_half_tooth_angle():
    pair = presets.get("A").pair
    a1p, a1g = pair.load_angles_at(pair.s_pitch)
    a0 = math.radians(20)
    assert float(a1p) == pytest.approx(math.tan(a0) - pair.pinion.base_half_angle, rel=1e-12)
    assert float(a1g) == pytest.approx(math.tan(a0) - pair.gear.base_half_angle, rel=1e-12)


def test_contacts_follow_teeth_and_pairs_alternate():
    pair = presets.get("A").pair
    n = 25 * 200
    theta = np.arange(n) * 2 * math.pi / n
    _phase, tooth, active = pair.contacts(theta)
    n_pairs = active.sum(axis=1)
    assert set(np.unique(n_pairs)) == {1, 2}
    # fraction of double contact = CR − 1
    assert np.mean(n_pairs == 2) == pytest.approx(pair.contact_ratio - 1, abs=2 / 200)
    # tooth 0 is in contact for CR mesh cycles, starting at angle 0
    in0 = np.any(active & (tooth == 0), axis=1)
    assert in0[0]
    assert np.mean(in0) == pytest.approx(pair.contact_ratio / 25, abs=2 / n)


def test_driver_reverses_the_path():
    pair = presets.get("A").pair
    from dataclasses import replace
    g = replace(pair, driver="gear")
    assert float(pair.engagement_position(0.0)) == pytest.approx(pair.s_start)
    assert float(g.engagement_position(0.0)) == pytest.approx(pair.s_end)


@pytest.mark.parametrize(("field", "value"), [("module", -1.0), ("n_teeth", 3), ("pressure_angle", 0.0),
                                              ("face_width", float("nan")), ("bore_radius", 0.05)])
def test_bad_gear_input_names_the_field(field, value):
    kw = {"n_teeth": 25, "module": 2e-3, "pressure_angle": math.radians(20), "face_width": 0.02, "bore_radius": 0.01}
    kw[field] = value
    with pytest.raises((ValueError, TypeError), match=field):
        Gear(**kw)


def test_contact_ratio_below_one_is_refused():
    # addendum shortened until the path of contact is shorter than the base pitch
    kw = {"module": 2e-3, "pressure_angle": math.radians(20), "face_width": 0.02, "bore_radius": 0.01,
          "addendum_coef": 0.4}
    with pytest.raises(ValueError, match="contact_ratio"):
        GearPair(Gear(n_teeth=25, **kw), Gear(n_teeth=30, **kw))


def test_unknown_preset():
    with pytest.raises(ValueError, match="preset"):
        presets.get("Z")
