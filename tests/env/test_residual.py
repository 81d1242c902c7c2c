"""The residual decoder (res-happo): a zero action is the reference policy, beams steer and
re-split as specified, power stays P, and every geometry feature reaches the actor."""

import numpy as np
import pytest
import torch

from swarm_isac.config import SystemConfig, build_config, build_training_config
from swarm_isac.env import IsacCore
from swarm_isac.env.core import safety_limits
from swarm_isac.env.decoders import reweight_powers, steer_beams
from swarm_isac.env.features import observation_dim, observation_vector
from swarm_isac.env.vector import decode_actions
from swarm_isac.isac import steering_vector
from swarm_isac.policies import make_policy
from swarm_isac.policies.actor import Actor
from swarm_isac.policies.learned import action_decoder

FAR = (200.0, 0.0, 80.0)


@pytest.mark.parametrize("reference", ["approach-zf", "hover-zf"])
@pytest.mark.parametrize("n_uavs", [2, 4])
def test_zero_action_is_the_reference_policy_exactly(reference, n_uavs):
    """Over a whole far-target episode (the approach moves, hovers and clips), decoding zero
    actions gives the reference's waypoints and beams, to rounding (the safety filter that
    the decoder applies again moves a waypoint it already passed by at most an ulp)."""
    cfg = SystemConfig(n_uavs=n_uavs, target_start_position_m=FAR, slots=40)
    decoder = action_decoder(cfg, build_training_config("res-happo", [f"reference={reference}"]))
    core = IsacCore(cfg, batch=3, seed=0)
    obs, policy, limits = core.observation(), make_policy(reference, cfg), safety_limits(cfg)
    zeros = [np.zeros((3, 3))] * n_uavs + [np.zeros((3, decoder.action_dim))]
    moved = 0.0
    for _ in range(cfg.slots):
        ref = policy.act(obs)
        waypoints, beams = decode_actions(obs, zeros, limits, decoder)
        np.testing.assert_allclose(waypoints, ref.waypoints, rtol=0, atol=1e-9)
        np.testing.assert_allclose(beams, ref.beams, rtol=1e-12, atol=1e-15)
        moved += np.abs(ref.waypoints - obs.uav_positions).sum()
        core.step(ref.waypoints, ref.beams)
        obs = core.observation()
    assert (moved > 0) == (reference == "approach-zf")


@pytest.mark.parametrize("reference", ["search-zf", "mpc-search-zf"])
def test_zero_action_is_the_search_reference_exactly(reference):
    """On intruders (gm-phd: slots empty and tracked, the raster's beams), decoding zero
    actions gives the search reference's waypoints and beams, to rounding."""
    cfg = build_config({"scenario": "intruders", "objective": "gospa", "slots": 12})
    decoder = action_decoder(cfg, build_training_config("res-happo", [f"reference={reference}"]))
    core = IsacCore(cfg, batch=2, seed=3)
    obs, policy, limits = core.observation(), make_policy(reference, cfg), safety_limits(cfg)
    zeros = [np.zeros((2, 3))] * cfg.n_uavs + [np.zeros((2, decoder.action_dim))]
    for _ in range(cfg.slots):
        ref = policy.act(obs)
        waypoints, beams = decode_actions(obs, zeros, limits, decoder)
        np.testing.assert_allclose(waypoints, ref.waypoints, rtol=0, atol=1e-9)
        np.testing.assert_allclose(beams, ref.beams, rtol=1e-12, atol=1e-15)
        core.step(ref.waypoints, ref.beams)
        obs = core.observation()


def test_steering_moves_a_beam_to_the_offset_direction():
    """A maximum-ratio beam toward (psi, phi), steered by (d psi, d phi), is the maximum-ratio
    beam toward (psi + d psi, phi + d phi)."""
    mx, my = 8, 8
    point = np.array([[[30.0, 10.0, 70.0]]])
    a = steering_vector(point, np.zeros(3), mx, my)  # (1, 1, M)
    d = np.linalg.norm(point)
    psi, phi = point[0, 0, 0] / d, point[0, 0, 1] / d
    offsets = np.array([[[0.05, -0.03]]])
    steered = steer_beams(np.swapaxes(a, -1, -2), offsets, mx, my)
    ax = np.exp(1j * np.pi * np.arange(mx) * (psi + 0.05))
    ay = np.exp(1j * np.pi * np.arange(my) * (phi - 0.03))
    np.testing.assert_allclose(steered[0, :, 0], np.kron(ax, ay), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(steered), np.linalg.norm(a))


def test_power_split_follows_the_log_weights_and_keeps_the_total():
    rng = np.random.default_rng(0)
    beams = rng.standard_normal((4, 64, 3)) + 1j * rng.standard_normal((4, 64, 3))
    weights = rng.standard_normal((4, 3)) * 3
    out = reweight_powers(beams, weights, 5.0)
    p_in = (np.abs(beams) ** 2).sum(1)
    p_out = (np.abs(out) ** 2).sum(1)
    np.testing.assert_allclose(p_out.sum(-1), 5.0)
    np.testing.assert_allclose(
        p_out / p_out[:, :1], p_in * np.exp(weights) / (p_in[:, :1] * np.exp(weights[:, :1]))
    )
    # directions untouched
    np.testing.assert_allclose(
        out / np.linalg.norm(out, axis=1, keepdims=True),
        beams / np.linalg.norm(beams, axis=1, keepdims=True),
    )


def test_residual_actions_change_waypoints_and_beams_within_the_limits():
    cfg = SystemConfig(target_start_position_m=FAR)
    decoder = action_decoder(cfg, build_training_config("res-happo"))
    obs = IsacCore(cfg, batch=5, seed=0).observation()
    rng = np.random.default_rng(1)
    actions = [rng.standard_normal((5, 3)) * 3 for _ in range(2)]
    actions.append(rng.standard_normal((5, decoder.action_dim)))
    waypoints, beams = decode_actions(obs, actions, safety_limits(cfg), decoder)
    ref = make_policy("approach-zf", cfg).act(obs)
    assert waypoints.shape == (5, 2, 3) and beams.shape == (5, 64, 3)
    assert decoder.action_dim == 9
    assert np.linalg.norm(waypoints - obs.uav_positions, axis=-1).max() <= cfg.max_step_m + 1e-9
    assert np.abs(waypoints - ref.waypoints).min() > 0
    np.testing.assert_allclose(np.linalg.norm(beams, axis=(1, 2)) ** 2, cfg.power_w)
    assert not np.allclose(beams, ref.beams)
    with pytest.raises(ValueError, match="expected 9 values"):
        decode_actions(obs, [*actions[:2], actions[2][:, :4]], safety_limits(cfg), decoder)


def test_every_geometry_feature_reaches_the_actor():
    """The gradient of the actor's mean w.r.t. each observation entry is non-zero, and the
    geometry observation is the paper's plus direction cosines and UAV-target offsets."""
    cfg = SystemConfig(target_start_position_m=FAR)
    obs = IsacCore(cfg, batch=2, seed=0).observation()
    paper = observation_vector(obs, np.zeros(3))
    geo = observation_vector(obs, np.zeros(3), "geometry")
    assert geo.shape == (2, observation_dim(2, "geometry")) == (2, paper.shape[1] + 12)
    np.testing.assert_array_equal(geo[:, : paper.shape[1]], paper)
    target = obs.target_estimate[0, 0, :3]
    np.testing.assert_allclose(geo[0, 17], target[0] / np.linalg.norm(target), rtol=1e-6)
    x = torch.as_tensor(geo).requires_grad_()
    torch.manual_seed(0)
    actor = Actor(geo.shape[1], 9, [32, 32], -1.6)
    actor.mean(x).sum().backward()
    assert torch.all(x.grad.abs() > 0)


def test_the_sinr_shield_flies_the_reference_beams_where_a_correction_breaks_the_margin():
    """A BS action that starves the UAV beams breaks gamma_min + 8 dB on line of sight: with
    the shield the environment gets the reference's beams, without it the starved ones; a
    harmless correction passes the shield untouched."""
    cfg = SystemConfig(n_uavs=2, target_start_position_m=FAR, slots=5)
    core = IsacCore(cfg, batch=2, seed=0)
    obs, limits = core.observation(), safety_limits(cfg)
    starve = np.zeros((2, 9))
    starve[0, [2, 5]] = -6.0  # env 0: UAV beams' log-power weights (beam j: entries 3j..3j+2)
    uav = [np.zeros((2, 3))] * 2
    for shield in (None, 8.0):
        hp = ["reference=approach-zf"] + ([] if shield is None else [f"sinr_shield_db={shield}"])
        decoder = action_decoder(cfg, build_training_config("res-happo", hp))
        waypoints, beams = decode_actions(obs, [*uav, starve], limits, decoder)
        reference = make_policy("approach-zf", cfg).beams(obs, waypoints)
        margin = decoder.reference.keeps_margin(obs, waypoints, beams, 8.0)
        if shield is None:
            assert not margin[0] and not np.allclose(beams[0], reference[0])
        else:
            assert margin.all()
            np.testing.assert_allclose(beams[0], reference[0], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(beams[1], reference[1], rtol=1e-9, atol=1e-12)


def test_the_search_observation_adds_the_tracked_slots_and_the_cues():
    """observation=search: the geometry vector, then each slot's tracked flag, the cues'
    positions from the BS in 100 m and their weights; told every target, all tracked and no
    cue."""
    cfg = build_config({"scenario": "intruders", "clutter_rate": 10, "slots": 8})
    core = IsacCore(cfg, batch=2, seed=1)
    policy = make_policy("search-zf", cfg)
    for _ in range(5):
        action = policy.act(core.observation())
        core.step(action.waypoints, action.beams)
    obs = core.observation()
    bs = np.asarray(cfg.bs_position_m)
    geo = observation_vector(obs, bs, "geometry")
    search = observation_vector(obs, bs, "search")
    k = cfg.n_targets
    assert search.shape == (2, observation_dim(4, "search", k)) == (2, geo.shape[1] + 5 * k)
    np.testing.assert_array_equal(search[:, : geo.shape[1]], geo)
    tracked, cues, weights = np.split(search[:, geo.shape[1] :], [k, 4 * k], axis=1)
    np.testing.assert_array_equal(tracked, obs.target_tracked)
    assert (obs.cues.weights > 0).all()  # clutter leaves K of them
    np.testing.assert_allclose(weights, obs.cues.weights, rtol=1e-6)
    np.testing.assert_allclose(cues.reshape(2, k, 3), (obs.cues.states[..., :3] - bs) / 100,
                               rtol=1e-5, atol=1e-6)  # fmt: skip
    told = observation_vector(IsacCore(SystemConfig(), batch=2, seed=0).observation(), bs,
                              "search")  # fmt: skip
    assert (told[:, -5:-4] == 1).all() and not told[:, -4:].any()  # K = 1: tracked, no cue
