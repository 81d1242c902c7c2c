"""C-HAPPO learns: a short run on the paper's system beats the random baseline 5x in the
evaluated mean trace(PCRB) (20 episodes, seed 0, deterministic actions)."""

from swarm_isac.config import SystemConfig, build_training_config
from swarm_isac.experiments.rollout import rollout
from swarm_isac.marl.trainer import isac_curriculum, isac_env, train
from swarm_isac.policies import load

# A smaller, faster learner than the paper's (2 x 512, lr 1e-4) so that the test fits CI.
# R_min is lowered so that the curriculum walks through its levels in the first episodes: at
# level 0 (R_1's small kappas) trace(PCRB) hardly enters the reward, and a 60-episode run
# that stays there learns the communication beams first (measured: eval trace 10.4 at
# episode 60 with R_min = -800, 6.6 with the walk-through; random: 72).
SHORT = ["hidden_sizes=[128, 128]", "lr=1e-3", "curriculum_r_min=-1e9"]
EPISODES = 60


def test_c_happo_beats_random_by_5x(tmp_path):
    cfg = SystemConfig()
    tcfg = build_training_config("c-happo", SHORT)
    train(
        isac_env(cfg, tcfg),
        tcfg,
        EPISODES,
        seed=0,
        out=tmp_path,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=False,
    )
    learned = rollout(load(str(tmp_path / "checkpoint.pt")), cfg, 20, seed=0)
    rnd = rollout(load("random", cfg, seed=0), cfg, 20, seed=0)
    learned_trace, random_trace = learned.pcrb_trace.mean(), rnd.pcrb_trace.mean()
    assert learned_trace * 5 <= random_trace, (learned_trace, random_trace)
