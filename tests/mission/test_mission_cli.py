"""``swarm-isac mission`` and ``swarm-isac sim`` from the command line."""

from __future__ import annotations

import json

import pytest

from swarm_isac.cli import main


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
