"""The NEES verdict and advice (``tracking.consistency``), and that the advice helps."""

from scipy import stats

from swarm_isac.config import build_config
from swarm_isac.experiments.rollout import rollout
from swarm_isac.policies import make_policy
from swarm_isac.tracking.consistency import covariance_verdict, nees_advice
from swarm_isac.tracking.tracker import NIS_BOUND


def test_verdict_says_how_far_the_covariance_is_off():
    assert covariance_verdict(120.0) == (
        "overconfident",
        "the tracker is overconfident: its covariance is about 40x too small",
    )
    assert covariance_verdict(0.3)[1].endswith("about 10x too large")
    assert covariance_verdict(3.4)[0] == "consistent"
    assert covariance_verdict(7.0, dof=6)[0] == "consistent"
    assert covariance_verdict(12.0, dof=6)[1].endswith("about 2x too small")
    assert covariance_verdict(float("nan"))[0] == "undefined"


def test_advice_names_only_the_keys_that_are_left_to_change():
    paper = build_config({})
    assert nees_advice(120.0, paper).endswith("; consider ekf_iterations: 3")
    turning = build_config({"scenario": "turning-target"})
    assert nees_advice(120.0, turning).endswith("consider ekf_iterations: 3 and tracker: imm")
    both = build_config({"scenario": "turning-target", "tracker": "imm", "ekf_iterations": 3})
    assert "no tracker key is measured to fix this case" in nees_advice(120.0, both)
    assert "process_noise_intensity = 0.001" in nees_advice(120.0, both)
    assert nees_advice(3.0, paper) == "its covariance is consistent"
    assert "may exceed what the target's motion needs" in nees_advice(0.3, paper)


def test_following_the_advice_makes_the_paper_tracker_consistent():
    def mean_nees(keys):
        cfg = build_config({"slots": 60, **keys})
        return cfg, float(rollout(make_policy("approach-zf", cfg, 0), cfg, 6, 0).nees(
            slice(0, 3)).mean())  # fmt: skip

    cfg, nees = mean_nees({})
    advice = nees_advice(nees, cfg)
    assert advice.startswith("the tracker is overconfident") and "ekf_iterations: 3" in advice
    cfg, nees = mean_nees({"ekf_iterations": 3})
    assert nees_advice(nees, cfg) == "its covariance is consistent"


def test_the_divergence_bound_is_far_beyond_chi_square():
    assert 20 * stats.chi2.ppf(1 - 1e-6, 4) < NIS_BOUND
    assert stats.chi2.sf(NIS_BOUND / 40.0, 4) < 1e-4  # even a covariance 40x too small
