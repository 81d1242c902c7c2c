"""The PettingZoo wrapper and the training vector env."""

import numpy as np
from pettingzoo.test import parallel_api_test

from swarm_isac.config import SystemConfig
from swarm_isac.env import parallel_env
from swarm_isac.env.features import observation_dim, state_dim
from swarm_isac.env.vector import IsacVectorEnv, beam_decoder


def test_parallel_api():
    parallel_api_test(parallel_env(slots=12), num_cycles=30)


def test_agents_spaces_and_truncation():
    env = parallel_env(n_uavs=3, slots=4, kronecker=False)
    obs, _ = env.reset(seed=1)
    assert env.agents == ["uav_0", "uav_1", "uav_2", "bs"]
    assert env.observation_space("bs").shape == (observation_dim(3),)
    assert env.action_space("bs").shape == (2 * 64 * 4,)
    assert env.state().shape == (state_dim(3),)
    for t in range(4):
        acts = {a: env.action_space(a).sample() for a in env.agents}
        obs, rew, term, trunc, info = env.step(acts)
        assert set(rew) == {"uav_0", "uav_1", "uav_2", "bs"}
        assert len(set(rew.values())) == 1  # team reward
        assert all(trunc.values()) == (t == 3)
    assert env.agents == []


def test_vector_env_reward_is_core_reward_and_seeded():
    cfg = SystemConfig(slots=5)
    env = IsacVectorEnv(cfg, 3, beam_decoder(cfg, True, True, 2))
    rng = np.random.default_rng(0)
    acts = [rng.standard_normal((5, 3, d)) for d in env.act_dims]
    runs = []
    for _ in range(2):
        env.reset(7)
        runs.append([env.step([a[t] for a in acts])[2] for t in range(5)])
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.all(np.isfinite(runs[0]))


def test_vector_env_autoresets_into_each_envs_next_episode():
    cfg = SystemConfig(slots=4)
    env = IsacVectorEnv(cfg, 2, beam_decoder(cfg, True, True, 2))
    rng = np.random.default_rng(0)
    acts = [rng.standard_normal((8, 2, d)) for d in env.act_dims]
    first_obs, _ = env.reset([3, 8])
    rewards, dones = [], []
    for t in range(8):
        obs, state, reward, done, _ = env.step([a[t] for a in acts])
        rewards.append(reward)
        dones.append(done)
        if t == 3:
            assert env.final_obs is not None and env.final_state is not None
            assert env.final_obs[0][0, -1] != obs[0][0, -1]  # slot feature: T+1 vs 1
            np.testing.assert_array_equal(obs[0], first_obs[0])  # a fresh episode's start
    assert dones == [False, False, False, True] * 2
    # the auto-reset episode is each env's own next episode: env 1 alone plays the same
    alone = IsacVectorEnv(cfg, 1, beam_decoder(cfg, True, True, 2))
    alone.reset([8])
    alone_rewards = [alone.step([a[t][1:] for a in acts])[2][0] for t in range(8)]
    np.testing.assert_allclose(np.array(rewards)[:, 1], alone_rewards, rtol=1e-10)
    assert not np.allclose(np.array(rewards)[:4], np.array(rewards)[4:])
