"""Fixtures: a fresh service per test (real uvicorn, real SQLite file, real stub vehicles)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.api.live_service import ServiceProcess


@pytest.fixture
def service(tmp_path: Path) -> Iterator[ServiceProcess]:
    svc = ServiceProcess(tmp_path / "data").start()
    yield svc
    svc.stop()


@pytest.fixture
def client(service: ServiceProcess) -> Iterator[httpx.Client]:
    with service.client() as c:
        yield c


@pytest.fixture(scope="module")
def shared_service(tmp_path_factory) -> Iterator[ServiceProcess]:
    """One service for a module whose tests launch nothing (or clean up what they launch).
    Its policies folder holds one trained policy, ``trained-n4``, for N = 4."""
    root = tmp_path_factory.mktemp("shared")
    manifest = {
        "system_config": {"n_uavs": 4},
        "seed": 0,
        "evaluation": {"policy": {"mean_pcrb_trace": 1.0}},
    }
    (root / "policies" / "trained-n4").mkdir(parents=True)
    (root / "policies" / "trained-n4" / "manifest.json").write_text(json.dumps(manifest))
    svc = ServiceProcess(root / "data", SWARM_ISAC_POLICIES_DIR=str(root / "policies")).start()
    yield svc
    svc.stop()
