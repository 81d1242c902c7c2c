"""Mission helpers for tests that fly stub vehicles."""

from __future__ import annotations

import threading

from swarm_isac.mission.runner import MissionRunner
from swarm_isac.mission.spec import MissionSpec

SCALE = 50.0  # mission time scale = stub speedup: 50 slots of 1 s take 1 s of wall time


def mission_system(scenario: str = "paper", n: int = 2, link: str = "kinematic", **config):
    """The SystemConfig a mission flies (its link's vehicles, lead targets, the standoff)."""
    spec = MissionSpec(policy="mpc-zf", vehicles=["k"] * n, link=link, scenario=scenario,
                       slots=3, config=config)  # fmt: skip
    return spec.system_config()


def stub_spec(connections: list[str], link: str = "mavlink", **overrides) -> MissionSpec:
    base = {
        "policy": "hover-zf",
        "vehicles": connections,
        "link": link,
        "slots": 40,
        "time_scale": SCALE,
        "telemetry_rate_hz": 50.0,
        "position_tolerance_m": 0.05,
        "connect_timeout_s": 10.0,
    }
    return MissionSpec(**{**base, **overrides})


class Recorder:
    """MissionListener that keeps everything and can run a hook per slot."""

    def __init__(self, on_slot=None) -> None:
        self.states: list[tuple[str, str]] = []
        self.records: list[dict] = []
        self.hook = on_slot
        self.lock = threading.Lock()

    def on_state(self, state, reason):
        self.states.append((state.value, reason))

    def on_slot(self, record):
        self.records.append(record)
        if self.hook is not None:
            self.hook(record)


def fly(spec: MissionSpec, listener=None) -> dict:
    return MissionRunner(spec, listener).run()
