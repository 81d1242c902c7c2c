"""K targets at once (``targets``): the configuration, the physics, the trackers, the objective,
the model-based policies and replay. K = 1 listed as ``targets`` is the single target."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from swarm_isac.config import ConfigError, build_config
from swarm_isac.env import IsacCore
from swarm_isac.env.features import observation_dim, observation_vector
from swarm_isac.experiments.replay import ReplayError, replay
from swarm_isac.experiments.rollout import rollout
from swarm_isac.isac import Fading, evaluate_links, steering_vector
from swarm_isac.policies import load, make_policy
from swarm_isac.policies.model_based import assigned_targets, model_beams

PAPER_TARGET = {
    "start_position_m": [60.0, 0.0, 60.0],
    "start_velocity_mps": [-1.0, 1.0, -1.0],
    "acceleration_mps2": [0.02, -0.02, 0.02],
}
FAR_TARGET = {"start_position_m": [-40.0, 110.0, 80.0], "start_velocity_mps": [1.0, -0.5, 0.0]}
FIELDS = ("pcrb_trace", "sinr_comm", "sinr_bs_sensing", "crb_fused", "truth", "estimate")


def two_targets(**keys):
    return build_config({"targets": [PAPER_TARGET, FAR_TARGET], **keys})


@pytest.mark.parametrize(
    ("policy", "keys"),
    [
        ("approach-zf", {}),
        ("mpc-zf", {"slots": 8}),
        ("random", {"slots": 20}),
        ("hover-zf", {"tracker": "imm", "ekf_iterations": 2, "slots": 30}),
        ("hover-zf", {"initial_estimate_error": True, "pcrb_evaluate_at": "true"}),
    ],
)
def test_one_listed_target_is_the_single_target_bit_for_bit(policy, keys):
    single = build_config(keys)
    listed = build_config({"targets": [PAPER_TARGET], **keys})
    assert listed.n_targets == single.n_targets == 1
    a = rollout(make_policy(policy, single, 3), single, 3, seed=5)
    b = rollout(make_policy(policy, listed, 3), listed, 3, seed=5)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_targets_refuse_a_family_the_single_keys_and_too_many():
    with pytest.raises(ConfigError, match="target_start_position_m: this configuration lists"):
        build_config({"targets": [PAPER_TARGET], "target_start_position_m": [1, 2, 3]})
    with pytest.raises(ConfigError, match="targets: a target_family draws one target"):
        build_config({"scenario": "any-target", "targets": [PAPER_TARGET]})
    with pytest.raises(ConfigError, match="targets: List should have at most 8 items"):
        build_config({"targets": [PAPER_TARGET] * 9})
    with pytest.raises(ConfigError, match=r"targets\.0\.start_position_m: Field required"):
        build_config({"targets": [{"start_velocity_mps": [0, 0, 0]}]})
    cfg = two_targets()
    assert (cfg.n_targets, cfg.n_beams) == (2, 4)
    # a full dump of a K-target configuration builds it again, single-target keys left out
    again = build_config(yaml.safe_load(cfg.to_yaml()))
    assert again == cfg and "target_start_position_m" not in cfg.to_yaml()


def _expected_sinrs(cfg, uav, targets, beams):
    """The SINRs of eqs. BSSensingSINR, UAVSensingSINR and UAVCommSINR with K target beams,
    written out beam by beam on line of sight (an independent reading of the extension)."""
    los, bs = 10.0 / 11.0, np.zeros(3)
    beta = cfg.beta0_sense
    n, k = len(uav), len(targets)
    a_u = steering_vector(uav, bs, 8, 8)
    a_t = steering_vector(targets, bs, 8, 8)
    gain = lambda a, j: abs(np.vdot(a, beams[:, j])) ** 2  # noqa: E731
    noise, interf = cfg.noise_w, cfg.bs_interference_w
    alpha = cfg.rcs_target**2
    s_bs, s_uav = np.zeros(k), np.zeros((k, n))
    for t in range(k):
        d_bt = np.linalg.norm(targets[t])
        g_bs = los * beta / d_bt**4
        echoes = [alpha * g_bs * gain(a_t[t], j) for j in range(n + k)]
        own = echoes[n + t]
        s_bs[t] = own / (sum(echoes) - own + interf + noise)
        for u in range(n):
            g_un = los * beta / (d_bt**2 * np.linalg.norm(uav[u] - targets[t]) ** 2)
            e = [alpha * g_un * gain(a_t[t], j) for j in range(n + k)]
            s_uav[t, u] = e[n + t] / (sum(e) - e[n + t] + cfg.uav_interference_w + noise)
    s_comm = np.zeros(n)
    for u in range(n):
        g_c = los * cfg.beta0_comm / np.linalg.norm(uav[u]) ** 2
        signal = g_c * gain(a_u[u], u)
        leak = sum(g_c * gain(a_u[u], j) for j in range(n) if j != u)
        echo = 0.0
        for t in range(k):
            d_bt = np.linalg.norm(targets[t])
            g_un = los * beta / (d_bt**2 * np.linalg.norm(uav[u] - targets[t]) ** 2)
            echo += alpha * g_un * sum(gain(a_t[t], j) for j in range(n + k))
        for i in range(n):
            if i != u:
                g_e = (
                    los
                    * beta
                    / (np.linalg.norm(uav[i]) ** 2 * np.linalg.norm(uav[i] - uav[u]) ** 2)
                )
                echo += cfg.rcs_uav**2 * g_e * sum(gain(a_u[i], j) for j in range(n + k))
        s_comm[u] = signal / (leak + echo + noise)
    return s_bs, s_uav, s_comm


def test_every_target_beam_counts_as_interference_everywhere(rng):
    cfg = two_targets(n_uavs=3, fading=False)
    uav = cfg.uav_positions0
    targets = cfg.target_state0[:, :3]
    beams = rng.standard_normal((64, 5)) + 1j * rng.standard_normal((64, 5))
    beams *= np.sqrt(cfg.power_w) / np.linalg.norm(beams)
    rep = evaluate_links(cfg, uav[None], targets[None], beams[None], Fading.draw(None, 1, 3, 2))
    s_bs, s_uav, s_comm = _expected_sinrs(cfg, uav, targets, beams)
    np.testing.assert_allclose(rep.sinr_bs_sensing[0], s_bs, rtol=1e-9)
    np.testing.assert_allclose(rep.sinr_uav_sensing[0], s_uav, rtol=1e-9)
    np.testing.assert_allclose(rep.sinr_comm[0], s_comm, rtol=1e-9)
    assert rep.crb_fused.shape == (1, 2, 4)


@pytest.mark.parametrize("seed", [3, [3, 4]])
def test_two_targets_take_every_option_of_the_single_one(seed):
    """Initial estimate errors, truth noise, the true-state PCRB and the IMM, per target,
    under one seed for the batch and one per environment."""
    keys = {"initial_estimate_error": True, "truth_process_noise": True, "slots": 10}
    for extra in ({"pcrb_evaluate_at": "true"}, {"tracker": "imm"}):
        cfg = two_targets(**keys, **extra)
        core = IsacCore(cfg, batch=2, seed=seed)
        start_error = core.estimate - core.truth_path[:, 0]
        assert np.all(np.abs(start_error) > 0)  # every target's start estimate drawn
        assert not np.allclose(start_error[:, 0], start_error[:, 1])
        records = rollout(make_policy("hover-zf", cfg), cfg, 2, seed=seed)
        assert np.all(np.isfinite(records.pcrb_trace)) and records.truth.shape[2] == 2


def test_each_target_has_its_own_tracker_and_rho_is_the_objective():
    cfg = two_targets(slots=40)
    records = rollout(make_policy("approach-zf", cfg, 0), cfg, 4, seed=2)
    assert records.truth.shape == (4, 41, 2, 6)
    err = records.position_error_m()  # (E, T, K)
    assert np.all(err[:, -10:].mean(axis=(0, 1)) < [0.1, 3.0])  # both tracked, the far one worse
    np.testing.assert_allclose(records.pcrb_trace, records.target_pcrb_trace.sum(axis=-1))
    assert np.all(records.target_pcrb_trace[..., 1] > records.target_pcrb_trace[..., 0])
    worst = two_targets(slots=40, objective="max")
    core = IsacCore(worst, batch=2, seed=2)
    obs = core.observation()
    res = core.step(obs.uav_positions, make_policy("hover-zf", worst).act(obs).beams)
    np.testing.assert_array_equal(res.pcrb_trace, res.target_pcrb_trace.max(axis=-1))


def test_the_observation_carries_every_target():
    cfg = two_targets(n_uavs=3)
    obs = IsacCore(cfg, batch=2, seed=0).observation()
    assert obs.target_estimate.shape == (2, 2, 6) and obs.target_rho.shape == (2, 2)
    for kind in ("paper", "geometry"):
        vec = observation_vector(obs, np.zeros(3), kind)
        assert vec.shape == (2, observation_dim(3, kind, n_targets=2))
    assert observation_dim(3, "paper", 2) == 12 + 1 + 12 + 2
    assert observation_dim(3, "geometry", 2) == 27 + 2 * 5 + 3 * 3 * 2


def test_model_beams_for_two_targets_meet_the_margin_and_split_the_rest():
    cfg = two_targets(n_uavs=4, fading=False)
    uav, targets = cfg.uav_positions0[None], cfg.target_state0[None, :, :3]
    sinr_target = 10 ** ((cfg.gamma_min_db + 10.0) / 10)
    beams, feasible = model_beams(cfg, uav, targets, "zf", sinr_target)
    assert feasible[0]
    rep = evaluate_links(cfg, uav, targets, beams, Fading.draw(None, 1, 4, 2))
    np.testing.assert_allclose(rep.sinr_comm[0], sinr_target, rtol=1e-6)
    powers = np.sum(np.abs(beams[0]) ** 2, axis=0)
    assert powers.sum() == pytest.approx(cfg.power_w)
    assert powers[4] == pytest.approx(powers[5])  # the target beams share what is left
    a_t = steering_vector(targets[0], np.zeros(3), 8, 8)
    assert np.all(np.abs(a_t.conj() @ beams[0, :, :4]) < 1e-9)  # UAV beams null both targets
    np.testing.assert_array_equal(assigned_targets(4, 2), [0, 1, 0, 1])


def test_approach_heads_each_uav_for_its_own_target():
    cfg = two_targets(n_uavs=4)
    policy = make_policy("approach-zf", cfg)
    uav, targets = cfg.uav_positions0[None], cfg.target_state0[None, :, :3]
    points = policy.standoff_points(uav, targets)[0]
    for n, k in enumerate(assigned_targets(4, 2)):
        assert np.linalg.norm(points[n] - targets[0, k]) == pytest.approx(policy.standoff_m)
        direction = (uav[0, n] - targets[0, k]) / np.linalg.norm(uav[0, n] - targets[0, k])
        np.testing.assert_allclose(points[n], targets[0, k] + policy.standoff_m * direction)


def _replay_input(cfg_keys, m_beams, slots=3):
    rng = np.random.default_rng(0)
    uav = [[30.0, 10.0, 70.0], [30.0, -10.0, 70.0]]
    beams = rng.standard_normal((64, m_beams))
    return {
        "config": cfg_keys,
        "slots": [{"uav_positions": uav, "beams": {"re": beams.tolist(), "im": beams.tolist()}}]
        * slots,
    }


def test_replay_takes_k_targets_and_keeps_the_single_target_format():
    single = replay(_replay_input({}, 3))
    listed = replay(_replay_input({"targets": [PAPER_TARGET]}, 3))
    assert single == listed and "targets" not in single["slots"][0]
    two = replay(_replay_input({"targets": [PAPER_TARGET, FAR_TARGET]}, 4))
    slot = two["slots"][0]
    assert len(slot["targets"]) == 2 and "sinr_bs_sensing" not in slot
    assert slot["pcrb_trace"] == pytest.approx(sum(t["pcrb_trace"] for t in slot["targets"]))
    with pytest.raises(ReplayError, match=r"slots\[0\]\.beams\.re \(M x \(N\+K\)\)"):
        replay(_replay_input({"targets": [PAPER_TARGET, FAR_TARGET]}, 3))


def test_a_k1_policy_refuses_a_k2_system():
    cfg = two_targets()
    with pytest.raises(ValueError, match=r"trained for \(n_uavs, targets, mx, my\) = \(2, 1"):
        load("c-happo-n2", cfg)


def test_the_shipped_two_target_policy_flies_its_own_geometry_only():
    from swarm_isac.policies import FALLBACK_POLICY, default_policy

    own = build_config({"scenario": "two-targets", "n_uavs": 4})
    assert default_policy(own) == "res-happo-k2-n4"
    moved = build_config(
        {"n_uavs": 4, "targets": [PAPER_TARGET, {"start_position_m": [0, 90, 70]}]}
    )
    assert default_policy(moved) == FALLBACK_POLICY  # another geometry of two targets
    assert default_policy(build_config({"n_uavs": 4})) != "res-happo-k2-n4"  # one target
    policy = load("res-happo-k2-n4", own)
    obs = IsacCore(own, batch=3, seed=0).observation()
    action = policy.act(obs)
    assert action.waypoints.shape == (3, 4, 3) and action.beams.shape == (3, 64, 6)
