"""What goes wrong: a vehicle dies, the radio delivers garbage, a vehicle refuses to arm,
someone without the key tries to fly a signed swarm."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest

from sim.transport import Faults
from swarm_isac.mission.links.mavlink import MavlinkLink
from swarm_isac.mission.runner import MissionRunner
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec


@pytest.mark.parametrize(
    ("policy", "final"), [("continue", "completed"), ("return_all", "aborted")]
)
def test_vehicle_killed_mid_mission(stub_swarm, policy, final):
    swarm = stub_swarm(3, speedup=SCALE)
    killed = threading.Event()

    def kill_at_slot_10(record):
        if record["slot"] == 10 and not killed.is_set():
            swarm.kill(1)
            killed.set()

    rec = Recorder(kill_at_slot_10)
    spec = stub_spec(
        swarm.connection_strings, slots=400, heartbeat_timeout_s=2.0, on_vehicle_lost=policy
    )
    summary = fly(spec, rec)
    assert killed.is_set()
    assert summary["state"] == final and summary["lost_vehicles"] == [1], summary["reason"]
    assert "vehicle 1" in summary["reason"] and "lost" in summary["reason"]
    assert not any(r["vehicles"][0]["lost"] or r["vehicles"][2]["lost"] for r in rec.records)
    if policy == "continue":
        assert summary["slots_flown"] == 400
        lost_at = next(r["slot"] for r in rec.records if r["vehicles"][1]["lost"])
        assert lost_at > 10 and rec.records[-1]["vehicles"][1]["lost"]
        assert all(v["armed"] for v in rec.records[-1]["vehicles"] if not v["lost"])
    else:
        assert summary["slots_flown"] < 400
        assert ("returning", summary["reason"]) in rec.states


def test_garbage_and_truncated_frames_do_not_stop_the_ground_station(stub_swarm):
    swarm = stub_swarm(2, speedup=SCALE, faults=Faults(garbage=0.2))
    summary = fly(stub_spec(swarm.connection_strings, slots=30))
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 30


def test_random_datagrams_at_the_ground_station_socket(stub_swarm):
    """Bytes from a stranger straight at the GCS's own UDP port (it listens with udpin)."""
    swarm = stub_swarm(1, speedup=SCALE, origin_delay_s=0.0)
    link = MavlinkLink(swarm.connection_strings[0])
    try:
        link.connect(10.0)
        port = link._conn.port.getsockname()[1]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for i in range(300):
                junk = os.urandom(1 + i % 280)
                s.sendto(junk if i % 3 else b"\xfd" + junk[:8], ("127.0.0.1", port))
        link.preflight(20.0, 5.0)
        link.arm(5.0)
        assert link.state().armed or link.state().last_heartbeat is not None
    finally:
        link.close()


def test_refused_arm_fails_with_the_statustext_reason(stub_swarm):
    faults = [None, Faults(refuse_arm="Battery below minimum arming voltage")]
    swarm = stub_swarm(2, speedup=SCALE, faults=faults)
    rec = Recorder()
    summary = fly(stub_spec(swarm.connection_strings, ready_timeout_s=3.0), rec)
    assert summary["state"] == "failed"  # its pre-arm checks never pass
    assert "PreArm: Battery below minimum arming voltage" in summary["reason"]
    assert swarm.connection_strings[1] in summary["reason"]
    assert summary["slots_flown"] == 0


def test_signed_swarm_flies_only_with_the_key(stub_swarm):
    swarm = stub_swarm(2, speedup=SCALE, signing_key="correct horse battery staple")
    good = fly(stub_spec(swarm.connection_strings, slots=10,
                         signing_key="correct horse battery staple"))  # fmt: skip
    assert good["state"] == "completed", good["reason"]
    for key in (None, "wrong key"):
        bad = fly(stub_spec(swarm.connection_strings, slots=10, signing_key=key,
                            command_timeout_s=1.0, connect_timeout_s=2.0))  # fmt: skip
        assert bad["state"] == "failed" and bad["slots_flown"] == 0
        assert bad["reason"].startswith(swarm.connection_strings[0])


def _silent_vehicle() -> str:
    """A connection string to a loopback UDP port that nobody answers on."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"udpout:127.0.0.1:{s.getsockname()[1]}"


def test_abort_while_waiting_for_silent_vehicles_is_prompt():
    spec = stub_spec([_silent_vehicle(), _silent_vehicle()], connect_timeout_s=60.0)
    runner = MissionRunner(spec, None)
    threading.Timer(0.5, runner.abort, args=("operator abort during connect",)).start()
    start = time.monotonic()
    summary = runner.run()
    assert summary["state"] == "aborted", summary["reason"]
    assert "operator abort during connect" in summary["reason"]
    assert time.monotonic() - start < 10.0  # not the 60 s connect timeout


def test_vehicles_are_connected_at_once_and_every_silent_one_is_named(stub_swarm):
    swarm = stub_swarm(1, speedup=SCALE)
    silent = [_silent_vehicle(), _silent_vehicle()]
    spec = stub_spec([*swarm.connection_strings, *silent], connect_timeout_s=5.0)
    start = time.monotonic()
    rec = Recorder()
    summary = fly(spec, rec)
    assert summary["state"] == "failed"
    # nothing took off: no return is pretended, and nobody is said to have landed
    assert [s for s, _ in rec.states] == ["preflight", "failed"]
    assert summary["all_vehicles_landed"] is None
    reason = summary["reason"]
    assert reason.startswith(f"{silent[0]}: no heartbeat"), reason
    assert f"; {silent[1]}: no heartbeat" in reason, reason  # the second too, not only the first
    assert swarm.connection_strings[0] not in reason  # the one that answered is not blamed
    assert time.monotonic() - start < 9.5  # both silent ones waited for together, not 2 x 5 s
