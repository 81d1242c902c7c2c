"""Training runs: determinism, resume = uninterrupted, curriculum schedule."""

import copy

import pytest
import torch

from swarm_isac.config import SystemConfig, build_training_config
from swarm_isac.marl.curriculum import Curriculum, grading_parameters
from swarm_isac.marl.trainer import TIMING_KEYS, isac_curriculum, isac_env, train
from swarm_isac.policies.checkpoint import load_checkpoint
from tests.markers import CPU_BOUND
from tests.perturbation import train_seed

pytestmark = CPU_BOUND

SMALL = ["hidden_sizes=[32, 32]", "n_envs=2", "checkpoint_every=2"]


def _run(tmp_path, episodes, resume=False, method="c-happo", extra=(), validate=None):
    """A short run on a 6-slot system with ``SMALL`` plus ``extra`` hyper-parameters."""
    cfg = SystemConfig(slots=6)
    tcfg = build_training_config(method, [*SMALL, *extra])
    return train(
        isac_env(cfg, tcfg),
        tcfg,
        episodes,
        seed=train_seed(3),
        out=tmp_path,
        resume=resume,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=False,
        validate=validate,
    )


def _learning(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]


def test_same_seed_same_metrics(tmp_path):
    a = _run(tmp_path / "a", 3)
    b = _run(tmp_path / "b", 3)
    assert _learning(a) == _learning(b)
    assert (tmp_path / "a" / "metrics.csv").read_text().count("\n") == 4
    assert any((tmp_path / "a" / "tensorboard").iterdir())


def test_resume_equals_uninterrupted(tmp_path):
    full = _run(tmp_path / "full", 5)
    _run(tmp_path / "part", 2)
    resumed = _run(tmp_path / "part", 5, resume=True)
    assert _learning(resumed) == _learning(full)
    assert (tmp_path / "part" / "metrics.csv").read_text().count("\n") == 6


def test_resume_without_checkpoint_fails(tmp_path):
    with pytest.raises(ValueError, match="no checkpoint"):
        _run(tmp_path / "none", 2, resume=True)


def test_grading_parameters_follow_equation():
    reduced = {"gamma_min_db": 1.0, "kappa_d": 0.2, "kappa_theta": 2e-7}
    final = {"gamma_min_db": 5.0, "kappa_d": 1.0, "kappa_theta": 1e-6}
    reduced |= {"kappa_varphi": 2e-7, "kappa_v": 2e-7}
    final |= {"kappa_varphi": 1e-6, "kappa_v": 1e-6}
    assert grading_parameters(0, 2, reduced, final) == pytest.approx(reduced)
    mid = grading_parameters(1, 2, reduced, final)
    assert mid["gamma_min_db"] == pytest.approx(3.0) and mid["kappa_d"] == pytest.approx(0.6)
    assert grading_parameters(2, 2, reduced, final) == pytest.approx(final)


def test_curriculum_advances_above_r_min_and_stops_at_last():
    tcfg = build_training_config("c-happo")
    cur = isac_curriculum(SystemConfig(), tcfg)
    assert isinstance(cur, Curriculum) and cur.config().kappa_d == pytest.approx(0.2)
    assert not cur.observe(-900.0) and cur.level == 0
    assert cur.observe(-700.0) and cur.observe(-700.0) and cur.level == 2
    assert not cur.observe(0.0)
    assert cur.config().model_dump() == SystemConfig().model_dump()
    assert isac_curriculum(SystemConfig(), build_training_config("ncl")) is None


def _validated(tmp_path, episodes, scores, extra=(), resume=False):
    """A res-happo run whose validator returns ``scores[k]`` at its k-th call and records the
    snapshots it was given."""
    seen = []

    def validate(snapshot):
        seen.append(copy.deepcopy(snapshot))  # the live tensors train on
        trace, violations = scores[len(seen) - 1]
        return {"pcrb_trace": trace, "violation_rate": violations, "return": -100 * trace}

    rows = _run(tmp_path, episodes, resume, "res-happo", ["eval_every=2", *extra], validate)
    return rows, seen


def test_best_checkpoint_is_the_lowest_validated_trace_within_the_violation_limit(tmp_path):
    # validations after episodes 2, 4, 6, 8: the lowest trace (episode 6) breaks 1 %
    scores = [(0.09, 0.0), (0.07, 0.005), (0.05, 0.02), (0.08, 0.0)]
    rows, seen = _validated(tmp_path, 8, scores)
    assert len(seen) == 4
    assert [r["val_pcrb_trace"] for r in rows[1::2]] == [s[0] for s in scores]
    assert all(r["val_pcrb_trace"] != r["val_pcrb_trace"] for r in rows[::2])  # NaN
    best = load_checkpoint(tmp_path / "best.pt")
    assert best["episode"] == 4
    for got, want in zip(best["learner"]["actors"], seen[1]["learner"]["actors"], strict=True):
        for key in want:
            assert torch.equal(got[key], want[key])
    # by return instead: -100 trace is highest at episode 6, violations or not
    _validated(tmp_path / "ret", 8, scores, ["eval_select=return"])
    assert load_checkpoint(tmp_path / "ret" / "best.pt")["episode"] == 6


def test_resumed_validation_keeps_the_best_so_far(tmp_path):
    scores = [(0.05, 0.0), (0.07, 0.0), (0.06, 0.0)]
    _validated(tmp_path, 4, scores[:2])
    _validated(tmp_path, 6, scores[2:], resume=True)  # 0.06 does not beat 0.05
    assert load_checkpoint(tmp_path / "best.pt")["episode"] == 2


def test_annealed_lr_falls_linearly_to_zero(tmp_path):
    _run(tmp_path, 4, method="res-happo", extra=["anneal_lr=true", "lr=1e-3"])
    data = load_checkpoint(tmp_path / "checkpoint.pt")
    for opt in [*data["learner"]["actor_opts"], data["learner"]["critic_opt"]]:
        assert opt["param_groups"][0]["lr"] == pytest.approx(1e-3 * (1 - 3 / 4))
