"""``--target`` on the command line: two targets simulated, per-target columns, clear errors."""

from __future__ import annotations

import csv
import json

import pytest

from tests.cli.test_cli import cli


def test_simulate_with_the_gospa_objective_says_what_rho_is(tmp_path):
    out = cli(
        "simulate", "--policy", "search-zf", "--scenario", "intruders", "--set",
        "objective=gospa", "--set", "slots=8", "--episodes", "1", "--no-plots", "--out",
        str(tmp_path), "--json",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["objective"] == "gospa"
    assert "search-zf: mean rho (objective gospa) " in out.stdout
    assert "4 target slots, rho = the tracked targets' trace(PCRB) plus GOSPA's" in out.stdout
    # nothing is confirmed in slot 1: rho is GOSPA's missed part, c^2 / 2 per target in the air
    with (tmp_path / "slots.csv").open() as fh:
        first = next(csv.DictReader(fh))
    assert float(first["pcrb_trace"]) == pytest.approx(float(first["gospa_missed"]))


def test_simulate_two_targets_from_the_command_line(tmp_path):
    out = cli(
        "simulate", "--policy", "hover-zf", "--target", "60,0,60,-1,1,-1",
        "--target=-40,110,80,1,-0.5,0", "--set", "n_uavs=3", "--set", "slots=20",
        "--episodes", "2", "--no-plots", "--out", str(tmp_path), "--json",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["n_targets"] == 2 and summary["objective"] == "sum"
    assert "2 targets, rho = sum of their trace(PCRB): " in out.stdout
    near, far = summary["per_target_mean_pcrb_trace"]
    assert near < far and summary["mean_pcrb_trace"] == pytest.approx(near + far)
    with (tmp_path / "slots.csv").open() as fh:
        row = next(csv.DictReader(fh))
    assert float(row["target_x_m_t1"]) == pytest.approx(-39.0)  # slot 1: x0 + vx
    assert float(row["pcrb_trace"]) == pytest.approx(
        float(row["pcrb_trace_t0"]) + float(row["pcrb_trace_t1"])
    )


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--target", "1,2"], "argument --target: expected X,Y,Z (m) or X,Y,Z,VX,VY,VZ"),
        (
            ["--target", "60,0,60", "--set", "target_start_position_m=[1,2,3]"],
            "target_start_position_m: this configuration lists its targets",
        ),
        (
            ["--scenario", "any-target", "--target", "60,0,60"],
            "targets: a target_family draws one target per episode",
        ),
    ],
)
def test_bad_targets_are_one_line_errors(tmp_path, argv, needle):
    out = cli("simulate", *argv, "--episodes", "1", "--out", str(tmp_path / "run"))
    assert out.returncode == 2, out.stderr
    assert needle in out.stderr.strip().splitlines()[-1]  # the one error line, last
    assert "Traceback" not in out.stderr
