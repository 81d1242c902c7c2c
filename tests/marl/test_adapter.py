"""The external-env adapter on mpe2's simple_spread (continuous actions)."""

import numpy as np
from mpe2 import simple_spread_v4

from swarm_isac.config import build_training_config
from swarm_isac.marl.adapter import ParallelEnvAdapter
from swarm_isac.marl.trainer import train
from tests.perturbation import train_seed


def test_adapter_shapes_and_training_runs():
    env = ParallelEnvAdapter(
        lambda: simple_spread_v4.parallel_env(continuous_actions=True, max_cycles=5), 2
    )
    obs, state = env.reset(0)
    assert len(obs) == 3 and obs[0].shape == (2, 18) and state.shape == (2, env.state_dim)
    tcfg = build_training_config("happo", ["hidden_sizes=[16]", "n_envs=2"])
    rows = train(env, tcfg, 2, seed=train_seed(0), progress=False)
    assert len(rows) == 2 and np.isfinite(rows[-1]["return"])
