"""Where the shipped policies are found, and which one is the default for a mission."""

from __future__ import annotations

import json
from pathlib import Path

from swarm_isac import policies
from swarm_isac.policies import best_shipped, default_policy
from swarm_isac.policies.shipped import SHIPPED_DIR, manifest_n_uavs, manifest_scenario

REPO_POLICIES = Path(__file__).resolve().parents[2] / "policies"
ZF = {"mean_pcrb_trace": 0.0716, "violation_rate": 0.00125}  # hover-zf, paper, N = 2
GA = {"mean_pcrb_trace": 0.0686, "violation_rate": 0.143}  # better trace, breaks gamma_min


def ship(
    root: Path,
    name: str,
    trace: float,
    violations: float,
    n: int = 2,
    scenario: str | None = None,
    baselines: dict | None = None,
    old: bool = False,
) -> None:
    """A manifest as export_policy writes it (old: before scenarios, baselines_same_protocol)."""
    manifest = {
        "system_config": {"n_uavs": n},
        "evaluation": {
            "policy": {"mean_pcrb_trace": trace, "violation_rate": violations},
            "baselines_same_protocol" if old else "baselines": {"hover-zf": ZF, "ga": GA}
            if baselines is None
            else baselines,
        },
    }
    if not old:
        manifest.update(n_uavs=n, scenario=scenario or "paper")
    (root / name).mkdir(parents=True)
    (root / name / "manifest.json").write_text(json.dumps(manifest))


def test_the_shipped_policies_are_the_repositorys_policies_folder():
    import swarm_isac_policies  # policies/ as a package (pyproject.toml's package-dir)

    assert Path(swarm_isac_policies.__file__).parent.resolve() == REPO_POLICIES.resolve()
    assert SHIPPED_DIR.resolve() == REPO_POLICIES.resolve()
    on_disk = sorted(p.parent.name for p in REPO_POLICIES.glob("*/manifest.json"))
    assert policies.shipped_names() == on_disk and on_disk


def test_the_lowest_trace_that_keeps_the_limit_and_beats_every_baseline_wins(tmp_path):
    ship(tmp_path, "good", 0.060, 0.0)
    ship(tmp_path, "better", 0.050, 0.01)  # exactly 1 % still qualifies
    ship(tmp_path, "too-violent", 0.010, 0.0101)  # lowest trace, but breaks the 1 % limit
    strong_zf = {"hover-zf": {**ZF, "mean_pcrb_trace": 0.03}}
    ship(tmp_path, "loses-to-zf", 0.040, 0.0, baselines=strong_zf)  # lower, but not than its zf
    assert best_shipped(2, "paper", tmp_path) == "better"
    assert default_policy(2, "paper", tmp_path) == "better"


def test_a_baseline_that_breaks_the_limit_does_not_count_one_that_keeps_it_does(tmp_path):
    ship(tmp_path, "beats-zf-not-ga", 0.070, 0.0)  # GA's 0.0686 is lower, at 14 % violations
    assert best_shipped(2, "paper", tmp_path) == "beats-zf-not-ga"
    ship(tmp_path, "loses", 0.080, 0.0)  # worse than hover-zf
    assert best_shipped(2, "paper", tmp_path) == "beats-zf-not-ga"
    undisclosed = tmp_path / "undisclosed"
    ship(undisclosed, "p", 0.05, 0.0, baselines={"other": {"mean_pcrb_trace": 0.04}})
    assert best_shipped(2, "paper", undisclosed) is None  # a rival without violations counts


def test_wrong_n_or_wrong_scenario_never_wins(tmp_path):
    ship(tmp_path, "n4", 0.01, 0.0, n=4)
    ship(tmp_path, "far", 0.02, 0.0, scenario="far-target")
    ship(tmp_path, "paper-n2", 0.06, 0.0)
    assert best_shipped(2, "paper", tmp_path) == "paper-n2"
    assert best_shipped(4, "paper", tmp_path) == "n4"
    assert best_shipped(2, "far-target", tmp_path) == "far"
    assert best_shipped(3, "paper", tmp_path) is None
    assert best_shipped(4, "far-target", tmp_path) is None


def test_none_qualifies_then_hover_zf(tmp_path):
    assert best_shipped(2, "paper", tmp_path) is None  # nothing shipped
    ship(tmp_path, "slow", 0.5, 0.0)
    ship(tmp_path, "violent", 0.01, 0.2)
    (tmp_path / "no-scores").mkdir()
    (tmp_path / "no-scores" / "manifest.json").write_text(json.dumps({"n_uavs": 2}))
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "manifest.json").write_text("{not json")
    assert best_shipped(2, "paper", tmp_path) is None
    assert default_policy(2, "paper", tmp_path) == "hover-zf"


def test_old_manifests_are_paper_with_n_from_their_system_config(tmp_path):
    ship(tmp_path, "old", 0.05, 0.0, n=3, old=True)
    manifest = json.loads((tmp_path / "old" / "manifest.json").read_text())
    assert (manifest_n_uavs(manifest), manifest_scenario(manifest)) == (3, "paper")
    assert best_shipped(3, "paper", tmp_path) == "old"
    ship(tmp_path, "old-loser", 0.08, 0.0, n=3, old=True)
    assert best_shipped(3, "paper", tmp_path) == "old"
