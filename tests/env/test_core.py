import numpy as np
import pytest

from swarm_isac.env import IsacCore
from swarm_isac.env.core import slot_reward
from swarm_isac.policies import make_policy


def test_episode_runs_t_slots_and_normalises_power(cfg):
    core = IsacCore(cfg, batch=3, seed=0)
    obs = core.reset(0)
    assert obs.slot == 1 and obs.rho.tolist() == [6.0, 6.0, 6.0]
    policy = make_policy("random", cfg, 0)
    for t in range(1, cfg.slots + 1):
        res = core.step(obs.uav_positions, policy.act(obs).beams)
        obs = core.observation()
        np.testing.assert_allclose(np.linalg.norm(res.beams, axis=(1, 2)) ** 2, cfg.power_w)
        assert res.slot == t and res.done == (t == cfg.slots)
    with pytest.raises(RuntimeError, match="episode over"):
        core.step(obs.uav_positions, res.beams)


def test_same_seed_same_episode_and_seeds_differ(cfg):
    def run(seed):
        core = IsacCore(cfg, batch=2, seed=seed)
        obs = core.reset(seed)
        policy = make_policy("hover-zf", cfg)
        out = []
        for _ in range(10):
            out.append(core.step(obs.uav_positions, policy.act(obs).beams).pcrb_trace)
            obs = core.observation()
        return np.array(out)

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.allclose(run(3), run(4))


def test_reward_matches_eq_reward(cfg):
    rho = np.array([0.5, 0.1])
    sinr = np.array([[10**0.3, 10.0], [1.0, 10**0.6]])  # 3 dB, 10 dB / 0 dB, 6 dB
    want = np.array([-0.5 + 5 * (3 - 5), -0.1 + 5 * (0 - 5)])
    np.testing.assert_allclose(slot_reward(rho, sinr, cfg), want)
    lin = cfg.model_copy(update={"reward_comm_db": False})
    np.testing.assert_allclose(slot_reward(rho, sinr, lin)[1], -0.1 + 5 * (1.0 - cfg.gamma_min))


def _episode(cfg, seed, batch, slots=20, truth_noise=False):
    """trace(PCRB), estimates and comm SINRs of ``slots`` slots under hover-zf, faded."""
    cfg = cfg.model_copy(update={"truth_process_noise": truth_noise})
    core = IsacCore(cfg, batch=batch, seed=seed)
    policy = make_policy("hover-zf", cfg)
    obs, out = core.observation(), []
    for _ in range(slots):
        res = core.step(obs.uav_positions, policy.act(obs).beams)
        out.append(
            np.concatenate([res.pcrb_trace[:, None], res.estimate[:, 0], res.links.sinr_comm], 1)
        )
        obs = core.observation()
    return np.stack(out, axis=1)  # (B, slots, 1 + 6 + N)


@pytest.mark.parametrize("truth_noise", [False, True])
def test_per_env_seeds_give_each_env_its_own_episode_in_any_batch(cfg, truth_noise):
    batch = _episode(cfg, [11, 22, 33], 3, truth_noise=truth_noise)
    for k, seed in enumerate([11, 22, 33]):
        alone = _episode(cfg, [seed], 1, truth_noise=truth_noise)[0]
        np.testing.assert_allclose(batch[k], alone, rtol=1e-10)
    reordered = _episode(cfg, [33, 22], 2, truth_noise=truth_noise)
    np.testing.assert_allclose(reordered[1], batch[1], rtol=1e-10)
    assert not np.allclose(batch[0], batch[1])


def test_one_int_seed_for_one_env_is_that_env_seed(cfg):
    np.testing.assert_array_equal(_episode(cfg, 5, 1), _episode(cfg, [5], 1))


def test_seed_list_of_the_wrong_length_is_refused(cfg):
    with pytest.raises(ValueError, match=r"one per environment \(3\), got 2"):
        IsacCore(cfg, batch=3, seed=[1, 2])


def test_reset_without_seed_plays_the_next_episode_deterministically(cfg):
    def two_episodes():
        core = IsacCore(cfg, batch=2, seed=[4, 9])
        policy = make_policy("hover-zf", cfg)
        traces = []
        for _ in range(2):
            obs = core.observation()
            for _ in range(5):
                traces.append(core.step(obs.uav_positions, policy.act(obs).beams).pcrb_trace)
                obs = core.observation()
            core.reset()
        return np.array(traces)

    first, second = two_episodes(), two_episodes()
    np.testing.assert_array_equal(first, second)
    assert not np.allclose(first[:5], first[5:])  # the next episode has fresh fading


def test_slot_result_marks_no_restart_without_track_reinit(cfg):
    core = IsacCore(cfg, batch=2, seed=0)
    obs = core.observation()
    beams = np.ones((2, cfg.n_antennas, cfg.n_uavs + 1), complex)
    res = core.step(obs.uav_positions, beams)
    assert res.track_reinitialised.shape == (2, 1) and res.track_reinitialised.dtype == bool
    assert not res.track_reinitialised.any()
