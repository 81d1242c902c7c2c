"""Schemathesis over the service's OpenAPI schema, every check, against a real service.

The run is the fuzzer's command line as an operator would type it (``schemathesis run
URL/openapi.json --checks all``): its examples, coverage, fuzzing and stateful phases,
bounded by ``FUZZ_EXAMPLES`` cases per operation and a fixed seed (override both with
``SWARM_ISAC_FUZZ_EXAMPLES`` and ``SWARM_ISAC_FUZZ_SEED``), against ``swarm-isac serve`` on
loopback. Its hooks (``tests/api/fuzz_hooks.py``) map every vehicle and forward address onto
127.0.0.1 and accept the 422 of the cross-field rules that the schema can only state in
words. One mission may fly at a time (the rest get 409), so the run launches only a bounded
number of stub vehicles."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import httpx
import pytest

from tests.api.live_service import REPO_ROOT, TOKEN, ServiceProcess

pytestmark = pytest.mark.slow  # schemathesis with every check

FUZZ_EXAMPLES = int(os.environ.get("SWARM_ISAC_FUZZ_EXAMPLES", "25"))
FUZZ_SEED = int(os.environ.get("SWARM_ISAC_FUZZ_SEED", "1"))
# A guard against a hang. 50 examples took 327 s alone on a 2-core machine and over 600 s
# in CI beside the rest of the suite; 20 took 150 s alone.
FUZZ_TIMEOUT_S = 900


@pytest.fixture(scope="module")
def fuzzed_service(tmp_path_factory):
    svc = ServiceProcess(
        tmp_path_factory.mktemp("fuzz") / "data",
        SWARM_ISAC_MAX_RUNNING_MISSIONS="1",
        SWARM_ISAC_SHUTDOWN_TIMEOUT_S="5",
    ).start()
    with svc.client() as client:  # one real mission, so that the mission routes find one
        client.post(
            "/missions",
            json={
                "policy": "hover-zf",
                "vehicles": {"stub": 1},
                "slots": 5,
                "time_scale": 50,
                "link": "kinematic",
            },
        )
    yield svc
    svc.stop()


@pytest.mark.timeout(FUZZ_TIMEOUT_S + 60)  # the run's own limit speaks first
def test_the_fuzzer_with_every_check_finds_nothing(fuzzed_service, tmp_path):
    schema_url = f"{fuzzed_service.base_url}/openapi.json"
    paths = httpx.get(schema_url).json()["paths"]
    assert sum(len(operations) for operations in paths.values()) >= 8
    env = {
        **os.environ,
        "PYTHONPATH": str(REPO_ROOT),
        "SCHEMATHESIS_HOOKS": "tests.api.fuzz_hooks",
        "NO_COLOR": "1",
    }
    command = [
        sys.executable,
        "-m",
        "schemathesis.cli",
        "run",
        schema_url,
        "--checks",
        "all",
        "--phases",
        "examples,coverage,fuzzing,stateful",
        "--header",
        f"Authorization: Bearer {TOKEN}",
        "--max-examples",
        str(FUZZ_EXAMPLES),
        "--seed",
        str(FUZZ_SEED),
        "--continue-on-failure",
        "--request-timeout",
        "30",
        "--workers",
        "1",
    ]
    run = subprocess.run(
        command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=FUZZ_TIMEOUT_S
    )
    report = run.stdout + run.stderr
    assert run.returncode == 0, report
    tested = re.search(r"Tested: (\d+)", report)
    assert tested and int(tested.group(1)) >= 8, report
    for phase in ("Examples", "Coverage", "Fuzzing", "Stateful"):
        assert re.search(rf"✅ {phase}\b", report), report
