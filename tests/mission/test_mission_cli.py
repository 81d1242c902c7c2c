"""``swarm-isac mission`` and ``swarm-isac sim`` from the command line."""

from __future__ import annotations

import json
import shutil

import pytest
import yaml

from swarm_isac import policies
from swarm_isac.cli import main
from swarm_isac.config import load_config
from swarm_isac.policies import shipped as shipped_module
from swarm_isac.policies.shipped import FALLBACK_POLICY, SHIPPED_DIR, default_policy
from tests.mission.helpers import mission_system


def test_kinematic_mission_cli(tmp_path, capsys):
    code = main([
        "mission", "--link", "kinematic", "--vehicle", "kinematic", "--vehicle", "kinematic",
        "--policy", "hover-zf", "--slots", "6", "--time-scale", "10000", "--out", str(tmp_path),
        "--json",
    ])  # fmt: skip
    out = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(out[-1])
    assert code == 0 and summary["state"] == "completed" and summary["slots_flown"] == 6
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    rows = (tmp_path / "telemetry.csv").read_text().strip().splitlines()
    assert len(rows) == 7 and rows[0].startswith("slot,time_s,pcrb_trace")


def test_an_any_target_mission_draws_its_target_from_its_seed(tmp_path, capsys):
    """scenario any-target: the target's start comes from the mission's seed (as in
    simulate), and the default policy is one trained for any geometry, else the planner."""
    from swarm_isac.env import IsacCore

    argv = [*KINEMATIC, "--scenario", "any-target", "--seed", "3"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    cfg = load_config(None, ["n_uavs=2", "slots=3"], scenario="any-target")
    flown = mission_system("any-target")
    assert summary["scenario"] == "any-target" and summary["policy"] == default_policy(flown)
    header, first = (tmp_path / "telemetry.csv").read_text().splitlines()[:2]
    row = dict(zip(header.split(","), first.split(","), strict=True))
    truth = IsacCore(cfg, batch=1, seed=3).truth_path[0, 1, 0]  # slot 1
    assert float(row["target_x_m"]) == pytest.approx(truth[0], abs=1e-6)
    assert float(row["target_y_m"]) == pytest.approx(truth[1], abs=1e-6)


BASE = ["mission", "--link", "kinematic", "--vehicle", "k", "--policy", "hover-zf"]


def test_mission_cli_bad_flag_names_it(capsys):
    with pytest.raises(SystemExit):
        main([*BASE, "--time-scale", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert "--time-scale" in err[-1] and "must be a number > 0" in err[-1]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [(["--policy", "nope"], "policy"), (["--set", "max_speed_mps=-2"], "max_speed_mps")],
)
def test_mission_cli_bad_input_is_one_line(argv, needle, capsys, tmp_path):
    assert main([*BASE, "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and err[0].startswith("swarm-isac: error:")


def test_mission_cli_names_every_malformed_connection_before_opening_any(capsys, tmp_path):
    argv = ["mission", "--vehicle", "udpout:127.0.0.1:14550", "--vehicle", "udp:localhost",
            "--vehicle", "tcp:127.0.0.1:70000", "--target-vehicle", "bogus",
            "--out", str(tmp_path / "out")]  # fmt: skip
    assert main(argv) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith("swarm-isac: error: --vehicle: 'udp:localhost' is not a connection")
    assert "it should look like udpin:HOST:PORT, udpout:HOST:PORT" in err
    assert "--vehicle: port 70000 is outside the allowed range 1..65535" in err
    assert "--target-vehicle: 'bogus' is not a connection string" in err
    assert "(?:" not in err and not (tmp_path / "out").exists()


def test_the_mission_keeps_the_geofence_it_is_given_and_refuses_one_its_target_is_outside(
    tmp_path, capsys
):
    box = "--geofence=-100,-100,0,100,100,80"
    argv = [*BASE, "--vehicle", "k", box, "--slots", "4", "--time-scale", "10000", "--json",
            "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (summary["geofence_min_m"], summary["geofence_max_m"]) == ([-100, -100, 0],
                                                                      [100, 100, 80])  # fmt: skip
    assert main([*BASE, "--geofence=-50,-50,0,50,50,100", "--out", str(tmp_path)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err == (
        "swarm-isac: error: config.target_start_position_m: the target must start inside the "
        "geofence (-50, -50, 0) .. (50, 50, 100) m, got (60, 0, 60)"
    )
    with pytest.raises(SystemExit):
        main([*BASE, "--geofence", "1,2,3"])
    assert "expected XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (m, six numbers)" in capsys.readouterr().err


KINEMATIC = ["mission", "--link", "kinematic", "--vehicle", "k", "--vehicle", "k",
             "--slots", "3", "--time-scale", "10000", "--json"]  # fmt: skip


def test_without_a_policy_the_mission_flies_the_shipped_default_of_its_scenario(tmp_path, capsys):
    assert main([*KINEMATIC, "--scenario", "far-target", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    best = default_policy(mission_system("far-target"))  # the arducopter vehicles it flies
    assert (summary["policy"], summary["scenario"]) == (best, "far-target")
    # the paper's ideal vehicles have their own default: the far-target policy trained there
    assert default_policy(load_config(scenario="far-target")) == "res-happo-far-target-n2"
    assert best != "res-happo-far-target-n2"  # flying ArduCopter, the planner beats it
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["scenario"] == "far-target"
    assert config["target_start_position_m"] == [200.0, 0.0, 80.0]


def test_without_a_policy_the_mission_flies_the_best_shipped_one(tmp_path, capsys, monkeypatch):
    """A shipped policy whose evaluation beats its baselines becomes the default."""
    shipped = tmp_path / "shipped"
    winner = shipped / "winner-n2"
    shutil.copytree(SHIPPED_DIR / "nqr-n2", winner)
    manifest = json.loads((winner / "manifest.json").read_text())
    manifest["evaluation"] = {
        "policy": {"mean_pcrb_trace": 0.05, "violation_rate": 0.0},
        "baselines": {"hover-zf": {"mean_pcrb_trace": 0.07, "violation_rate": 0.00125}},
    }
    manifest["flight_evaluations"] = {"arducopter": manifest["evaluation"]}  # the mission's
    (winner / "manifest.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(shipped_module, "SHIPPED_DIR", shipped)
    monkeypatch.setattr(policies, "SHIPPED_DIR", shipped)
    monkeypatch.chdir(tmp_path)  # no policies/ folder in the working directory
    assert main([*KINEMATIC, "--out", str(tmp_path / "paper")]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["policy"] == "winner-n2"
    assert main([*KINEMATIC, "--scenario", "far-target", "--out", str(tmp_path / "far")]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["policy"] == FALLBACK_POLICY


def test_the_cli_mission_flies_the_link_s_vehicle_and_standoff_unless_told_otherwise(
    tmp_path, capsys
):
    """The mission's flight defaults (the link's autopilot response, lead targets, the 20 m
    standoff) hold on the command line as through the API; --set overrides them."""
    assert main([*KINEMATIC, "--policy", "hover-zf", "--out", str(tmp_path / "a")]) == 0
    flown = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (flown["vehicle_response"], flown["min_target_standoff_m"]) == ("arducopter", 20.0)
    assert yaml.safe_load((tmp_path / "a" / "config.yaml").read_text())["waypoint_command"] == (
        "lead"
    )
    argv = [*KINEMATIC, "--policy", "hover-zf", "--set", "vehicle_response=ideal",
            "--set", "min_target_standoff_m=5", "--out", str(tmp_path / "b")]  # fmt: skip
    assert main(argv) == 0
    told = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (told["vehicle_response"], told["min_target_standoff_m"]) == ("ideal", 5.0)


def test_a_second_ctrl_c_writes_what_was_flown_without_waiting_for_the_landing(
    stub_swarm, tmp_path
):
    """Ctrl-C once: the vehicles are told to return and land, and the command waits for it.
    Ctrl-C again: it stops waiting, writes telemetry.csv and summary.json as they stand (the
    mission returning), and exits; the vehicles fly on home without it."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    swarm = stub_swarm(2, speedup=10)
    out = tmp_path / "mission"
    argv = [sys.executable, "-c", "from swarm_isac.cli import main; raise SystemExit(main())",
            "mission", *(a for c in swarm.connection_strings for a in ("--vehicle", c)),
            "--policy", "hover-zf", "--slots", "200", "--time-scale", "10", "--out",
            str(out)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(argv, env=env, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, restore_signals=True)  # fmt: skip
    lines: list[str] = []

    def wait_for(text: str) -> None:
        deadline = time.monotonic() + 90
        while not any(text in line for line in lines):
            assert proc.poll() is None and time.monotonic() < deadline, lines
            lines.append(proc.stderr.readline())

    wait_for("slot 20/200")  # a line every 20 slots of 0.1 s: 18 s of tracking still to go
    proc.send_signal(signal.SIGINT)
    wait_for("[returning] interrupted by the operator (Ctrl-C)")
    proc.send_signal(signal.SIGINT)
    rest, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert "second Ctrl-C: not waiting for the landing" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["state"] == "returning" and 20 <= summary["slots_flown"] < 200
    rows = (out / "telemetry.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + summary["slots_flown"]
    assert "mission returning" in rest


def test_an_intruders_mission_reports_its_gospa(tmp_path, capsys):
    argv = ["mission", "--link", "kinematic", *["--vehicle", "k"] * 4, "--scenario", "intruders",
            "--policy", "search-zf", "--slots", "8", "--time-scale", "10000", "--out",
            str(tmp_path), "--json"]  # fmt: skip
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    gospa = [line for line in lines if line.startswith("GOSPA (c = 20 m): mean ")]
    assert gospa == [
        f"GOSPA (c = 20 m): mean {summary['mean_gospa']:.4g} m, false tracks per slot "
        f"{summary['false_tracks_per_slot']:.3g}, label switches {summary['label_switches']}"
    ]
    header = (tmp_path / "telemetry.csv").read_text().splitlines()[0].split(",")
    assert header[-6:] == ["gospa_m", "gospa_localisation", "gospa_missed", "gospa_false",
                           "false_tracks", "label_switches"]  # fmt: skip
