"""The wheel carries everything: every module, the scenarios and the shipped policies, which
load and act from an installed copy outside the repository, and reproduce their manifests'
held-out evaluation on its first two seeds."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests.markers import CPU_BOUND

pytestmark = [pytest.mark.slow, CPU_BOUND]  # builds and installs the wheel

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "swarm_isac", "sim", "api", "policies")  # Dockerfile's
DATA = ("policies/", "swarm_isac/data/", "api/dashboard/")

CHECK = """
import json
import swarm_isac, swarm_isac.policies as p
from swarm_isac.config import build_config, load_config, scenario_names
from swarm_isac.experiments.heldout import evaluate_heldout
from swarm_isac.experiments.rollout import rollout
acted, reproduced = {}, {}
for name in p.shipped_names():
    trained = p.load(name).cfg
    policy = p.load(name, build_config(trained.model_dump(), {"slots": 2}))
    records = rollout(policy, policy.cfg, 1, 0)
    acted[name] = float(records.pcrb_trace.mean())
    manifest = json.loads((p.SHIPPED_DIR / name / "manifest.json").read_text())
    ev = manifest["evaluation"]["policy"]
    sets = [f"n_uavs={manifest['n_uavs']}", *manifest["evaluation"].get("sets", [])]
    cfg = load_config(None, sets, scenario=manifest["scenario"])
    got = evaluate_heldout(name, cfg, ev["seed"][:2])["per_episode_pcrb_trace"]
    reproduced[name] = [got, ev["per_episode_pcrb_trace"][:2], cfg.vehicle_response]
print(json.dumps({"module": swarm_isac.__file__, "shipped": str(p.SHIPPED_DIR), "acted": acted,
                  "reproduced": reproduced,
                  "scenarios": scenario_names(),
                  "far": load_config(scenario="far-target").target_start_position_m}))
"""


def modules_and_data(root: Path) -> set[str]:
    """What the wheel must hold, as wheel paths: every module, the scenarios, the dashboard
    and the shipped policies (policies/ installs as swarm_isac_policies)."""
    wanted = set()
    for top in ("swarm_isac", "sim", "api", "policies"):
        for path in (root / top).rglob("*"):
            rel = path.relative_to(root).as_posix()
            if "__pycache__" in path.parts or not path.is_file():
                continue
            if path.suffix == ".py" or rel.startswith(DATA):
                wanted.add(rel.replace("policies/", "swarm_isac_policies/", 1)
                           if top == "policies" else rel)  # fmt: skip
    return wanted


def copy_sources(dest: Path) -> Path:
    """What the Dockerfile copies: the build leaves build/ and egg-info in its source tree."""
    dest.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, dest / name,
                            ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
        else:
            shutil.copy2(ROOT / name, dest / name)
    return dest


def run(*args: str | Path) -> str:
    out = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_the_wheel_installs_the_shipped_policies_and_they_act(tmp_path):
    src = copy_sources(tmp_path / "src")
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    run(*pip, "wheel", src, "--no-deps", "--no-build-isolation", "-w", tmp_path / "wheel")
    (wheel,) = (tmp_path / "wheel").glob("swarm_isac-*.whl")
    held = set(zipfile.ZipFile(wheel).namelist())
    assert modules_and_data(src) - held == set()
    assert {"swarm_isac_policies/nqr-n2/policy.pt", "swarm_isac/data/scenarios/paper.yaml"} <= held

    venv = tmp_path / "venv"  # a bare venv; the dependencies come from this interpreter's
    run(sys.executable, "-m", "venv", "--without-pip", venv)
    python = venv / "bin" / "python"
    run(*pip, "--python", python, "install", "--no-deps", "--no-index", wheel)
    purelib = Path(run(python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"))
    # plain path entries: the .pth files in them (this checkout's editable install) do not run
    (purelib / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH" and
           not k.startswith("SWARM_ISAC_")}  # fmt: skip
    out = subprocess.run([str(python), "-c", CHECK], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(result["module"]).is_relative_to(venv)  # the installed copy, not the checkout
    assert Path(result["shipped"]) == purelib / "swarm_isac_policies"
    on_disk = sorted(p.parent.name for p in (ROOT / "policies").glob("*/manifest.json"))
    assert sorted(result["acted"]) == on_disk and on_disk
    assert all(0 < trace < float("inf") for trace in result["acted"].values())
    assert sorted(result["reproduced"]) == on_disk
    for got, want, vehicles in result["reproduced"].values():
        # the same two episodes as in the manifest's 20, with float32 actors at another batch
        # size: the last bits of an action differ. With the paper's ideal vehicles that
        # stays under 1e-8; flying a response model with lead targets and the standoff
        # (res-happo-far-target-n2-arducopter) it grows to 2.4e-3 over 60 slots here.
        np.testing.assert_allclose(got, want, rtol=1e-4 if vehicles == "ideal" else 1e-2)
    assert result["scenarios"] == [
        "any-target", "far-target", "intruders", "paper", "turning-target", "two-targets"
    ]  # fmt: skip
    assert result["far"] == [200, 0, 80]
