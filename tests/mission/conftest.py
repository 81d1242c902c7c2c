"""Fixtures of the mission tests: ``copters``, two ArduCopter SITL copters (opt-in)."""

from __future__ import annotations

import pytest

from tests.mission.ardupilot_sitl import BOOT_S, HOMES, Copter, free_instances


@pytest.fixture
def copters(tmp_path):
    started: list[Copter] = []
    try:
        for n, instance in enumerate(free_instances(len(HOMES))):
            started.append(Copter(instance, n + 1, HOMES[n], tmp_path / f"copter{n + 1}"))
        for copter in started:
            copter.wait_listening(BOOT_S)
        yield started
    finally:
        for copter in started:
            copter.stop()
