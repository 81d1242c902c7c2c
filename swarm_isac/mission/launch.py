"""The mission's way up: preflight (connect every vehicle at once, wait until each is ready,
read its origin, speeds and mode, listen to the target vehicle) and take-off (arm and take
off together, climb, fly to the start positions). ``LaunchPhases`` is a part of
``runner.MissionRunner``, kept apart to keep each file readable; it uses the runner's state
(``spec``, ``cfg``, ``links``, ``frames``, ...) and helpers (``_transition``, ``_sleep``,
``_read_positions``, ``_send``).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from swarm_isac.env import safe_waypoints
from swarm_isac.mission.frames import VehicleFrame
from swarm_isac.mission.links import LinkError, make_links, wait_for
from swarm_isac.mission.links.base import FlightSpeeds
from swarm_isac.mission.phases import (
    TAKEOFF_RETRY_S,
    climb_timeout_s,
    run_each,
    transit_timeout_s,
    waiting_line,
)
from swarm_isac.mission.spec import MissionState, VehiclePhase

LOG = logging.getLogger("swarm_isac.mission.runner")
WALL_SLACK_S = 5.0  # wall s on top of each flight timeout: commands and telemetry over a radio


class _Stop(Exception):
    """Leave the current phase for the return: an abort or a lost vehicle (return_all)."""


class _Failure(Exception):
    """The mission cannot go on (not a link's fault): the message is the reason."""


class LaunchPhases:
    """Preflight and take-off of ``runner.MissionRunner`` (module docstring)."""

    def _preflight(self) -> None:
        spec = self.spec
        self._transition(MissionState.preflight, f"connecting to {len(spec.vehicles)} vehicles")
        self.links = make_links(spec, self.cfg, self.log_dir)
        self._connect_all()
        for link in self.links:
            link.request_telemetry(spec.telemetry_rate_hz, spec.command_timeout_s)
        self._wait_ready()
        for link in self.links:
            origin = link.origin(spec.command_timeout_s)
            self.frames.append(VehicleFrame(origin, self.cfg.bs_geodetic, self.cfg.bs_position_m))
            link.preflight(spec.telemetry_rate_hz, spec.command_timeout_s)
        self.speeds = [FlightSpeeds()] * len(self.links)

        def read_speeds(i: int) -> None:
            self.speeds[i] = self.links[i].speeds(min(1.0, spec.command_timeout_s))

        run_each(read_speeds, len(self.links), self._sleep, "speeds")  # defaults on error
        self.homes_m = self._read_positions(before_tracking=True)
        for connection in spec.target_vehicles:
            self._connect_target(connection)

    def _connect_target(self, connection: str) -> None:
        """Listen to a target vehicle: a heartbeat, then a GLOBAL_POSITION_INT, within
        connect_timeout_s and ready_timeout_s. All it is sent is the GCS heartbeat and the
        request for its telemetry rate."""
        from swarm_isac.mission.links.mavlink import MavlinkLink

        spec = self.spec
        self._transition(MissionState.preflight, f"listening to the target vehicle {connection}")
        link = MavlinkLink(connection, spec.signing_secret())
        self.target_links.append(link)  # closed with the others, whatever happens next
        link.connect(spec.connect_timeout_s)
        link.request_telemetry(spec.telemetry_rate_hz, spec.command_timeout_s)
        if not wait_for(lambda: link.state().geodetic is not None, spec.ready_timeout_s):
            raise LinkError(
                f"target vehicle {connection}: no GLOBAL_POSITION_INT within ready_timeout_s "
                f"= {spec.ready_timeout_s} s"
            )

    def _target_truth(self) -> np.ndarray | None:
        """The target vehicles' states now, (V, 6) mission ENU m and m/s (None: no target
        vehicle); each one's GLOBAL_POSITION_INT through the UAVs' geodesy
        (``VehicleFrame``)."""
        if not self.target_links:
            return None
        truth = []
        for connection, link in zip(self.spec.target_vehicles, self.target_links, strict=True):
            st = link.state()
            if st.heartbeat_age_s() > self.spec.heartbeat_timeout_s:
                raise _Failure(
                    f"target vehicle {connection} silent for "
                    f"{self.spec.heartbeat_timeout_s} s: the target's truth is unknown"
                )
            here = VehicleFrame(st.geodetic, self.cfg.bs_geodetic, self.cfg.bs_position_m)
            truth.append(
                np.concatenate([here.origin_in_mission(), here.rotation @ st.velocity_ned_mps])
            )
        return np.array(truth)

    def _connect_all(self) -> None:
        """Connect every link at once (each within connect_timeout_s), waking at once on
        abort; a failure names every vehicle that failed (``_raise_each``)."""
        timeout = self.spec.connect_timeout_s
        errors = run_each(lambda i: self.links[i].connect(timeout), len(self.links), self._sleep,
                          "connect")  # fmt: skip
        _raise_each(errors)

    def _wait_ready(self) -> None:
        """Until every vehicle is ready to fly (``VehicleLink.missing``), within
        ready_timeout_s (wall); each change of what is missing is a new preflight reason."""
        spec = self.spec
        deadline = time.monotonic() + spec.ready_timeout_s
        shown = ""
        while True:
            self._read_positions(before_tracking=True)  # a silent vehicle fails the mission
            missing = [link.missing() for link in self.links]
            if not any(missing):
                return
            line = waiting_line(missing)
            if line != shown:
                self._transition(MissionState.preflight, f"waiting for {line}")
                shown = line
            if time.monotonic() >= deadline:
                raise LinkError(
                    f"not ready to fly within ready_timeout_s = {spec.ready_timeout_s} s; "
                    f"waiting for {waiting_line(missing, spec.vehicles)}"
                )
            self._report_vehicles()
            self._sleep(0.1)

    def _take_off(self) -> None:
        spec, starts, homes = self.spec, self.cfg.uav_positions0, self.homes_m
        self._set_phase(VehiclePhase.arming)
        self._transition(MissionState.taking_off, "arming and taking off")
        climb = (
            starts[:, 2]
            if spec.takeoff_altitude_m is None
            else np.full(len(starts), spec.takeoff_altitude_m)
        )
        altitudes = [
            -float(self.frames[i].mission_to_ned([g[0], g[1], climb[i]])[2])
            for i, g in enumerate(homes)
        ]

        def launch(i: int) -> None:  # each ends soon after an abort
            self._launch(i, altitudes[i])

        errors = run_each(launch, len(self.links), time.sleep, "launch")
        self._check_abort()
        _raise_each(errors)
        if retried := [f"vehicle {i} x{n}" for i, n in enumerate(self.takeoff_retries) if n]:
            # routine (ArduCopter refuses a take-off just after arming): the log and the
            # summary's takeoff_retries count them; the operator's view says "climbing"
            LOG.info("take-off retried: %s", ", ".join(retried))
        self._set_phase(VehiclePhase.climbing)
        self._transition(MissionState.taking_off, "climbing")
        above = homes.copy()
        above[:, 2] = climb
        timeout = spec.takeoff_timeout_s or climb_timeout_s(self.speeds, climb - homes[:, 2])
        self._wait_until_at(above, "climb", move=False, timeout_s=timeout)
        self._set_phase(VehiclePhase.transit)
        self._transition(MissionState.taking_off, "flying to the start positions")
        far = np.linalg.norm(starts - above, axis=-1)
        timeout = spec.takeoff_timeout_s or transit_timeout_s(
            self.speeds, far, self.cfg.max_speed_mps
        )
        self._wait_until_at(starts, "flight to the start positions", move=True, timeout_s=timeout)

    def _launch(self, i: int, altitude_m: float) -> None:
        """Arm vehicle i and start its climb to ``altitude_m`` (its NED, up) at once; a
        refused take-off (ArduCopter refuses one just after arming) is tried again after
        each TAKEOFF_RETRY_S pause, re-arming first if the vehicle disarmed itself."""
        link, timeout = self.links[i], self.spec.command_timeout_s
        link.arm(timeout)
        for attempt, pause in enumerate((*TAKEOFF_RETRY_S, None)):
            try:
                link.take_off(altitude_m, timeout)
                return
            except LinkError as err:
                if pause is None:
                    raise LinkError(f"{err} (take-off tried {attempt + 1} times)") from None
                LOG.info("vehicle %d: take-off refused (%s); again in %.2f s", i, err, pause)
                self.takeoff_retries[i] += 1
            if self._abort.wait(pause):
                return
            if not link.state().armed:
                link.arm(timeout)

    def _wait_until_at(self, targets: np.ndarray, what: str, move: bool, timeout_s: float) -> None:
        """Each slot period: (if ``move``) send a filtered step toward ``targets`` (N, 3) m;
        return once every vehicle is within the position tolerance, else LinkError after
        ``timeout_s`` of mission time (and WALL_SLACK_S for the radio)."""
        spec = self.spec
        deadline = time.monotonic() + timeout_s / spec.time_scale + WALL_SLACK_S
        while True:
            pos = self._read_positions(before_tracking=True)
            far = np.linalg.norm(pos - targets, axis=-1) > spec.position_tolerance_m
            if not far.any():
                return
            if time.monotonic() > deadline:
                raise LinkError(
                    f"vehicles {np.flatnonzero(far).tolist()} did not finish the {what} within "
                    f"{timeout_s:.0f} s (mission time, takeoff_timeout_s)"
                )
            if move:
                self._send(safe_waypoints(pos[None], targets[None], self.limits)[0])
            self._report_vehicles()
            self._sleep(spec.slot_wall_s)


def _raise_each(errors: dict[int, Exception]) -> None:
    """Fail with every vehicle's error (vehicle i -> its exception), not only the first's: the
    operator is told all that did not answer. Link errors (each naming its connection) become
    one LinkError, in vehicle order; anything else is raised as it is."""
    if not errors:
        return
    first = errors[min(errors)]
    if len(errors) == 1 or not all(isinstance(e, LinkError) for e in errors.values()):
        raise first
    raise LinkError("; ".join(str(errors[i]) for i in sorted(errors)))
