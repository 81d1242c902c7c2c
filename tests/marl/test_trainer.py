"""Training runs: determinism, resume = uninterrupted, curriculum schedule."""

import pytest

from swarm_isac.config import SystemConfig, build_training_config
from swarm_isac.marl.curriculum import Curriculum, grading_parameters
from swarm_isac.marl.trainer import TIMING_KEYS, isac_curriculum, isac_env, train

SMALL = ["hidden_sizes=[32, 32]", "n_envs=2", "checkpoint_every=2"]


def _run(tmp_path, episodes, resume=False, method="c-happo"):
    cfg = SystemConfig(slots=6)
    tcfg = build_training_config(method, SMALL)
    return train(
        isac_env(cfg, tcfg),
        tcfg,
        episodes,
        seed=3,
        out=tmp_path,
        resume=resume,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=False,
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
