"""In-process units: the fan-out hub (every subscriber gets every message in order; one that
cannot keep up loses messages, counted, never the final one), JSON conversion, and the
policy catalogue."""

from __future__ import annotations

import asyncio
import json
import math
import threading

import numpy as np

from api.catalogue import best_shipped_policy, list_policies
from api.missions import jsonable
from api.stream import CLOSED, Hub
from swarm_isac.config import load_config
from swarm_isac.policies import FALLBACK_POLICY


def drain(queue: asyncio.Queue) -> list:
    items = []
    while not queue.empty():
        items.append(queue.get_nowait())
    return items


def test_publish_from_threads_reaches_every_subscriber_in_order():
    drops = []
    hub = Hub(max_messages=1000, on_drop=lambda: drops.append(1))

    async def scenario():
        loop = asyncio.get_running_loop()
        hub.open(7)
        subs = [hub.subscribe(7, loop) for _ in range(5)]

        def mission_thread():
            for slot in range(1, 101):
                hub.publish(7, f"slot {slot}", slot=slot)
            hub.close(7, "final")

        worker = threading.Thread(target=mission_thread)
        worker.start()
        await asyncio.to_thread(worker.join)
        await asyncio.sleep(0.05)  # let the loop run the handed-over deliveries
        return [drain(s.queue) for s in subs]

    for messages in asyncio.run(scenario()):
        assert messages[:100] == [(slot, f"slot {slot}") for slot in range(1, 101)]
        assert messages[100:] == [(None, "final"), CLOSED]
    assert drops == []
    assert hub.subscribe(7, None) is None  # the mission has ended


def test_a_slow_subscriber_loses_counted_messages_but_never_the_end():
    drops = []
    hub = Hub(max_messages=10, on_drop=lambda: drops.append(1))

    async def scenario():
        hub.open(1)
        sub = hub.subscribe(1, asyncio.get_running_loop())
        for slot in range(1, 31):
            hub.publish(1, str(slot), slot=slot)
        hub.close(1, "final")
        await asyncio.sleep(0.05)
        return sub, drain(sub.queue)

    sub, messages = asyncio.run(scenario())
    assert messages[-2:] == [(None, "final"), CLOSED]
    assert [m[0] for m in messages[:-2]] == list(range(3, 11))  # the end evicted the oldest
    assert sub.dropped == len(drops) == 22


def test_jsonable_turns_numpy_and_non_finite_values_into_json():
    value = {"a": np.arange(3), "b": np.float64(math.inf), "c": [np.int64(2), math.nan]}
    assert jsonable(value) == {"a": [0, 1, 2], "b": None, "c": [2, None]}


def system(n: int, scenario: str = "paper"):
    return load_config(None, [f"n_uavs={n}"], scenario=scenario)


def test_the_default_policy_is_the_best_trained_one_that_beats_its_baselines(tmp_path):
    """The rules themselves: tests/policies/test_shipped.py; here the service's view."""
    assert best_shipped_policy(tmp_path, system(2)) == FALLBACK_POLICY
    for name, n, scenario, score, violations, zf in [
        ("good-n2", 2, "paper", 0.05, 0.0, 0.07),
        ("better-n4", 4, "paper", 0.01, 0.0, 0.07),
        ("best-n2", 2, "paper", 0.04, 0.0, 0.07),
        ("loses-n2", 2, "paper", 0.02, 0.0, 0.01),
        ("violent-n2", 2, "paper", 0.01, 0.02, 0.07),
        ("far-n2", 2, "far-target", 0.03, 0.0, 0.07),
    ]:
        (tmp_path / name).mkdir()
        (tmp_path / name / "manifest.json").write_text(
            json.dumps(
                {
                    "system_config": {"n_uavs": n, "scenario": scenario},
                    "evaluation": {
                        "policy": {"mean_pcrb_trace": score, "violation_rate": violations},
                        "baselines": {"hover-zf": {"mean_pcrb_trace": zf, "violation_rate": 0.0}},
                    },
                }
            )
        )
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "manifest.json").write_text("{not json")
    assert best_shipped_policy(tmp_path, system(2)) == "best-n2"  # loses-n2: lower, loses to zf
    assert best_shipped_policy(tmp_path, system(2, "far-target")) == "far-n2"
    assert best_shipped_policy(tmp_path, system(4)) == "better-n4"
    assert best_shipped_policy(tmp_path, system(3)) == FALLBACK_POLICY
    assert "broken" not in {p.name for p in list_policies(tmp_path)}
    entries = {p.name: p for p in list_policies(tmp_path)}
    assert (entries["good-n2"].n_uavs, entries["good-n2"].scenario) == (2, "paper")
    assert entries["far-n2"].scenario == "far-target" and entries["hover-zf"].scenario is None
