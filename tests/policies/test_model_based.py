from dataclasses import replace

import numpy as np
import pytest

from swarm_isac.config import SystemConfig, db_to_linear
from swarm_isac.env import IsacCore
from swarm_isac.env.core import Observation
from swarm_isac.isac import Fading, evaluate_links, link_gains
from swarm_isac.policies import ApproachPolicy, HoverPolicy, Policy, UnknownPolicyError, make_policy
from swarm_isac.policies.model_based import (
    beam_directions,
    line_of_sight,
    model_beams,
    position_spread,
)


@pytest.mark.parametrize("n_uavs", [1, 2, 4])
@pytest.mark.parametrize("kind", ["mrt", "zf"])
def test_hover_power_control_meets_the_target_sinr_exactly_on_los(kind, n_uavs):
    cfg = SystemConfig(n_uavs=n_uavs, fading=False)
    core = IsacCore(cfg, batch=2, seed=0)
    obs = core.reset(0)
    policy = HoverPolicy(cfg, kind, margin_db=2.0)
    act = policy.act(obs)
    np.testing.assert_allclose(act.waypoints, obs.uav_positions)  # hover
    np.testing.assert_allclose(np.linalg.norm(act.beams, axis=(1, 2)) ** 2, cfg.power_w)
    # evaluated where the policy believes the target is (its predicted state), on LoS
    rep = evaluate_links(
        cfg,
        obs.uav_positions,
        obs.target_estimate[..., :3],
        act.beams,
        Fading.draw(None, 2, n_uavs, 1),
    )
    np.testing.assert_allclose(rep.sinr_comm, db_to_linear(cfg.gamma_min_db + 2.0), rtol=1e-6)


def test_hover_flies_back_to_the_stations_of_the_first_slot():
    """A UAV moved off its station (wind, a gust, the safety filter) is sent back to it, not
    held where it was moved to; a new episode (slot 1) takes new stations."""
    cfg = SystemConfig(n_uavs=2)
    policy = make_policy("hover-zf", cfg)
    obs = IsacCore(cfg, batch=2, seed=0).reset(0)
    stations = obs.uav_positions.copy()
    np.testing.assert_array_equal(policy.act(obs).waypoints, stations)
    pushed = replace(obs, uav_positions=stations + [0.3, 0.0, 0.0], slot=2)
    np.testing.assert_array_equal(policy.act(pushed).waypoints, stations)
    moved = replace(obs, uav_positions=stations + [0.0, 5.0, 0.0], slot=1)
    np.testing.assert_array_equal(policy.act(moved).waypoints, moved.uav_positions)


def test_zero_forcing_beams_null_the_target_and_the_other_uavs():
    cfg = SystemConfig(n_uavs=3)
    uav = cfg.uav_positions0[None]
    ch = link_gains(cfg, uav, np.array([[[60.0, 0, 60]]]), Fading.draw(None, 1, 3, 1))
    d = beam_directions(ch.steering, "zf", 3)
    gains = np.abs(np.einsum("bkm,bmj->bkj", ch.steering.conj(), d))[0]  # [point, beam]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    for n in range(3):
        others = [k for k in range(4) if k != n]
        assert np.all(gains[others, n] < 1e-9)
        assert gains[n, n] > 1.0


def _spread_geometry():
    """Four UAVs close in angle (where plain ZF nulls are steep) and a target."""
    cfg = SystemConfig(n_uavs=4, beam_position_error_m=1.0, fading=False)
    uav = np.array([[[60.0, 30, 70], [60, 15, 70], [60, 0, 70], [60, -15, 70]]])
    return cfg, uav, np.array([[[180.0, 90, 70]]])


def test_widened_nulls_keep_every_null_and_flatten_it_over_the_position_error():
    cfg, uav, target = _spread_geometry()
    ch = link_gains(cfg, uav, target, line_of_sight(cfg, 1))
    spread = position_spread(cfg, uav, ch.steering[:, :4])
    plain = beam_directions(ch.steering, "zf", 4)
    widened = beam_directions(ch.steering, "zf", 4, 1e3 * spread)
    np.testing.assert_allclose(beam_directions(ch.steering, "zf", 4, 0 * spread), plain, atol=1e-12)
    for d in (plain, widened):
        gains = np.abs(np.einsum("bkm,bmj->bkj", ch.steering.conj(), d))[0]
        for n in range(4):
            assert np.all(gains[[k for k in range(5) if k != n], n] < 1e-8)  # still nulls

    # the first-order leakage of each beam at the other UAVs over their error shrinks
    def leakage(d):
        slope = np.abs(np.einsum("bnmi,bmj->bnij", spread.conj(), d[..., :4])) ** 2
        return slope.sum(axis=-2)[0][~np.eye(4, dtype=bool)].sum()

    assert leakage(widened) < 0.05 * leakage(plain)


def test_widened_beams_hold_the_sinr_where_the_uavs_are_off_their_predicted_positions():
    """Under a 1 m RMS position error the widened beams keep the SINR nearer its target."""
    cfg, uav, target = _spread_geometry()
    plain_cfg = cfg.model_copy(update={"beam_position_error_m": 0.0})
    rng = np.random.default_rng(0)
    flown = uav + rng.normal(0.0, 1.0 / np.sqrt(3), (2000, 4, 3))
    lows = {}
    for name, c in (("plain", plain_cfg), ("widened", cfg)):
        beams, feasible = model_beams(c, uav, target, "zf", db_to_linear(15.0))
        assert feasible.all()
        sinr = evaluate_links(
            cfg, flown, np.repeat(target, 2000, 0), np.repeat(beams, 2000, 0),
            line_of_sight(cfg, 2000),
        ).sinr_comm  # fmt: skip
        lows[name] = np.percentile(10 * np.log10(sinr), 1)
    assert lows["widened"] > lows["plain"] + 1.0, lows


def test_zero_forcing_improves_bs_sensing_over_mrt():
    cfg = SystemConfig(fading=False, slots=10)
    means = {}
    for name in ("hover-mrt", "hover-zf"):
        core = IsacCore(cfg, batch=1, seed=0)
        obs = core.reset(0)
        act = make_policy(name, cfg).act(obs)
        means[name] = core.step(act.waypoints, act.beams).links.sinr_bs_sensing[0]
    assert means["hover-zf"] >= means["hover-mrt"]


def test_random_waypoints_stay_in_the_speed_ball(cfg):
    core = IsacCore(cfg, batch=50, seed=0)
    obs = core.reset(0)
    act = make_policy("random", cfg, 7).act(obs)
    steps = np.linalg.norm(act.waypoints - obs.uav_positions, axis=-1)
    assert steps.max() <= cfg.max_step_m and steps.mean() > 0.5 * cfg.max_step_m
    assert act.beams.shape == (50, 64, 3)


def test_registry(cfg):
    for name in ("hover-mrt", "hover-zf", "approach-zf", "mpc-zf", "search-zf", "mpc-search-zf",
                 "random"):  # fmt: skip
        assert isinstance(make_policy(name, cfg, 0), Policy)
    with pytest.raises(
        UnknownPolicyError,
        match="known: approach-zf, ga, hover-mrt, hover-zf, mpc-search-zf, mpc-zf, random, "
        "search-zf$",
    ):
        make_policy("nope", cfg)


def test_zero_forcing_with_a_large_swarm_does_not_raise():
    """32 UAVs in a line make the power-control system singular; the policy falls back to an
    even power split instead of raising."""
    cfg = SystemConfig(n_uavs=32)
    obs = IsacCore(cfg, batch=1, seed=0).reset(0)
    act = make_policy("hover-zf", cfg).act(obs)
    assert np.all(np.isfinite(act.beams))


@pytest.mark.parametrize("n_uavs", [2, 4])
def test_approach_keeps_separation_floor_and_speed_and_closes_in(n_uavs):
    """Over whole far-target episodes: every step within Delta u_max, every pair at least
    Delta d_min apart, every UAV above the floor, and the UAVs end nearer the target."""
    cfg = SystemConfig(n_uavs=n_uavs, target_start_position_m=(200.0, 0.0, 80.0), slots=60)
    core = IsacCore(cfg, batch=3, seed=1)
    obs = core.observation()
    policy = ApproachPolicy(cfg)
    start_gap = np.linalg.norm(obs.uav_positions - core.truth[:, None, 0, :3], axis=-1)
    for _ in range(cfg.slots):
        act = policy.act(obs)
        step = np.linalg.norm(act.waypoints - obs.uav_positions, axis=-1)
        assert step.max() <= cfg.max_step_m + 1e-9
        gaps = np.linalg.norm(act.waypoints[:, :, None] - act.waypoints[:, None], axis=-1)
        assert gaps[:, ~np.eye(n_uavs, dtype=bool)].min() >= cfg.min_separation_m - 1e-9
        assert act.waypoints[..., 2].min() >= cfg.altitude_floor_m - 1e-9
        res = core.step(act.waypoints, act.beams)
        obs = core.observation()
    end_gap = np.linalg.norm(res.uav_positions - res.truth[:, None, 0, :3], axis=-1)
    assert end_gap.mean() < 0.75 * start_gap.mean()  # hovering: about 1


def test_approach_hovers_or_backs_off_where_the_constraint_cannot_be_met():
    """At a gamma_min that no beam can meet, approach-zf never closes in: it backs off toward
    the start layout (here: stays on it) instead of approaching."""
    cfg = SystemConfig(target_start_position_m=(200.0, 0.0, 80.0), gamma_min_db=60.0)
    obs = IsacCore(cfg, batch=2, seed=0).observation()
    moved = obs.uav_positions + np.array([10.0, 0.0, 0.0])  # 10 m off the start layout
    obs = Observation(obs.comm_sinr, moved, obs.rho, obs.target_estimate, obs.slot, obs.target_rho)
    act = ApproachPolicy(cfg).act(obs)
    np.testing.assert_allclose(
        act.waypoints, moved - np.array([cfg.max_step_m, 0.0, 0.0]), atol=1e-9
    )


def test_approach_beats_hovering_on_the_far_target():
    cfg = SystemConfig(target_start_position_m=(200.0, 0.0, 80.0), slots=40)
    traces = {}
    for name in ("hover-zf", "approach-zf"):
        core = IsacCore(cfg, batch=2, seed=0)
        obs, policy, total = core.observation(), make_policy(name, cfg), 0.0
        for _ in range(cfg.slots):
            act = policy.act(obs)
            total += core.step(act.waypoints, act.beams).pcrb_trace.mean()
            obs = core.observation()
        traces[name] = total / cfg.slots
    assert traces["approach-zf"] < 0.8 * traces["hover-zf"]
