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
