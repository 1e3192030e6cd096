import math

import numpy as np
import pytest

from gearbench import Crack
from gearbench import crack as C


def test_depth_profiles_follow_chen_and_shao():
    w = 0.02
    z = np.linspace(0, w, 11)
    short = Crack(depth=1e-3, length=0.01)
    np.testing.assert_allclose(short.depth_profile(z, w),
                               np.where(z <= 0.01, 1e-3 * np.sqrt(np.clip((0.01 - z) / 0.01, 0, 1)), 0))
    through = Crack(depth=1e-3, end_depth=0.4e-3)
    np.testing.assert_allclose(through.depth_profile(z, w), np.sqrt(1e-6 - (1e-6 - 0.16e-6) * z / w))
    assert np.all(Crack(depth=1e-3).depth_profile(z, w) == 1e-3)


def test_paper2_tables():
    """Seed Paper II Tables 4-6: 20 cases; depth_and_length Wc = 25·q0 up to W, then q2 from Table 6."""
    for sc in ("uniform", "parabolic_depth", "depth_and_length"):
        cases = C.paper2_cases(sc)
        assert len(cases) == 20
        assert [round(c.depth * 1e3, 4) for c in cases] == list(C.PAPER2_Q0_MM)
    dl = C.paper2_cases("depth_and_length")
    assert dl[5].length == pytest.approx(10e-3)  # case 6: q0 0.4, Wc 10 mm
    assert dl[19].end_depth == pytest.approx(1.355e-3)
    assert dl[19].length is None
    assert C.paper2_cases("parabolic_depth")[10].end_depth == 0.0


def test_crack_level():
    """CL against 3.72 mm (set A): case 20 (1.8 mm) is 48.38 % (Paper II Table 4)."""
    assert Crack(depth=1.8e-3).level(3.72e-3) == pytest.approx(48.39, abs=0.01)


def test_along_scenarios_and_series():
    assert C.along("depth_and_length", 0.4e-3).length == pytest.approx(10e-3)
    assert C.along("depth_and_length", 1.05e-3).end_depth == pytest.approx(0.5125e-3)
    assert C.along("parabolic_length", 0.9e-3, max_depth=1.8e-3).length == pytest.approx(10e-3)
    for name in C.SERIES:
        assert len(C.series(name)) >= 4
    assert len(C.series("paper6")) == 11
    assert len(C.series("paper4")) == 13


@pytest.mark.parametrize(("kw", "field"), [({"depth": -1e-4}, "depth"), ({"depth": float("nan")}, "depth"),
                                           ({"depth": 1e-3, "angle": 0.0}, "angle"),
                                           ({"depth": 1e-3, "angle": math.pi / 2}, "angle"),
                                           ({"depth": 1e-3, "end_depth": 2e-3}, "end_depth")])
def test_bad_crack_input(kw, field):
    with pytest.raises(ValueError, match=field):
        Crack(**kw)


def test_crack_deeper_than_the_tooth_is_refused():
    with pytest.raises(ValueError, match="depth"):
        Crack(depth=2.5e-3).check_against(0.02, 1.8e-3)
    with pytest.raises(ValueError, match="length"):
        Crack(depth=1e-3, length=0.03).check_against(0.02, 1.8e-3)


def test_unknown_scenario():
    with pytest.raises(ValueError, match="scenario"):
        C.along("spiral", 1e-3)


def test_a_crack_of_full_length_ends_at_zero_depth():
    """Chen & Shao's profile q0·sqrt((Wc − z)/Wc) at Wc = W is the through crack with q2 = 0 — not a
    uniform crack (the old code turned Crack(length=W) into a uniform one)."""
    w = 0.02
    z = np.linspace(0, w, 41)
    full = Crack(depth=1e-3, length=w)
    np.testing.assert_allclose(full.depth_profile(z, w), Crack(depth=1e-3, end_depth=0.0).depth_profile(z, w),
                               rtol=1e-12, atol=1e-18)
    assert full.end_depth_at(w) == 0.0
    assert full.length_at(w) == w
    assert Crack(depth=1e-3).end_depth_at(w) == 1e-3
    assert Crack(depth=1e-3).length_at(w) == w
    assert Crack(depth=1e-3, length=0.005).end_depth_at(w) == 0.0


def test_parabolic_length_series_is_monotone_without_a_jump():
    """The parabolic_length series (q0 = 1 mm, Wc = 0 … W): the reduction of the minimum Km in the
    cracked window grows monotonically, and the last step (to Wc = W) is no larger than 1.5× the one
    before (achieved 1.03; it was 13× when the last case became uniform: 5.8 % → 10.4 %)."""
    import gearbench as gb

    ms = gb.mesh_stiffness(gb.presets.get("A"), C.paper2_cases("parabolic_length"), points_per_mesh=25,
                           n_slices=20)
    mins = ms.km[:, ms.cracked_window()].min(axis=1)
    red = 1 - mins / mins[0]
    steps = np.diff(red)
    assert np.all(steps > 0)
    assert steps[-1] < 1.5 * steps[-2]


def test_parabolic_length_progress_does_not_depend_on_the_grid():
    """The progress parameter p maps to Wc = W·p/1.8 mm whatever grid it comes from."""
    assert C.along("parabolic_length", 0.9e-3).length == pytest.approx(10e-3)
    assert C.grid("parabolic_length", [0.0, 0.9e-3])[1].length == pytest.approx(10e-3)
    assert C.grid("parabolic_length", [0.0, 0.9e-3, 1.8e-3])[1].length == pytest.approx(10e-3)
    assert C.along("parabolic_length", 0.9e-3).depth == C.PARABOLIC_LENGTH_DEPTH
    with pytest.raises(ValueError, match="depth"):
        C.along("parabolic_length", 2.0e-3)


def test_as_cases_takes_one_case_or_a_sequence_and_names_the_argument():
    """``simulate`` (argument ``cracks``) and ``mesh_stiffness`` (``crack``) share one case-list check."""
    from gearbench import mesh_stiffness, presets, simulate
    from gearbench.crack import Crack, as_cases

    c = Crack(depth=1e-3)
    assert as_cases(None) == [None]
    assert as_cases(c) == [c]
    assert as_cases((None, c)) == [None, c]
    with pytest.raises(TypeError, match=r"^cracks must be a Crack, None or a sequence of them, got str 'x'$"):
        as_cases("x")
    with pytest.raises(TypeError, match=r"^crack\[1\] must be a Crack or None, got float 1\.0$"):
        as_cases([None, 1.0], "crack")
    with pytest.raises(ValueError, match=r"^cracks = \[\] : give at least one case"):
        as_cases([])
    system = presets.get("A")
    with pytest.raises(TypeError, match=r"^cracks\[0\] must be a Crack"):
        simulate(system, [0.5])
    with pytest.raises(ValueError, match=r"^crack = \[\] : give at least one case"):
        mesh_stiffness(system, [])
