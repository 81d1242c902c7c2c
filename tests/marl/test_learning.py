"""The learners learn, by properties that hold across seeds and last-bit changes.

A training run's outcome moves with the last bits of floating point (the CPU's instruction
set, the BLAS kernels, the thread counts): c-happo's seed 0 once went from 1.98 to 14.6 for
a one-ulp change of the safety filter, and to 32.9 on an AMD machine. No test here pins one
seed's outcome. Each asserts a property that was measured under every perturbation of
``make test-perturbed`` (OMP_NUM_THREADS 1 and 2, torch threads 1 and 2, training seeds
shifted by 0..4: ``tests/perturbation.py``), with its margins given in its docstring.
"""

from __future__ import annotations

from pathlib import Path
from tempfile import TemporaryDirectory

import pytest

from swarm_isac.config import build_training_config, load_config
from swarm_isac.experiments.rollout import rollout
from swarm_isac.marl.trainer import isac_curriculum, isac_env, train
from swarm_isac.policies import load
from tests.markers import CPU_BOUND
from tests.perturbation import thread_hp, train_seed

pytestmark = [pytest.mark.learning, CPU_BOUND]

# c-happo, shortened to fit the suite: 30-slot episodes of the paper's system, a smaller and
# faster learner than the paper's (2 x 128, lr 1e-3), and R_min lowered so that the
# curriculum walks through its levels in the first episodes (at level 0, R_1's small kappas,
# trace(PCRB) hardly enters the reward).
C_HAPPO_SETS = ["slots=30"]
C_HAPPO_HP = ["hidden_sizes=[128, 128]", "lr=1e-3", "curriculum_r_min=-1e9"]
C_HAPPO_EPISODES = 300
C_HAPPO_SEEDS = 3
EVAL_EPISODES = 20


def _c_happo_trace(seed: int) -> float:
    """Mean trace(PCRB) of c-happo trained with ``seed``, deterministic, on 20 episodes."""
    cfg = load_config(None, C_HAPPO_SETS)
    tcfg = build_training_config("c-happo", [*C_HAPPO_HP, *thread_hp()])
    with TemporaryDirectory() as out:
        train(
            isac_env(cfg, tcfg),
            tcfg,
            C_HAPPO_EPISODES,
            seed=seed,
            out=Path(out),
            curriculum=isac_curriculum(cfg, tcfg),
            system_cfg=cfg,
            progress=False,
        )
        policy = load(str(Path(out) / "checkpoint.pt"))
    return float(rollout(policy, cfg, EVAL_EPISODES, seed=0).pcrb_trace.mean())


@pytest.mark.slow
def test_c_happo_the_best_of_three_seeds_beats_random_by_4x(record_property):
    """C-HAPPO's learner (Kronecker and QR beams, curriculum, sequential HAPPO updates):
    the best of 3 training seeds has an evaluated mean trace(PCRB) at most a quarter of the
    random policy's, on the same 20 episodes.

    Measured on an Intel Xeon (random 8.75, the limit 2.19): single seeds 0..9 gave 1.11,
    0.85, 9.80, 1.80, 0.59, 0.96, 0.70, 1.06, 0.93 and 1.73. Outcomes are bimodal: most
    seeds end near 1, about one in ten near random, so neither one seed nor the median of
    three is a property of the learner; the best of three fails only when all three land in
    the bad mode. Under make test-perturbed the best of three was 0.85 (OMP_NUM_THREADS 1
    and 2, torch threads 1: the same bits), 1.33 (torch threads 2: other bits, traces 1.84,
    5.37, 1.33), and 0.85, 0.85, 0.59, 0.59, 0.59 (seed offsets 0..4): a margin of 1.65x
    at worst. The seeds train in turn until one meets the bound: the best of three can only
    be lower, so the verdict is the same, and most runs train one seed, not three."""
    cfg = load_config(None, C_HAPPO_SETS)
    rnd = rollout(load("random", cfg, seed=0), cfg, EVAL_EPISODES, seed=0).pcrb_trace.mean()
    traces: list[float] = []
    for s in range(C_HAPPO_SEEDS):
        traces.append(_c_happo_trace(train_seed(s)))
        if min(traces) * 4 <= rnd:
            break
    record_property("traces", traces)  # in --junitxml: the margins across perturbations
    record_property("random", float(rnd))
    assert min(traces) * 4 <= rnd, (traces, rnd)


def test_res_happo_improves_on_its_own_starting_point(tmp_path, record_property):
    """res-happo on the far-target scenario: the deterministic policy after 25 episodes has
    a mean trace(PCRB) below 0.8x that of the same learner after one update (which is
    approach-zf up to the actors' small initial means), on 4 held-out episodes.

    Measured on an Intel Xeon: the ratio trained / start was 0.47 to 0.59 over seeds 0..6;
    under make test-perturbed 0.47 (OMP 1 and 2, torch threads 1 and 2) and 0.47, 0.55,
    0.52, 0.49, 0.52 (seed offsets 0..4): a margin of 1.45x at worst."""
    cfg = load_config(scenario="far-target")
    hp = ["hidden_sizes=[64, 64]", "lr=3e-4", "n_envs=8", *thread_hp()]
    tcfg = build_training_config("res-happo", hp)
    traces = []
    for episodes in (1, 25):  # one update barely moves the means: the starting point
        out = tmp_path / str(episodes)
        seed = train_seed(0)
        train(isac_env(cfg, tcfg), tcfg, episodes, seed, out=out, system_cfg=cfg, progress=False)
        policy = load(str(out / "checkpoint.pt"))
        traces.append(rollout(policy, cfg, 4, seed=list(range(10_000, 10_004))).pcrb_trace.mean())
    start, trained = traces
    record_property("ratio", float(trained / start))
    assert trained < 0.8 * start, (start, trained)
