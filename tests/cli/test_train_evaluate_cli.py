"""`swarm-isac train` and `evaluate` end to end, and their one-line errors."""

import json

from swarm_isac.cli import main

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
