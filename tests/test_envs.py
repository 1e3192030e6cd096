"""gearbench/GearInspection-v0: gymnasium conformance, determinism, configuration errors, crack growth.

Small configurations only (a 5-depth bank, one operating point, 3 simulated revolutions): the whole file
runs in well under a minute on one core.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.integrate import quad, solve_ivp

import gearbench
import gearbench.envs  # registers the environment
from gearbench.envs import measurement
from gearbench.envs.degradation import CrackGrowth, CrackState, EpisodeMaterial, geometry_factor, root_stress
from gearbench.envs.gear_inspection import GearInspectionEnv

TINY_MEAS = {"revolutions": 3.0, "drop_revolutions": 1.0, "points_per_mesh": 20, "n_slices": 5}


def tiny(tmp_path, **kw):
    base = {"speeds_rpm": (2400.0,), "loads": (30.0,), "measurement": TINY_MEAS, "n_depths": 5, "n_draws": 4,
            "cache_dir": str(tmp_path / "cache"), "progress": False, "horizon": 40, "n_reference": 2}
    base.update(kw)
    return base


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("envcache")


def rollout(env, seed, n, actions_seed=0):
    rng = np.random.default_rng(actions_seed)
    obs, _ = env.reset(seed=seed)
    traj = [obs.copy()]
    rewards, depths = [], []
    for _ in range(n):
        obs, r, term, trunc, info = env.step(int(rng.integers(3)))
        traj.append(obs.copy())
        rewards.append(r)
        depths.append(info["depth"])
        if term or trunc:
            break
    return np.array(traj), np.array(rewards), np.array(depths)


def test_registered_by_string_entry_point():
    spec = gym.spec("gearbench/GearInspection-v0")
    assert spec.entry_point == "gearbench.envs.gear_inspection:GearInspectionEnv"


def test_check_env_bank(cache):
    env = gym.make("gearbench/GearInspection-v0", **tiny(cache))
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32
    assert obs.shape == env.observation_space.shape == (12,)
    assert env.observation_space.dtype == np.float32


def test_check_env_simulate(cache):
    env = GearInspectionEnv(**tiny(cache, fidelity="simulate", horizon=5))
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize(("fidelity", "n"), [("bank", 40), ("simulate", 4)])
def test_same_seed_same_episode(cache, fidelity, n):
    kw = tiny(cache, fidelity=fidelity, growth={"initiation_scale_hours": 0.0})
    a = rollout(GearInspectionEnv(**kw), 3, n)
    b = rollout(GearInspectionEnv(**kw), 3, n)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = rollout(GearInspectionEnv(**kw), 4, n)
    assert not np.array_equal(a[0], c[0])  # another seed, another episode


def test_bank_cached_on_disk_and_reloaded(cache):
    env = GearInspectionEnv(**tiny(cache))
    bank = env.bank
    assert bank.path is not None
    assert bank.path.exists()
    measurement._BANKS.clear()
    env2 = GearInspectionEnv(**tiny(cache))
    assert env2.bank is not bank
    np.testing.assert_array_equal(env2.bank.values, bank.values)
    # healthy rows are normalised to mean 1 (exactly, by construction)
    np.testing.assert_allclose(bank.values[:, 0].mean(axis=1), 1.0, rtol=1e-12)


def test_bank_features_respond_to_the_crack(cache):
    """The residual RMS ratio at the critical depth (1.8 mm) is above its healthy spread (1.5σ: since
    SIMULATOR_VERSION 3 the FEM-checked stiffness drops less with the crack than before)."""
    bank = GearInspectionEnv(**tiny(cache)).bank
    i = bank.feature_names.index("residual_rms")
    healthy, broken = bank.values[0, 0, :, i], bank.values[0, -1, :, i]
    assert broken.mean() > healthy.mean() + 1.5 * max(healthy.std(), 1e-3)


def test_episode_accounting_and_failure(cache):
    env = GearInspectionEnv(**tiny(cache, growth={"initiation_scale_hours": 0.0, "initial_depth_median": 150e-6},
                                   horizon=400))
    env.reset(seed=1)
    total, failures = 0.0, 0
    for _ in range(400):
        _, r, _, trunc, info = env.step(0)
        total -= r
        failures += info["failed"]
        if info["failed"]:
            assert info["cost"] >= env.cost_failure
            assert info["depth"] == 0.0  # the broken pinion was replaced
        if trunc:
            break
    assert trunc
    assert failures >= 1
    assert math.isclose(total, info["total_cost"], rel_tol=1e-12)
    assert info["total_downtime_hours"] == pytest.approx(failures * env.failure_hours)


def test_inspection_reveals_large_cracks(cache):
    env = GearInspectionEnv(**tiny(cache, growth={"initiation_scale_hours": 0.0}, step_hours=0.05))
    assert env.pod(0.0) == 0.0
    assert env.pod(env.pod_a50) == pytest.approx(0.5)
    assert env.pod(1.5e-3) > 0.99
    assert env.pod(0.1e-3) < 0.05
    env.reset(seed=2)
    env._crack.depth = 1.5e-3
    obs, r, *_, info = env.step(1)
    assert info["inspection"] == 1.0
    assert obs[10] == 1.0
    assert obs[11] == pytest.approx(1.5e-3, rel=1e-6)
    assert not info["failed"]
    assert info["operating_hours"] == 0.0
    assert info["depth"] == 1.5e-3  # the machine stood still
    assert -r == pytest.approx(env.cost_inspection + env.cost_downtime_per_hour * env.inspection_hours)


def test_replacement_resets_the_crack(cache):
    env = GearInspectionEnv(**tiny(cache, growth={"initiation_scale_hours": 0.0}, step_hours=0.05))
    env.reset(seed=5)
    env._crack.depth = 1.0e-3
    obs, r, *_, info = env.step(2)
    assert info["depth"] < 0.5e-3
    assert obs[8] == pytest.approx(env.step_hours)
    assert -r == pytest.approx(env.cost_replacement + env.cost_downtime_per_hour * env.replacement_hours)


@pytest.mark.parametrize(("kw", "field"), [
    ({"cost_failure": -1.0}, "cost_failure"),
    ({"cost_inspection": -0.1}, "cost_inspection"),
    ({"replacement_hours": -2.0}, "replacement_hours"),
    ({"growth": {"critical_depth": 3.0e-3}}, "critical_depth"),
    ({"scenario": "zigzag"}, "scenario"),
    ({"fidelity": "fast"}, "fidelity"),
    ({"speeds_rpm": (2345.0,)}, "speeds_rpm"),
    ({"features": ("residual_na4",)}, "features"),
    ({"horizon": 0}, "horizon"),
    ({"op_change_prob": 1.5}, "op_change_prob"),
    ({"pod_a50": 0.0}, "pod_a50"),
    ({"peak_factor": 0.5}, "peak_factor"),
    ({"peak_fraction": 1.0}, "peak_fraction"),
    ({"growth": {"threshold_sif_range": -1.0}}, "threshold_sif_range"),
    ({"growth": {"fatigue_limit_range": 0.0}}, "fatigue_limit_range"),
])
def test_bad_configuration_names_the_field(cache, kw, field):
    with pytest.raises(ValueError, match=field):
        GearInspectionEnv(**tiny(cache, **kw))


def test_critical_depth_message_gives_the_limit():
    system = gearbench.presets.get("A")
    with pytest.raises(ValueError, match=r"critical_depth = 0.003 is outside the allowed range \(.*, 0.00287"):
        CrackGrowth.for_system(system, critical_depth=3.0e-3)


def test_bad_action_is_rejected(cache):
    env = GearInspectionEnv(**tiny(cache))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(3)


# ------------------------------------------------------------------------------------ crack growth
def test_root_stress_lewis():
    """Lewis: σ = Kf·Ft/(b·m·Y), Ft = 30 N m / 30 mm = 1000 N, Y(25) = 0.3415 → 109.8 MPa (Kf 1.5)."""
    s = root_stress(gearbench.presets.get("A"), 30.0)
    assert s == pytest.approx(1.5 * 1000.0 / (0.02 * 0.002 * 0.3415) / 1e6, rel=1e-3)


def test_geometry_factor_limits_of_the_edge_crack_in_bending():
    """Tada's closed form against two independent elasticity results (Tada, Paris & Irwin, Handbook p. 2.13):
    α → 0, the edge crack in a half plane, F = 1.1215 (Koiter); α → 1, the deep crack in bending,
    K = 3.975·M/c^{3/2} per unit thickness with ligament c = b − a, i.e. F = 3.975/(6·√π)·(1 − α)^{−3/2}/√α
    since σ = 6M/b².  Tolerance 0.5 %, the accuracy the handbook quotes for the closed form (achieved
    0.04 % at α = 1e-6 and 0.08 % at α = 0.999)."""
    assert geometry_factor(1e-6) == pytest.approx(1.1215, rel=5e-3)
    for alpha in (0.995, 0.999):
        deep = 3.975 / (6.0 * math.sqrt(math.pi)) * (1 - alpha) ** -1.5 / math.sqrt(alpha)
        assert geometry_factor(alpha) == pytest.approx(deep, rel=5e-3)


def test_geometry_factor_against_the_boundary_collocation_fit():
    """Brown & Srawley's polynomial, an independent fit of boundary-collocation results quoted "0.2 % for
    α ≤ 0.6", 1.122 − 1.40α + 7.33α² − 13.08α³ + 14.0α⁴, lies within 2.5 % of Tada's form on [0, 0.5]
    (the two published fits themselves differ: 1.4945 vs 1.4752 at α = 0.5, −1.3 %, and −2.2 % at 0.3:
    the tolerance covers that documented spread, not our error)."""
    a = np.linspace(0.0, 0.5, 51)
    poly = 1.122 - 1.40 * a + 7.33 * a ** 2 - 13.08 * a ** 3 + 14.0 * a ** 4
    np.testing.assert_allclose(geometry_factor(a), poly, rtol=2.5e-2)
    assert geometry_factor(0.5) == pytest.approx(1.4752, abs=1e-4)  # the hand value of the closed form


@pytest.mark.parametrize("alpha", [-0.1, 1.0, float("nan")])
def test_geometry_factor_refuses_outside_its_range(alpha):
    with pytest.raises(ValueError, match="alpha"):
        geometry_factor(alpha)


def test_intrinsic_crack_length_el_haddad():
    """a_EH = (1/π)(ΔK_th/(1.122·Δσ_e))², and the threshold stress of a vanishing crack is the endurance
    limit, of a long crack ΔK_th/(F·sqrt(πa)) (the Kitagawa–Takahashi diagram's two asymptotes)."""
    g = CrackGrowth.for_system(gearbench.presets.get("A"), threshold_sif_range=6.0, fatigue_limit_range=1000.0)
    assert g.intrinsic_crack_length == pytest.approx((6.0 / (1.122 * 1000.0)) ** 2 / math.pi, rel=1e-9)
    # at a → 0 the threshold stress is Δσ_e
    assert 6.0 / g.effective_k_per_stress(1e-12) == pytest.approx(1000.0, rel=1e-4)
    # for a ≫ a_EH the long-crack threshold (a = 1 mm: a_EH/a = 0.9 %, so within 0.5 %)
    a = 1e-3
    assert 6.0 / g.effective_k_per_stress(a) == pytest.approx(6.0 / g.k_per_stress(a), rel=5e-3)


def test_arrest_depth_is_where_the_threshold_is_reached():
    g = CrackGrowth.for_system(gearbench.presets.get("A"))
    for stress in (110.0, 220.0, 366.0):
        a_th = g.arrest_depth(stress)
        assert 0.0 < a_th < g.critical_depth
        assert g.effective_k_per_stress(a_th) * stress == pytest.approx(g.threshold_sif_range, rel=1e-9)
        assert g.rate_per_c(0.99 * a_th, stress) == 0.0
        assert g.rate_per_c(1.01 * a_th, stress) > 0.0
    assert g.arrest_depth(5.0) == math.inf  # nothing grows
    assert g.arrest_depth(1200.0) == 0.0  # above the endurance limit every depth grows
    # ΔK_eff grows monotonically with depth (the bisection relies on it)
    k = g.effective_k_per_stress(np.geomspace(1e-9, 0.999 * g.depth_limit, 2000))
    assert np.all(np.diff(k) > 0)


def _ode_depths(model, mat, schedule):
    """SciPy solve_ivp (rtol 1e-10) of da/dN = C·[ΔK_eff^m − ΔK_th^m]₊ over a piecewise-constant stress
    schedule [(stress MPa, cycles), ...]: the depth at the end of each piece."""
    a, out = mat.initial_depth, []
    for stress, cycles in schedule:
        def rhs(_, y, s=stress):
            return [mat.paris_c * float(model.rate_per_c(min(y[0], model.critical_depth), s))]
        a = solve_ivp(rhs, (0.0, cycles), [a], rtol=1e-10, atol=1e-16).y[0, -1]
        out.append(a)
    return np.array(out)


@pytest.mark.parametrize(("threshold", "schedule"), [
    (6.0, [(330.0, 0.2), (150.0, 1.0), (110.0, 0.5), (60.0, 2.0)] * 3),
    (0.0, [(330.0, 0.01), (110.0, 0.5), (150.0, 0.5), (60.0, 2.0)] * 6),
])
def test_growth_matches_ode_oracle(threshold, schedule):
    """Tabulated growth vs SciPy solve_ivp of the rate law, with the stress switching between steps
    (peak / nominal / a stress at which the crack is arrested).  Tolerance 2e-3 relative on the depth:
    the trapezoid table (1000 points) is the only approximation (achieved 2.5e-4 with and 3e-5 without the
    threshold)."""
    model = CrackGrowth.for_system(gearbench.presets.get("A"), initiation_scale_hours=0.0,
                                   threshold_sif_range=threshold)
    mat = EpisodeMaterial(paris_c=6e-12, initial_depth=120e-6, initiation_hours=0.0)
    cph = 144_000.0
    schedule = [(stress, hours * cph) for stress, hours in schedule]  # (MPa, cycles)
    state = CrackState(model, mat)
    depths = []
    for stress, cycles in schedule:
        failed, _ = state.advance(cycles / cph, cph, stress)
        assert not failed
        depths.append(state.depth)
    oracle = _ode_depths(model, mat, schedule)
    np.testing.assert_allclose(depths, oracle, rtol=2e-3)
    assert depths[-1] > 4 * mat.initial_depth  # it did grow (to 0.5–0.7 mm)


def test_cycles_to_failure_matches_quadrature():
    """Cycles from a_i to failure vs SciPy quad of ∫ da / (C·[ΔK_eff^m − ΔK_th^m]) (rtol 1e-3; achieved 9e-5)."""
    model = CrackGrowth.for_system(gearbench.presets.get("A"))
    for a0, sigma in ((100e-6, 366.0), (300e-6, 220.0), (1.0e-3, 110.0)):
        mat = EpisodeMaterial(5e-12, a0, 0.0)
        n_quad, _ = quad(lambda a, s=sigma, c=mat.paris_c: 1.0 / (c * model.rate_per_c(a, s)),
                         a0, model.failure_depth(sigma), limit=400)
        assert model.cycles_to_failure(mat, sigma) == pytest.approx(n_quad, rel=1e-3)
    # a flaw below its arrest depth never fails
    assert model.cycles_to_failure(EpisodeMaterial(5e-12, 50e-6, 0.0), 110.0) == math.inf


def test_threshold_lengthens_life_near_threshold_and_arrests_below():
    """Without threshold (ΔK_th = 0) life is plain Paris; with it life is longer, infinite below threshold."""
    system = gearbench.presets.get("A")
    with_t = CrackGrowth.for_system(system)
    without = CrackGrowth.for_system(system, threshold_sif_range=0.0)
    mat = EpisodeMaterial(5e-12, 100e-6, 0.0)
    for sigma in (366.0, 440.0):
        assert with_t.cycles_to_failure(mat, sigma) > without.cycles_to_failure(mat, sigma)
    assert with_t.cycles_to_failure(mat, 110.0) == math.inf
    assert math.isfinite(without.cycles_to_failure(mat, 110.0))


def test_fracture_toughness_limits_the_failure_depth():
    model = CrackGrowth.for_system(gearbench.presets.get("A"), fracture_toughness=10.0)
    a = model.failure_depth(150.0)
    assert a < model.critical_depth
    assert model.k_per_stress(a) * 150.0 == pytest.approx(10.0, rel=1e-3)
    # at a low stress the critical depth governs
    assert model.failure_depth(20.0) == model.critical_depth


def test_initiation_delays_the_crack():
    model = CrackGrowth.for_system(gearbench.presets.get("A"))
    mat = EpisodeMaterial(5e-12, 150e-6, initiation_hours=10.0)
    st = CrackState(model, mat)
    st.advance(9.5, 144_000.0, 366.0)
    assert st.depth == 0.0
    st.advance(0.55, 144_000.0, 366.0)
    assert st.depth > 150e-6


def test_peak_cycles_grow_a_crack_the_nominal_load_arrests(cache):
    """At 20–40 N m a 50–100 µm flaw is arrested; the load peaks (3 × the torque on 1 % of the cycles)
    make it grow; without peaks it stays."""
    kw = tiny(cache, growth={"initiation_scale_hours": 0.0, "initial_depth_median": 120e-6,
                             "initial_depth_log_std": 0.0}, horizon=400)
    grown = GearInspectionEnv(**kw)
    flat = GearInspectionEnv(**{**kw, "peak_fraction": 0.0})
    for env in (grown, flat):
        env.reset(seed=0)
        for _ in range(30):
            env.step(0)
    assert flat._crack.depth == pytest.approx(120e-6)
    assert grown._crack.depth > 130e-6


def test_fidelities_agree(cache):
    """Simulate-fidelity features at a bank grid depth match the bank's noise distribution there:
    mean over 6 draws within 4 standard errors (bank spread) + 2 % (different healthy references)."""
    kw = tiny(cache, growth={"initiation_scale_hours": 0.0}, n_reference=4)
    bank_env = GearInspectionEnv(**kw)
    sim = GearInspectionEnv(**{**kw, "fidelity": "simulate"})
    sim.reset(seed=0)
    for d in (2, 4):
        depth = float(bank_env.bank.depths[d])
        f = np.array([sim._simulate_features(depth) for _ in range(6)])
        b = bank_env.bank.values[0, d]
        tol = 4 * b.std(axis=0) / np.sqrt(6) + 0.02 * b.mean(axis=0)
        np.testing.assert_array_less(np.abs(f.mean(axis=0) - b.mean(axis=0)), tol)
