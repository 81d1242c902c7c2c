"""The report's plan view (``api.report.plan_series``) from a real mission's slot records: a
kinematic mission with tracker gm-phd (scenario intruders) and one with the EKF."""

from __future__ import annotations

from api.report import plan_series
from swarm_isac.mission.spec import MissionSpec
from tests.mission.helpers import Recorder, fly


def records_of(scenario: str, policy: str, n: int, slots: int) -> list[dict]:
    """The slot records of a seeded kinematic mission."""
    rec = Recorder()
    spec = MissionSpec(policy=policy, vehicles=["k"] * n, link="kinematic", scenario=scenario,
                       slots=slots, time_scale=1000.0, seed=0)  # fmt: skip
    fly(spec, rec)
    return rec.records


def points(line: tuple) -> list[tuple[float, float] | None]:
    _, east, north = line
    return [None if e is None else (e, n) for e, n in zip(east, north, strict=True)]


def test_the_gm_phd_plan_view_draws_tracks_by_label_and_truth_only_in_the_air():
    records = records_of("intruders", "search-zf", 4, 60)
    lines = {name: line for name, *line in plan_series(records)}
    labels = sorted({t["label"] for r in records for t in r["tracks"]})
    assert labels, "the mission confirmed no track"
    assert [n for n in lines if n.startswith("track")] == [f"track {lab}" for lab in labels]
    assert not [n for n in lines if "estimate" in n]  # the target slots' priors are not drawn
    for label in labels:
        want = [next((t["state"][:2] for t in r["tracks"] if t["label"] == label), None)
                for r in records]  # fmt: skip
        got = points((None, *lines[f"track {label}"]))
        assert got == [None if w is None else tuple(w) for w in want]
    for k in range(len(records[0]["targets"])):
        truth = points((None, *lines[f"target {k} truth"]))
        in_air = [r["targets"][k]["in_air"] for r in records]
        assert [p is not None for p in truth] == in_air
    assert [n for n in lines if n.startswith("UAV")] == [f"UAV {i}" for i in range(4)]


def test_the_ekf_plan_view_draws_every_target_s_truth_and_estimate():
    records = records_of("paper", "hover-zf", 2, 5)
    lines = {name: line for name, *line in plan_series(records)}
    assert list(lines) == ["UAV 0", "UAV 1", "target 0 truth", "target 0 estimate"]
    est = points((None, *lines["target 0 estimate"]))
    assert est == [tuple(r["targets"][0]["estimate"][:2]) for r in records]
