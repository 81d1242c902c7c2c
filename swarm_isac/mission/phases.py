"""What the runner's preflight, take-off and return need besides the vehicles themselves:
the readiness line, the timeouts that follow the vehicles' speeds, the take-off retry
schedule, and running one blocking call per vehicle at once.

Timeouts are mission time: ``MARGIN`` times the vehicle's own estimate (``FlightSpeeds``)
plus ``SLACK_S``, the slowest vehicle's; the runner divides by the time scale.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence

import numpy as np

from swarm_isac.mission.links.base import FlightSpeeds

MARGIN, SLACK_S = 1.5, 10.0
TAKEOFF_RETRY_S = (0.5, 0.5, 0.5, 0.5, 1.0, 2.0)  # wall s before each new take-off attempt


def waiting_line(missing: Sequence[list[str]], names: Sequence[str] | None = None) -> str:
    """What is missing, grouped by item, from each vehicle's ``missing()``: "EKF origin:
    vehicles 0, 1; pre-arm checks (PreArm: ...): vehicle 2"; with ``names`` (one per
    vehicle) each vehicle is named "vehicle I (NAME)"."""
    groups: dict[str, list[int]] = {}
    for i, items in enumerate(missing):
        for item in items:
            groups.setdefault(item, []).append(i)
    parts = []
    for item, ids in groups.items():
        who = [f"vehicle {i} ({names[i]})" if names else str(i) for i in ids]
        prefix = "" if names else ("vehicle " if len(ids) == 1 else "vehicles ")
        parts.append(f"{item}: {prefix}{', '.join(who)}")
    return "; ".join(parts)


def climb_timeout_s(speeds: Sequence[FlightSpeeds], heights_m: np.ndarray) -> float:
    """Mission s for every vehicle to climb its height (N,) m."""
    return max(MARGIN * s.climb_s(h) for s, h in zip(speeds, heights_m, strict=True)) + SLACK_S


def transit_timeout_s(
    speeds: Sequence[FlightSpeeds], distances_m: np.ndarray, filter_speed_mps: float
) -> float:
    """Mission s to fly distances (N,) m at the vehicle's or the safety filter's speed."""
    return (
        max(
            MARGIN * (d / min(s.horizontal_mps, filter_speed_mps) + s.settle_s)
            for s, d in zip(speeds, distances_m, strict=True)
        )
        + SLACK_S
    )


def return_timeout_s(
    speeds: Sequence[FlightSpeeds], heights_m: np.ndarray, distances_m: np.ndarray
) -> float:
    """Mission s to return and land from heights (N,) m above home, distances (N,) m away."""
    legs = zip(speeds, heights_m, distances_m, strict=True)
    return max(MARGIN * s.return_s(h, d) for s, h, d in legs) + SLACK_S


def run_each(
    call: Callable[[int], None], n: int, wait: Callable[[float], None], name: str
) -> dict[int, Exception]:
    """``call(i)`` for i in 0..n-1 at once, one thread each; ``wait(s)`` between looks
    (it may raise, e.g. on abort: the threads go on and end by themselves). The errors
    raised, by vehicle."""
    errors: dict[int, Exception] = {}

    def one(i: int) -> None:
        try:
            call(i)
        except Exception as err:  # noqa: BLE001 -- handed back to the mission thread
            errors[i] = err

    threads = [threading.Thread(target=one, args=(i,), name=f"{name} {i}", daemon=True)
               for i in range(n)]  # fmt: skip
    for thread in threads:
        thread.start()
    while any(thread.is_alive() for thread in threads):
        wait(0.05)
    return errors
