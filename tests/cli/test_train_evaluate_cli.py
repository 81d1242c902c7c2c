"""`swarm-isac train` and `evaluate` end to end, and their one-line errors."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from swarm_isac.cli import main
from tests.markers import CPU_BOUND

pytestmark = CPU_BOUND

ROOT = Path(__file__).resolve().parents[2]

FAST = ["--set", "slots=4", "--hp", "hidden_sizes=[16]", "--hp", "n_envs=2", "--no-progress"]


def test_train_resume_evaluate(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--method", "c-happo", "--episodes", "2", "--out", str(out), *FAST]) == 0
    assert (out / "checkpoint.pt").is_file() and (out / "metrics.csv").is_file()
    args = ["train", "--method", "c-happo", "--episodes", "3", "--out", str(out)]
    assert main([*args, "--resume", "--no-progress"]) == 0
    capsys.readouterr()
    ev = ["evaluate", "--policy", str(out / "checkpoint.pt"), "--episodes", "2", "--json"]
    assert main([*ev, "--out", str(tmp_path / "ev"), "--no-plots"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["slots"] == 4 and summary["episodes"] == 2
    assert set(summary) == set(json.loads((tmp_path / "ev" / "summary.json").read_text()))


def test_evaluate_baseline_same_keys_as_simulate(tmp_path):
    base = ["--policy", "hover-zf", "--episodes", "2", "--set", "slots=3", "--no-plots"]
    assert main(["evaluate", *base, "--out", str(tmp_path / "e")]) == 0
    assert main(["simulate", *base, "--out", str(tmp_path / "s")]) == 0
    e = json.loads((tmp_path / "e" / "summary.json").read_text())
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert e == s


def test_errors_are_one_line_exit_2(tmp_path, capsys):
    assert main(["evaluate", "--policy", "nope"]) == 2
    assert main(["train", "--hp", "lr=0", "--out", str(tmp_path / "x")]) == 2
    assert main(["train", "--resume", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("swarm-isac: error: ") for line in err)
    assert "lr" in err[1] and "greater than 0" in err[1]


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_leaves_a_resumable_checkpoint(tmp_path, stop):
    """Ctrl-C, or a scheduler's SIGTERM, mid-run: the episode finishes, a checkpoint is
    written, exit 130; --resume then carries on from it."""
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cli = [sys.executable, "-c", "from swarm_isac.cli import main; raise SystemExit(main())"]
    train = [*cli, "train", "--method", "c-happo", "--out", str(out), "--no-progress"]
    proc = subprocess.Popen([*train, *FAST, "--episodes", "100000"], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    metrics = out / "metrics.csv"
    deadline = time.monotonic() + 120
    while not (metrics.exists() and metrics.read_text().count("\n") >= 3):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(stop)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    done = metrics.read_text().count("\n") - 1
    assert f"interrupted after episode {done}; checkpoint written" in err
    resumed = subprocess.run([*train, "--episodes", str(done + 2), "--resume"], env=env,
                             capture_output=True, text=True, timeout=120)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert metrics.read_text().count("\n") - 1 == done + 2


def test_evaluate_keeps_a_learned_policys_system_unless_a_scenario_is_given(tmp_path, capsys):
    base = ["evaluate", "--policy", "nqr-n2", "--episodes", "1", "--set", "slots=2", "--no-plots"]
    assert main([*base, "--out", str(tmp_path / "trained")]) == 0
    assert main([*base, "--scenario", "far-target", "--out", str(tmp_path / "far")]) == 0
    for run, scenario, target in [
        ("trained", "paper", [60.0, 0.0, 60.0]),
        ("far", "far-target", [200.0, 0.0, 80.0]),
    ]:
        summary = json.loads((tmp_path / run / "summary.json").read_text())
        config = yaml.safe_load((tmp_path / run / "config.yaml").read_text())
        assert summary["scenario"] == config["scenario"] == scenario
        assert config["target_start_position_m"] == target and config["slots"] == 2


def test_evaluate_adopts_the_policys_n_and_says_its_trained_geometry(tmp_path, capsys):
    base = ["evaluate", "--policy", "res-happo-paper-n4", "--episodes", "2", "--no-plots"]
    out = tmp_path / "far"
    assert main([*base, "--scenario", "far-target", "--set", "slots=2", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "was trained for one geometry: the target from [60.0, 0.0, 60.0] m" in err
    assert "evaluating on one geometry: the target from [200.0, 0.0, 80.0] m" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_uavs"] == 4 and summary["scenario"] == "far-target"
    assert summary["trained_geometry"]["scenario"] == "paper"
    # on the family: N adopted, the spread over geometries reported
    fam = tmp_path / "family"
    assert main([*base, "--scenario", "any-target", "--set", "slots=3", "--out", str(fam)]) == 0
    summary = json.loads((fam / "summary.json").read_text())
    assert summary["n_uavs"] == 4 and len(summary["family"]["per_episode_violation_rate"]) == 2
    assert "worst decile" in capsys.readouterr().out
    # an N that is asked for still wins, and the policy then refuses it
    assert main([*base, "--scenario", "paper", "--set", "n_uavs=2", "--out", str(fam)]) == 2
    assert "trained for (n_uavs, targets, mx, my) = (4, 1, 8, 8)" in capsys.readouterr().err


def test_resume_refuses_a_scenario(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--episodes", "1", "--out", str(out), *FAST]) == 0
    capsys.readouterr()
    args = ["train", "--episodes", "2", "--out", str(out), "--resume", "--no-progress"]
    assert main([*args, "--scenario", "paper"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "drop --scenario/--config/--set/--hp" in err[0]
    assert (out / "metrics.csv").read_text().count("\n") == 2  # header and episode 1 only
