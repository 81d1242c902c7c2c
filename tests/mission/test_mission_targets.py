"""Missions that track K = 2 targets: the spec's ``targets``, per-target telemetry and CSV,
on the kinematic link (against the simulation) and on stub vehicles over MAVLink."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from swarm_isac.config import ConfigError
from swarm_isac.experiments.rollout import rollout
from swarm_isac.mission.runner import MissionRunner
from swarm_isac.mission.spec import MissionSpec
from swarm_isac.mission.telemetry import write_mission_csv
from swarm_isac.policies import make_policy
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec

TARGETS = [
    {"start_position_m": [60.0, 0.0, 60.0], "start_velocity_mps": [-1.0, 1.0, -1.0]},
    {"start_position_m": [-40.0, 110.0, 80.0], "start_velocity_mps": [1.0, -0.5, 0.0]},
]


def test_a_two_target_kinematic_mission_equals_the_simulation():
    spec = MissionSpec(
        policy="hover-zf", vehicles=["kinematic"] * 3, link="kinematic", slots=20,
        time_scale=1e5, seed=4, targets=TARGETS, position_tolerance_m=1e-3,
    )  # fmt: skip
    rec = Recorder()
    summary = MissionRunner(spec, rec).run()
    cfg = spec.check()
    sim = rollout(make_policy("hover-zf", cfg, 4), cfg, episodes=1, seed=4)
    assert summary["state"] == "completed" and summary["n_targets"] == 2
    assert summary["mean_pcrb_trace"] == pytest.approx(sim.pcrb_trace.mean(), rel=1e-5)
    np.testing.assert_allclose(
        summary["per_target_mean_pcrb_trace"], sim.target_pcrb_trace[0].mean(axis=0), rtol=1e-5
    )
    last = rec.records[-1]
    for k, target in enumerate(last["targets"]):
        np.testing.assert_allclose(target["estimate"], sim.estimate[0, -1, k], rtol=1e-5)
        np.testing.assert_allclose(target["truth"], sim.truth[0, -1, k], rtol=1e-9)
        assert np.asarray(target["covariance"]).shape == (6, 6)
    assert last["target_truth"] == last["targets"][0]["truth"]  # the single-target keys: t0


def test_the_spec_takes_targets_once_and_no_target_vehicle_with_two():
    base = {"policy": "hover-zf", "vehicles": ["kinematic"] * 2, "link": "kinematic"}
    assert MissionSpec(**base, targets=TARGETS).check().n_targets == 2
    with pytest.raises(ConfigError, match="config.targets: give the targets once"):
        MissionSpec(**base, targets=TARGETS, config={"targets": TARGETS}).check()
    with pytest.raises(ConfigError, match="target_vehicles: tracker 'ekf' is told where"):
        MissionSpec(**base, targets=TARGETS, target_vehicles=["udpin:127.0.0.1:14999"]).check()
    with pytest.raises(ConfigError, match=r"targets\.1\.start_position_m: Field required"):
        MissionSpec.parse({**base, "targets": [TARGETS[0], {}]})


def test_a_two_target_mission_flies_stub_vehicles(stub_swarm, tmp_path):
    swarm = stub_swarm(2, flavour="ardupilot", speedup=SCALE)
    rec = Recorder()
    summary = fly(stub_spec(swarm.connection_strings, slots=25, targets=TARGETS), rec)
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 25 and summary["lost_vehicles"] == []
    kinematic = fly(
        stub_spec(["kinematic"] * 2, link="kinematic", slots=25, time_scale=1e5, targets=TARGETS)
    )
    assert summary["mean_pcrb_trace"] == pytest.approx(kinematic["mean_pcrb_trace"], rel=0.02)
    traces = summary["per_target_mean_pcrb_trace"]
    assert len(traces) == 2 and traces[1] > traces[0]  # the far target is the harder one
    for record in rec.records:
        assert len(record["targets"]) == 2
        assert record["pcrb_trace"] == pytest.approx(
            sum(t["pcrb_trace"] for t in record["targets"])
        )
    final = rec.records[-1]["targets"]
    errors = [np.linalg.norm(np.subtract(t["estimate"][:3], t["truth"][:3])) for t in final]
    assert errors[0] < 0.5 and errors[1] < 5.0
    write_mission_csv(rec.records, tmp_path / "telemetry.csv")
    with (tmp_path / "telemetry.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 25
    for k in range(2):
        assert float(rows[-1][f"target_pcrb_trace_t{k}"]) == pytest.approx(final[k]["pcrb_trace"])
        assert float(rows[-1][f"estimate_x_m_t{k}"]) == pytest.approx(final[k]["estimate"][0])
        variances = [rows[-1][f"estimate_var_{a}_t{k}"] for a in ("x_m2", "vz_m2ps2")]
        assert [float(v) for v in variances] == pytest.approx(
            [final[k]["covariance"][0][0], final[k]["covariance"][5][5]]
        )
    assert "beam_power_w_target_t1" in rows[0] and "target_x_m" not in rows[0]


def test_an_intruders_kinematic_mission_flies_the_gm_phd_and_equals_the_simulation(tmp_path):
    """The intruders scenario's GM-PHD is not restarted (``track_reinit`` is a mission default
    for ekf and imm only), and the mission flies what the simulation predicts."""
    spec = MissionSpec(
        policy="search-zf", vehicles=["kinematic"] * 4, link="kinematic", slots=12,
        time_scale=1e5, seed=2, scenario="intruders", position_tolerance_m=1e-3,
    )  # fmt: skip
    cfg = spec.check()
    assert cfg.tracker == "gm-phd" and not cfg.track_reinit
    assert MissionSpec(**{**spec.model_dump(), "scenario": "paper"}).check().track_reinit
    rec = Recorder()
    summary = MissionRunner(spec, rec).run()
    sim = rollout(make_policy("search-zf", cfg, 2), cfg, episodes=1, seed=2)
    assert summary["state"] == "completed" and summary["n_targets"] == 4
    assert summary["mean_pcrb_trace"] == pytest.approx(sim.pcrb_trace.mean(), rel=1e-5)
    # GOSPA per slot and its mean, as the simulation scores them; who was in the air
    assert summary["mean_gospa"] == pytest.approx(sim.gospa[..., 0].mean(), rel=1e-5)
    assert summary["gospa_cutoff_m"] == cfg.gmphd.gospa_cutoff_m
    in_air = [[t["in_air"] for t in r["targets"]] for r in rec.records]
    assert in_air == sim.target_present[0].tolist()
    write_mission_csv(rec.records, tmp_path / "telemetry.csv")
    with (tmp_path / "telemetry.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    np.testing.assert_allclose([float(r["gospa_m"]) for r in rows], sim.gospa[0, :, 0], rtol=1e-5)
    assert {r["false_tracks"] for r in rows} <= {str(n) for n in range(5)}
