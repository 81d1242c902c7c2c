"""policies.load for baselines, checkpoints and shipped folders; the GA baseline."""

import json

import numpy as np
import pytest

from swarm_isac.config import SystemConfig, build_training_config
from swarm_isac.experiments.rollout import rollout
from swarm_isac.marl.trainer import isac_curriculum, isac_env, train
from swarm_isac.policies import GeneticPolicy, HoverPolicy, UnknownPolicyError, load
from swarm_isac.policies.learned import LearnedPolicy, export_policy
from tests.perturbation import train_seed


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg = SystemConfig(slots=5)
    tcfg = build_training_config("nkr", ["hidden_sizes=[16]", "n_envs=2"])
    train(
        isac_env(cfg, tcfg),
        tcfg,
        2,
        train_seed(0),
        out=out,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=False,
    )
    return out / "checkpoint.pt"


def test_load_baseline_and_unknown():
    assert isinstance(load("hover-zf"), HoverPolicy)
    assert isinstance(load("ga", SystemConfig(n_uavs=3), seed=1), GeneticPolicy)
    with pytest.raises(UnknownPolicyError, match="known: .*hover-zf"):
        load("no-such-policy")


def test_learned_policy_is_deterministic_and_matches_export(checkpoint, tmp_path):
    policy = load(str(checkpoint))
    assert isinstance(policy, LearnedPolicy) and policy.cfg.slots == 5
    a = rollout(policy, policy.cfg, 3, seed=4)
    b = rollout(load(str(checkpoint)), policy.cfg, 3, seed=4)
    np.testing.assert_array_equal(a.pcrb_trace, b.pcrb_trace)
    folder = export_policy(checkpoint, tmp_path / "shipped", {"note": "test"})
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["method"] == "nkr" and manifest["episodes"] == 2
    made = manifest["trained_on"]  # where the run is bit-exact
    assert made["cpu"] and made["packages"]["torch"].startswith("2.13.0")
    assert manifest["exported_on"]["packages"]["numpy"] == np.__version__
    c = rollout(load(str(folder)), policy.cfg, 3, seed=4)
    np.testing.assert_array_equal(a.pcrb_trace, c.pcrb_trace)


def test_learned_policy_rejects_other_array(checkpoint):
    with pytest.raises(ValueError, match="trained for"):
        load(str(checkpoint), SystemConfig(n_uavs=3))


def test_ga_beats_random_and_respects_safety():
    cfg = SystemConfig(slots=15)
    ga = rollout(GeneticPolicy(cfg, seed=0), cfg, 3, seed=2)
    rnd = rollout(load("random", cfg, seed=0), cfg, 3, seed=2)
    assert ga.pcrb_trace.mean() < rnd.pcrb_trace.mean()
    step = np.linalg.norm(np.diff(ga.uav_positions, axis=1), axis=-1)
    assert step.max() <= cfg.max_step_m * (1 + 1e-9)


def test_shipped_policy_loads_by_name():
    policy = load("c-happo-n2")
    assert isinstance(policy, LearnedPolicy) and policy.training.method == "c-happo"
    rec = rollout(policy, SystemConfig(slots=3), 1, seed=0)
    assert np.isfinite(rec.pcrb_trace).all()
