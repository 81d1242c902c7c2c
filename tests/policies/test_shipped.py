"""Where the shipped policies are found, and which one is the default for a mission."""

from __future__ import annotations

import json
from pathlib import Path

from swarm_isac import policies
from swarm_isac.config import build_config, load_config
from swarm_isac.policies import FALLBACK_POLICY, SEARCH_FALLBACK, best_shipped, default_policy
from swarm_isac.policies.shipped import (
    SHIPPED_DIR,
    flies_geometry,
    manifest_n_uavs,
    manifest_scenario,
    qualifying_trace,
    trained_geometry,
)

REPO_POLICIES = Path(__file__).resolve().parents[2] / "policies"
ZF = {"mean_pcrb_trace": 0.0716, "violation_rate": 0.00125}  # hover-zf, paper, N = 2
GA = {"mean_pcrb_trace": 0.0686, "violation_rate": 0.143}  # better trace, breaks gamma_min


def system(n: int = 2, scenario: str = "paper", *sets: str):
    """The configuration a mission flies: N UAVs on ``scenario`` with ``--set`` items."""
    return load_config(None, [f"n_uavs={n}", *sets], scenario=scenario)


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
    assert best_shipped(system(2, "paper"), tmp_path) == "better"
    assert default_policy(system(2, "paper"), tmp_path) == "better"


def test_a_baseline_that_breaks_the_limit_does_not_count_one_that_keeps_it_does(tmp_path):
    ship(tmp_path, "beats-zf-not-ga", 0.070, 0.0)  # GA's 0.0686 is lower, at 14 % violations
    assert best_shipped(system(2, "paper"), tmp_path) == "beats-zf-not-ga"
    ship(tmp_path, "loses", 0.080, 0.0)  # worse than hover-zf
    assert best_shipped(system(2, "paper"), tmp_path) == "beats-zf-not-ga"
    undisclosed = tmp_path / "undisclosed"
    ship(undisclosed, "p", 0.05, 0.0, baselines={"other": {"mean_pcrb_trace": 0.04}})
    assert best_shipped(system(2), undisclosed) is None  # a rival without violations counts


def test_wrong_n_or_wrong_scenario_never_wins(tmp_path):
    ship(tmp_path, "n4", 0.01, 0.0, n=4)
    ship(tmp_path, "far", 0.02, 0.0, scenario="far-target")
    ship(tmp_path, "paper-n2", 0.06, 0.0)
    assert best_shipped(system(2, "paper"), tmp_path) == "paper-n2"
    assert best_shipped(system(4, "paper"), tmp_path) == "n4"
    assert best_shipped(system(2, "far-target"), tmp_path) == "far"
    assert best_shipped(system(3, "paper"), tmp_path) is None
    assert best_shipped(system(4, "far-target"), tmp_path) is None


def test_none_qualifies_then_the_planner(tmp_path):
    assert best_shipped(system(2, "paper"), tmp_path) is None  # nothing shipped
    ship(tmp_path, "slow", 0.5, 0.0)
    ship(tmp_path, "violent", 0.01, 0.2)
    (tmp_path / "no-scores").mkdir()
    (tmp_path / "no-scores" / "manifest.json").write_text(json.dumps({"n_uavs": 2}))
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "manifest.json").write_text("{not json")
    assert best_shipped(system(2, "paper"), tmp_path) is None
    assert default_policy(system(2, "paper"), tmp_path) == FALLBACK_POLICY
    # targets to find: the planner never searches, so the fallback is search-zf
    assert default_policy(system(4, "intruders"), tmp_path) == SEARCH_FALLBACK == "search-zf"
    assert default_policy(system(2, "paper", "tracker=gm-phd"), tmp_path) == SEARCH_FALLBACK


def test_old_manifests_are_paper_with_n_from_their_system_config(tmp_path):
    ship(tmp_path, "old", 0.05, 0.0, n=3, old=True)
    manifest = json.loads((tmp_path / "old" / "manifest.json").read_text())
    assert (manifest_n_uavs(manifest), manifest_scenario(manifest)) == (3, "paper")
    assert best_shipped(system(3, "paper"), tmp_path) == "old"
    ship(tmp_path, "old-loser", 0.08, 0.0, n=3, old=True)
    assert best_shipped(system(3, "paper"), tmp_path) == "old"


OFF_AXIS = ("target_start_position_m=[150, 80, 80]", "target_start_velocity_mps=[1, -1, 0]")


def test_a_mission_in_its_own_geometry_gets_the_family_policy(tmp_path):
    """The default-policy rule: the policy trained for the mission's own geometry, else the
    one trained for a family, else hover-zf."""
    ship(tmp_path, "paper-n2", 0.06, 0.0)
    ship(tmp_path, "far-n2", 0.05, 0.0, scenario="far-target")
    ship(tmp_path, "any-n2", 0.07, 0.0, scenario="any-target")
    ship(tmp_path, "any-n4", 0.07, 0.0, n=4, scenario="any-target")
    assert best_shipped(system(2, "paper"), tmp_path) == "paper-n2"
    assert best_shipped(system(2, "far-target"), tmp_path) == "far-n2"
    # a target start or velocity of its own: no per-scenario policy was trained for it
    assert best_shipped(system(2, "paper", *OFF_AXIS), tmp_path) == "any-n2"
    assert best_shipped(system(2, "paper", "target_start_velocity_mps=[0, 0, 0]"), tmp_path) == (
        "any-n2"
    )
    # the far-target start given on paper is far-target's geometry
    far_on_paper = system(2, "paper", "target_start_position_m=[200, 0, 80]")
    assert best_shipped(far_on_paper, tmp_path) == "far-n2"
    # moved UAV starts or BS are another geometry too
    assert best_shipped(system(2, "paper", "bs_position_m=[0, 0, 5]"), tmp_path) == "any-n2"
    assert best_shipped(system(2, "any-target"), tmp_path) == "any-n2"
    assert best_shipped(system(4, "paper", *OFF_AXIS), tmp_path) == "any-n4"
    assert default_policy(system(3, "paper", *OFF_AXIS), tmp_path) == FALLBACK_POLICY


def test_a_family_policy_that_does_not_qualify_is_not_the_default(tmp_path):
    ship(tmp_path, "any-violent", 0.05, 0.02, scenario="any-target")
    assert default_policy(system(2, "paper", *OFF_AXIS), tmp_path) == FALLBACK_POLICY


def test_trained_geometry_says_fixed_or_family(tmp_path):
    ship(tmp_path, "far", 0.05, 0.0, scenario="far-target")
    ship(tmp_path, "any", 0.05, 0.0, scenario="any-target")
    manifests = policies.shipped_manifests(tmp_path)
    far, fam = trained_geometry(manifests["far"]), trained_geometry(manifests["any"])
    assert far["target_family"] is None and far["target_start_position_m"] == [200.0, 0.0, 80.0]
    assert far["description"].startswith("one geometry: the target from [200.0, 0.0, 80.0] m")
    assert fam["target_start_position_m"] is None
    assert fam["target_family"]["horizontal_distance_m"] == [30.0, 250.0]
    assert fam["description"].startswith("a family: the target from 30-250 m of the BS")
    assert flies_geometry(manifests["any"], system(2, "any-target")) == "own"
    assert flies_geometry(manifests["any"], system(2, "far-target")) == "family"
    assert flies_geometry(manifests["far"], system(2, "paper")) is None


def test_one_any_target_policy_ships_per_n_and_off_axis_it_or_the_planner_flies():
    """The shipped family policies: one per N, trained on any-target, evaluated on the
    family's held-out draws and both presets; a mission with its own geometry flies it if
    its evaluation qualifies it, else the planner -- never a per-scenario policy."""
    manifests = policies.shipped_manifests()
    for n in (2, 4, 8):
        name = f"res-happo-any-target-n{n}"
        manifest = manifests[name]
        assert manifest_scenario(manifest) == "any-target" and manifest_n_uavs(manifest) == n
        assert trained_geometry(manifest)["target_family"] is not None
        geometries = manifest["evaluation"]["geometries"]
        assert {"family", "paper", "far-target"} <= geometries.keys()
        assert geometries["family"]["policy"]["episodes"] == 20
        expected = name if qualifying_trace(manifest) is not None else FALLBACK_POLICY
        assert default_policy(system(n, "paper", *OFF_AXIS)) == expected


def test_a_mission_s_vehicles_get_a_default_only_where_it_was_evaluated_flying_them(tmp_path):
    """best_shipped judges a policy in a system of the mission's vehicle response: the paper's
    ideal vehicles by its evaluation, modelled ones by its flight evaluation for them (none:
    not a default there, whatever it did with ideal vehicles)."""
    ship(tmp_path, "ideal-only", 0.050, 0.0)
    ship(tmp_path, "flown", 0.060, 0.0)
    path = tmp_path / "flown" / "manifest.json"
    manifest = json.loads(path.read_text())
    strong_zf = {"hover-zf": {**ZF, "mean_pcrb_trace": 0.09}}
    manifest["flight_evaluations"] = {
        "arducopter": {
            "policy": {"mean_pcrb_trace": 0.08, "violation_rate": 0.0},
            "baselines": strong_zf,
        },  # fmt: skip
        "px4": {
            "policy": {"mean_pcrb_trace": 0.08, "violation_rate": 0.0},
            "baselines": {"mpc-zf": {"mean_pcrb_trace": 0.07, "violation_rate": 0.0}},
        },  # fmt: skip
    }
    path.write_text(json.dumps(manifest))
    assert best_shipped(system(2, "paper"), tmp_path) == "ideal-only"
    flying = system(2, "paper", "vehicle_response=arducopter")
    assert best_shipped(flying, tmp_path) == "flown"  # ideal-only was never flown
    assert qualifying_trace(manifest, "arducopter") == 0.08
    # under PX4 the planner beats it: no default there
    assert default_policy(system(2, "paper", "vehicle_response=px4"), tmp_path) == FALLBACK_POLICY


def test_the_shipped_intruders_policy_says_so_and_is_no_default_where_a_planner_beats_it():
    """res-happo-intruders-n4: its trained geometry is the intruders' births (not the target
    slots' listed starts), it flies only that geometry, and it is the default only where
    no baseline of its own evaluation (mpc-search-zf among them) beats it."""
    manifest = policies.shipped_manifests()["res-happo-intruders-n4"]
    geometry = trained_geometry(manifest)
    assert geometry["intruder_family"]["edge_radius_m"] == 200.0
    assert geometry["description"].startswith("intruders: up to 4 targets born on a 200 m")
    intruders = system(4, "intruders", "objective=gospa")
    assert flies_geometry(manifest, intruders) == "own"
    lower = {**geometry["intruder_family"], "altitude_m": [40.0, 100.0]}
    other = build_config({"scenario": "intruders", "objective": "gospa", "intruder_family": lower})
    assert flies_geometry(manifest, other) is None
    assert flies_geometry(manifest, system(4, "two-targets")) is None
    baselines = manifest["evaluation"]["baselines"]
    assert "mpc-search-zf" in baselines and "search-zf" in baselines
    beaten = any(
        b["mean_pcrb_trace"] < manifest["evaluation"]["policy"]["mean_pcrb_trace"]
        and b["violation_rate"] <= 0.01
        for b in baselines.values()
    )
    assert (qualifying_trace(manifest) is None) == beaten
    assert (best_shipped(intruders) == "res-happo-intruders-n4") == (not beaten)
