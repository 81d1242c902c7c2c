"""The response model against real flights: read a flight log (.tlog) of position targets
and the positions flown, replay the same commands through the model, and fit its gains.

A log holds the SET_POSITION_TARGET_LOCAL_NED frames a ground station sent (with velocity
feed-forward where its type mask has one) and the vehicle's LOCAL_POSITION_NED, each stamped
with the log's wall-clock time. The comparison is per slot: the position reached at each
slot's end (just before the next command), as the mission reads it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarm_isac.vehicles.response import NED_TO_UP, Motion, ResponseParams, step

IGNORE_VELOCITY = 0b111000  # SET_POSITION_TARGET type-mask bits 3-5
FITTED = ("accel_h_mps2", "accel_z_mps2", "jerk_h_mps3", "jerk_z_mps3")
FITTED_LINEAR = ("position_gain_h_per_s", "velocity_gain_h_per_s", "accel_h_mps2",
                 "jerk_h_mps3", "position_gain_z_per_s", "velocity_gain_z_per_s")  # fmt: skip


@dataclass(frozen=True)
class Flight:
    """One logged flight, z up, times in s from the first command.

    command_s: (C,) when each target was sent; target_m: (C, 3); feedforward_mps: (C, 3) (0
    where none was sent); with_velocity: (C,) bool; track_s: (P,) and track_m: (P, 3), the
    positions reported; track_velocity_mps: (P, 3).
    """

    name: str
    command_s: np.ndarray
    target_m: np.ndarray
    feedforward_mps: np.ndarray
    with_velocity: np.ndarray
    track_s: np.ndarray
    track_m: np.ndarray
    track_velocity_mps: np.ndarray

    def position_at(self, t_s: np.ndarray) -> np.ndarray:
        """Reported position (…, 3) at times ``t_s``, linearly interpolated."""
        return np.stack([np.interp(t_s, self.track_s, self.track_m[:, i]) for i in range(3)], -1)


def read_flight(path: str | Path, repeats: bool = True) -> Flight:
    """A .tlog's commands (frames from system 255) and reported positions (``Flight``).

    repeats: keep a command that repeats the one before it (a recorder's hold, a slot apart);
    False drops them, for a log whose ground station re-sends its last target to keep a mode
    alive (PX4's OFFBOARD: the mavlink link's 10 Hz), so that a command is a new target."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path), robust_parsing=True)
    commands, track = [], []
    while msg := log.recv_match(type=["SET_POSITION_TARGET_LOCAL_NED", "LOCAL_POSITION_NED"]):
        stamp = float(msg._timestamp)
        if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            if msg.get_srcSystem() != 255:
                continue
            has_v = msg.type_mask & IGNORE_VELOCITY != IGNORE_VELOCITY
            sent = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, has_v)
            if not repeats and commands and commands[-1][1:] == sent:
                continue
            commands.append((stamp, *sent))
        else:
            track.append((stamp, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))
    if not commands or not track:
        raise ValueError(f"{path}: needs sent SET_POSITION_TARGET_LOCAL_NED and LOCAL_POSITION_NED")
    c, p = np.array(commands, dtype=float), np.array(track, dtype=float)
    t0 = c[0, 0]
    with_v = c[:, 7] > 0
    return Flight(
        Path(path).stem,
        c[:, 0] - t0,
        c[:, 1:4] * NED_TO_UP,
        np.where(with_v[:, None], c[:, 4:7] * NED_TO_UP, 0.0),
        with_v,
        p[:, 0] - t0,
        p[:, 1:4] * NED_TO_UP,
        p[:, 4:7] * NED_TO_UP,
    )


def slot_ends(flight: Flight) -> np.ndarray:
    """When each command's slot ends (C,) s: the next command's time; the last one median slot
    after it."""
    last = flight.command_s[-1] + np.median(np.diff(flight.command_s))
    return np.append(flight.command_s[1:], last)


def replay(params: ResponseParams, flight: Flight) -> np.ndarray:
    """The model's position (C, 3) at each command's slot end (``slot_ends``), flown from the
    reported state at the first command."""
    ends = slot_ends(flight)
    start_v = np.stack([np.interp(0.0, flight.track_s, flight.track_velocity_mps[:, i])
                        for i in range(3)])  # fmt: skip
    motion = Motion.at_rest(flight.position_at(np.array(0.0)), start_v)
    out, t = np.empty((len(ends), 3)), 0.0
    for c, end in enumerate(ends):
        target = flight.target_m[c].copy()
        ff = flight.feedforward_mps[c]
        while t < end - 1e-9:
            motion = step(params, motion, target, ff)
            if flight.with_velocity[c] and params.feedforward_moves_target:
                target = target + ff * params.step_s
            t += params.step_s
        out[c] = motion.position_m
    return out


def slot_errors(params: ResponseParams, flight: Flight) -> np.ndarray:
    """Distance (C,) m at each slot's end between the model and the flight."""
    return np.linalg.norm(replay(params, flight) - flight.position_at(slot_ends(flight)), axis=-1)


def rms_m(params: ResponseParams, flights: list[Flight]) -> float:
    """RMS over every slot of every flight of the model's position error, m."""
    errors = np.concatenate([slot_errors(params, f) for f in flights])
    return float(np.sqrt(np.mean(errors**2)))


def fit(start: ResponseParams, flights: list[Flight], names: tuple[str, ...] = FITTED,
        max_iterations: int = 300) -> ResponseParams:  # fmt: skip
    """``start`` with the parameters ``names`` fitted (Nelder-Mead on their logs) to the
    flights' per-slot RMS."""
    from scipy.optimize import minimize

    x0 = np.log([getattr(start, n) for n in names])

    def params_of(x: np.ndarray) -> ResponseParams:
        return dataclasses.replace(start, **dict(zip(names, np.exp(x).tolist(), strict=True)))

    best = minimize(lambda x: rms_m(params_of(x), flights), x0, method="Nelder-Mead",
                    options={"maxiter": max_iterations, "xatol": 1e-3, "fatol": 1e-4})  # fmt: skip
    return params_of(best.x)
