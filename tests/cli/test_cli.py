"""The CLI as a user runs it: a real subprocess of the installed ``swarm-isac``."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from swarm_isac.config import SystemConfig, load_config
from swarm_isac.isac import steering_vector
from swarm_isac.policies import default_policy


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "swarm_isac", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_help_lists_commands():
    out = cli("--help")
    assert out.returncode == 0
    for cmd in ("simulate", "replay", "config"):
        assert cmd in out.stdout


def test_config_show_with_overrides():
    out = cli("config", "show", "--set", "n_uavs=3", "--set", "gamma_min_db=7")
    assert out.returncode == 0
    assert "n_uavs: 3" in out.stdout and "gamma_min_db: 7" in out.stdout


@pytest.mark.parametrize(
    ("sets", "needle"),
    [("n_uavs=0", "n_uavs"), ("power_w=-1", "power_w"), ("nope=1", "nope: unknown key")],
)
def test_config_errors_exit_2_with_one_line(sets, needle):
    out = cli("config", "show", "--set", sets)
    assert out.returncode == 2
    assert needle in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_simulate_writes_csv_summary_and_plots(tmp_path):
    out = cli(
        "simulate",
        "--policy",
        "hover-zf",
        "--episodes",
        "3",
        "--seed",
        "1",
        "--out",
        str(tmp_path),
        "--json",
        "--set",
        "slots=8",
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary == json.loads((tmp_path / "summary.json").read_text())
    assert summary["episodes"] == 3 and summary["policy"] == "hover-zf"
    lo, hi = summary["mean_pcrb_trace_ci95"]
    assert lo <= summary["mean_pcrb_trace"] <= hi
    rows = (tmp_path / "slots.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 3 * 8 and rows[0].startswith("episode,slot,pcrb_trace")
    for png in ("trajectories_3d.png", "pcrb_trace.png", "comm_sinr.png"):
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


def test_simulate_unknown_policy_exits_2(tmp_path):
    out = cli("simulate", "--policy", "nope", "--out", str(tmp_path))
    assert out.returncode == 2 and "unknown name 'nope'" in out.stderr


def test_simulate_records_the_scenario(tmp_path):
    out = cli("simulate", "--scenario", "far-target", "--episodes", "1", "--out", str(tmp_path),
              "--no-plots", "--json", "--set", "slots=3", "--set", "power_w=4")  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"] == "far-target"
    config = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert config["scenario"] == "far-target" and config["power_w"] == 4
    assert config["target_start_position_m"] == [200.0, 0.0, 80.0]


@pytest.mark.parametrize("command", ["simulate", "evaluate"])
@pytest.mark.parametrize("scenario", ["paper", "far-target"])
def test_without_a_policy_every_command_flies_the_default_for_its_system(
    tmp_path, command, scenario
):
    """simulate and evaluate pick as missions and the API do (``default_policy``), say so,
    and name it in --help; here the planner on the paper's geometry and the shipped
    far-target policy on its own (both with the paper's vehicles)."""
    expected = default_policy(load_config(None, [], scenario=scenario))
    out = cli(command, "--scenario", scenario, "--episodes", "1", "--out", str(tmp_path),
              "--no-plots", "--json", "--set", "slots=3")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert f"no --policy: {expected}, the default for this system" in out.stderr
    assert json.loads((tmp_path / "summary.json").read_text())["policy"] == expected
    help_text = " ".join(cli(command, "--help").stdout.split())  # as wrapped for the terminal
    assert "default (the rule of every command and of the API)" in help_text


@pytest.mark.parametrize("command", ["simulate", "evaluate", "train", "mission", "config show"])
def test_unknown_scenario_exits_2_with_one_line_naming_the_known_ones(tmp_path, command):
    extra = {"evaluate": ["--policy", "hover-zf"], "mission": ["--vehicle", "k"],
             "train": ["--out", str(tmp_path / "run")]}.get(command, [])  # fmt: skip
    out = cli(*command.split(), *extra, "--scenario", "nowhere", cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.splitlines() == [
        "swarm-isac: error: scenario: unknown name 'nowhere' (known: any-target, far-target, "
        "intruders, paper, turning-target, two-targets)"
    ]
    assert list(tmp_path.iterdir()) == []  # nothing was run or written


@pytest.mark.parametrize("command", ["simulate", "evaluate", "train", "mission", "config show"])
def test_help_names_the_scenarios(command):
    out = cli(*command.split(), "--help")
    assert out.returncode == 0
    text = " ".join(out.stdout.split()).replace("- ", "-")  # argparse wraps at hyphens
    assert "--scenario NAME" in text
    assert "any-target, far-target, intruders, paper, turning-target" in text


def replay_input(slots=5, n=2, fading="los", evaluate_at="true", seed=0):
    cfg = SystemConfig()
    pos = cfg.uav_positions0[:n]
    target = steering_vector(np.array([60.0, 0, 60]), np.zeros(3), 8, 8)
    beams = np.zeros((64, n + 1), complex)
    beams[:, -1] = target
    beams[:, :n] = 0.1 * steering_vector(pos, np.zeros(3), 8, 8).T
    one = {
        "uav_positions": pos.tolist(),
        "beams": {"re": beams.real.tolist(), "im": beams.imag.tolist()},
    }
    return {
        "fading": fading,
        "evaluate_at": evaluate_at,
        "measurement_seed": seed,
        "slots": [one] * slots,
    }


def test_replay_is_deterministic_for_los_and_true_state(tmp_path):
    results = []
    for seed in (0, 1):
        path = tmp_path / f"in{seed}.json"
        path.write_text(json.dumps(replay_input(seed=seed)))
        out = cli("replay", str(path), "--out", str(tmp_path / f"out{seed}.json"))
        assert out.returncode == 0, out.stderr
        results.append(json.loads((tmp_path / f"out{seed}.json").read_text()))
    assert results[0] == results[1]
    assert len(results[0]["slots"]) == 5
    first = results[0]["slots"][0]
    assert set(first) == {
        "sinr_bs_sensing",
        "sinr_uav_sensing",
        "sinr_comm",
        "crb_fused",
        "pcrb_trace",
    }
    assert len(first["sinr_comm"]) == 2 and len(first["crb_fused"]) == 4


def test_replay_with_fading_seed_is_reproducible_and_differs_from_los(tmp_path):
    data = replay_input(fading={"seed": 7}, evaluate_at="predicted")
    path = tmp_path / "in.json"
    path.write_text(json.dumps(data))
    a, b = (json.loads(cli("replay", str(path)).stdout) for _ in range(2))
    assert a == b
    path.write_text(json.dumps(replay_input(evaluate_at="predicted")))
    los = json.loads(cli("replay", str(path)).stdout)
    assert a["slots"][0]["sinr_comm"] != los["slots"][0]["sinr_comm"]


def bad(mutate):
    data = replay_input()
    mutate(data)
    return data


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (bad(lambda d: d["slots"][0]["beams"]["re"].pop()), "slots[0].beams.re (M x (N+1))"),
        (
            bad(
                lambda d: d["slots"].__setitem__(
                    1, {**d["slots"][1], "uav_positions": [[30, 10, 70]]}
                )
            ),
            "N mismatch",
        ),
        (bad(lambda d: d["slots"][0]["beams"]["im"][0].__setitem__(0, float("nan"))), "finite"),
        (bad(lambda d: d.pop("slots")), "slots: Field required"),
        (bad(lambda d: d["slots"][0]["beams"].pop("im")), "slots.0.beams.im: Field required"),
        (bad(lambda d: d.update(evaluate_at="later")), "evaluate_at"),
    ],
)
def test_replay_bad_input_one_error_line_exit_2(tmp_path, data, needle):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    out = cli("replay", str(path))
    assert out.returncode == 2, out.stdout
    assert needle in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_replay_not_json(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{nope")
    out = cli("replay", str(path))
    assert out.returncode == 2 and "not valid JSON" in out.stderr


def test_trackers_writes_the_table_csv_and_plot(tmp_path):
    out = cli(
        "trackers",
        "--cases",
        "turning",
        "--trackers",
        "ekf",
        "imm",
        "--episodes",
        "2",
        "--out",
        str(tmp_path),
    )
    assert out.returncode == 0, out.stderr
    table = (tmp_path / "trackers.md").read_text()
    assert "| turning | ekf |" in table and "| turning | imm |" in table
    rows = (tmp_path / "trackers.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("case,tracker,policy")
    assert (tmp_path / "rmse_by_slot.png").stat().st_size > 1000
    assert "position RMSE" in out.stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--cases", "spiral"], "--cases: unknown case 'spiral'"),
        (["--trackers", "ukf"], "--trackers: unknown tracker 'ukf'"),
        (["--policy", "c-happo"], "--policy: 'c-happo' is not a baseline"),
    ],
)
def test_trackers_bad_input_one_line_exit_2(tmp_path, args, needle):
    out = cli("trackers", *args, "--out", str(tmp_path))
    assert out.returncode == 2 and needle in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_simulate_with_the_imm_on_a_turning_target_says_how_it_tracked(tmp_path):
    out = cli(
        "simulate",
        "--scenario",
        "turning-target",
        "--set",
        "tracker=imm",
        "--episodes",
        "2",
        "--no-plots",
        "--out",
        str(tmp_path),
        "--json",
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["tracker"] == "imm" and summary["target_motion"] == "coordinated_turn"
    assert 0 < summary["position_rmse_m"] < 1.0 and summary["position_nees_mean"] > 0
    assert "tracker imm on coordinated_turn motion: position RMSE" in out.stdout


def test_simulate_says_what_to_do_about_an_inconsistent_tracker(tmp_path):
    """The NEES line carries ``tracking.consistency.nees_advice`` of the run's own NEES."""
    from swarm_isac.tracking.consistency import nees_advice

    args = ["simulate", "--policy", "approach-zf", "--episodes", "4", "--no-plots", "--json"]
    out = cli(*args, "--out", str(tmp_path), "--set", "slots=40")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    line = next(row for row in out.stdout.splitlines() if "position NEES" in row)
    advice = nees_advice(summary["position_nees_mean"], load_config(tmp_path / "config.yaml"))
    assert line.endswith(advice) and "consider ekf_iterations: 3" in advice
    config_set = ("--set", "slots=40", "--set", "ekf_iterations=3")
    out = cli(*args, "--out", str(tmp_path / "iekf"), *config_set)
    assert out.stdout.count("its covariance is consistent") == 1, out.stdout
