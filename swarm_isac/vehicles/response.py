"""The vehicle response model: where a multirotor is after flying toward position targets.

One model of a multirotor, batched over any leading axes, that every part of the project
moves its vehicles with: the environment core (training, evaluate, simulate), mpc-zf's
prediction, the in-process ``kinematic`` link and the built-in stub vehicle. It is the
jerk-limited kinematic shaping of an autopilot's guided-mode position controller (as
ArduPilot's AC_PosControl shapes its position, velocity and acceleration targets), seen from
outside, horizontally and vertically alike:

- position error e -> velocity demand, a square-root controller (gain 0.5 jerk / accel near
  the target, sqrt(accel |e|) far from it: braking at half the acceleration limit stops on
  it), capped at the speed limit (climb and descent apart), plus the velocity feed-forward
  sent with the target;
- velocity error -> acceleration demand, a square-root controller (gain jerk / accel,
  second-order limit the jerk), capped at the acceleration limit;
- the acceleration moves toward its demand at most ``jerk`` per second;
- a target sent with a velocity moves on at that velocity (ArduCopter integrates its guided
  position-and-velocity target; ``feedforward_moves_target``).

It integrates with a fixed step ``step_s`` whatever the caller's time step, so a
trajectory depends on the commands and their times only (the stub flies the same at any
speed-up). Frames: z is up (the mission's ENU; NED callers flip their third axis).

``ideal`` is the paper's vehicle: at its target the moment it gets it, velocity zero
(``advance`` returns the target itself, bit for bit). ``arducopter`` is fitted to ArduCopter
SITL (``tests/fixtures/sitl/arducopter``, ``benchmarks/response_fit.py``); ``px4`` to PX4 SITL
(SIH; ``tests/fixtures/sitl/px4``), whose offboard position loops are linear (the
``*_gain_*`` parameters) rather than shaped.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

ResponseName = Literal["ideal", "arducopter", "px4"]
WaypointCommand = Literal["position", "lead", "feedforward"]
LEAD_ROUNDS = 2  # corrections of a lead target for the model's predicted shortfall
LEAD_GAIN = 2.0  # each correction moves the target twice the shortfall (the response is
# sub-linear in the target's distance: 2 over-relaxed rounds end nearer than 3 plain ones)
LEAD_MAX_M = 10.0  # the farthest a lead target is placed from its waypoint
RESPONSE_NAMES: tuple[str, ...] = ("ideal", "arducopter", "px4")


@dataclass(frozen=True)
class ResponseParams:
    """A multirotor's guided-mode response (SI units; see the module doc).

    speed_h_mps, speed_up_mps, speed_down_mps: speed limits (ArduCopter WPNAV_SPEED,
    WPNAV_SPEED_UP, WPNAV_SPEED_DN; PX4 MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN);
    accel_h_mps2, accel_z_mps2: acceleration limits (WPNAV_ACCEL, WPNAV_ACCEL_Z; MPC_ACC_HOR,
    MPC_ACC_UP_MAX); jerk_h_mps3, jerk_z_mps3: jerk limits (PSC_JERK_XY, PSC_JERK_Z;
    MPC_JERK_AUTO); step_s: the integration step. position_gain_*_per_s and
    velocity_gain_*_per_s: where given, the position and velocity loops are linear with these
    gains (PX4's offboard position control: MPC_XY_P, MPC_XY_VEL_P_ACC and their z
    counterparts, as fitted) instead of ArduPilot's square-root shaping from the accel and
    jerk limits. fit_rms_m: how far, RMS over the slots (3-D, m), the model's vehicle ends a
    slot from where SITL's did under the same commands (its fixtures; 0 for ideal): the
    position error the beams are made robust to (``SystemConfig.beam_position_error_m``).
    """

    name: str
    speed_h_mps: float = 10.0
    speed_up_mps: float = 2.5
    speed_down_mps: float = 1.5
    accel_h_mps2: float = 2.5
    accel_z_mps2: float = 1.0
    jerk_h_mps3: float = 5.0
    jerk_z_mps3: float = 5.0
    feedforward_moves_target: bool = True
    step_s: float = 0.1
    position_gain_h_per_s: float | None = None
    position_gain_z_per_s: float | None = None
    velocity_gain_h_per_s: float | None = None
    velocity_gain_z_per_s: float | None = None
    fit_rms_m: float = 0.0

    @property
    def ideal(self) -> bool:
        return self.name == "ideal"

    @property
    def accel_mps2(self) -> np.ndarray:
        """The acceleration limits per component (3,): x and y horizontal, z vertical."""
        return np.array([self.accel_h_mps2, self.accel_h_mps2, self.accel_z_mps2])

    @property
    def jerk_mps3(self) -> np.ndarray:
        """The jerk limits per component (3,): x and y horizontal, z vertical."""
        return np.array([self.jerk_h_mps3, self.jerk_h_mps3, self.jerk_z_mps3])

    def with_speeds(self, **speeds: float) -> ResponseParams:
        """The same vehicle with other limits (a landing's descent speed, RTL_SPEED)."""
        return dataclasses.replace(self, **speeds)


# ArduCopter V4.7.0-dev SITL (copter.parm): WPNAV_SPEED 1000 cm/s, WPNAV_SPEED_UP 250,
# WPNAV_SPEED_DN 150; accelerations and jerks fitted to the SITL fixtures
# (benchmarks/response_fit.py; WPNAV_ACCEL 250 cm/s^2, WPNAV_ACCEL_Z 100, PSC_JERK_XY 5 m/s^3
# and PSC_JERK_Z 5 as read from SITL).
ARDUCOPTER = ResponseParams("arducopter", fit_rms_m=0.242)
# PX4 main (02e73e3, SIH quadrotor sihsim_quadx) in OFFBOARD: speeds as PX4 SITL reported them
# (MPC_XY_VEL_MAX 12, MPC_Z_VEL_MAX_UP 3, MPC_Z_VEL_MAX_DN 1.5 m/s); its offboard position
# control is linear (no square-root shaping), so the loops' gains and the limits are fitted to
# the SITL fixtures (tests/fixtures/sitl/px4, benchmarks/px4_response_record.py; PX4 reports
# MPC_XY_P 0.95, MPC_XY_VEL_P_ACC 1.8, MPC_Z_P 1, MPC_Z_VEL_P_ACC 4, whose inner loops also
# have I and D terms); the vertical accel and jerk limits do not bind in those flights. An
# offboard position and velocity setpoint is followed as sent, not integrated forward.
PX4 = ResponseParams(
    "px4",
    speed_h_mps=12.0,
    speed_up_mps=3.0,
    speed_down_mps=1.5,
    accel_h_mps2=6.8,
    accel_z_mps2=50.0,
    jerk_h_mps3=34.0,
    jerk_z_mps3=500.0,
    feedforward_moves_target=False,
    position_gain_h_per_s=0.88,
    position_gain_z_per_s=0.97,
    velocity_gain_h_per_s=1.21,
    velocity_gain_z_per_s=3.2,
    fit_rms_m=0.536,
)
IDEAL = ResponseParams("ideal")
RESPONSES: dict[str, ResponseParams] = {"ideal": IDEAL, "arducopter": ARDUCOPTER, "px4": PX4}


def response_params(name: str) -> ResponseParams:
    """The named response; a clear error naming the allowed ones otherwise."""
    try:
        return RESPONSES[name]
    except KeyError:
        raise ValueError(
            f"vehicle_response: unknown {name!r}, allowed: {', '.join(RESPONSE_NAMES)}"
        ) from None


@dataclass
class Motion:
    """The flown state of vehicles, (..., 3) each: position_m, velocity_mps,
    acceleration_mps2 (z up)."""

    position_m: np.ndarray
    velocity_mps: np.ndarray
    acceleration_mps2: np.ndarray

    @classmethod
    def at_rest(cls, position_m: np.ndarray, velocity_mps: np.ndarray | None = None) -> Motion:
        """Vehicles at ``position_m`` (..., 3), moving at ``velocity_mps`` (default still)."""
        p = np.array(position_m, dtype=float)
        v = np.zeros_like(p) if velocity_mps is None else np.array(velocity_mps, dtype=float)
        return cls(p, v, np.zeros_like(p))

    def copy(self) -> Motion:
        return Motion(self.position_m.copy(), self.velocity_mps.copy(),
                      self.acceleration_mps2.copy())  # fmt: skip

    def batched(self) -> Motion:
        """The same with a batch axis of one in front: (1, ..., 3) each."""
        return Motion(self.position_m[None], self.velocity_mps[None], self.acceleration_mps2[None])


NED_TO_UP = np.array([1.0, 1.0, -1.0])  # LOCAL_NED (..., 3) * this = the model's z-up frame


# Horizontal (x, y) and vertical (z) are shaped apart, each by the norm of its own group:
# (v * v) @ _GROUPS gives every component its group's squared norm, so that one elementwise
# pass over (M, 3) shapes both groups at once.
_GROUPS = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
LINEAR = 1e9  # a square-root controller's limit that makes it linear at any error in reach


def group_norm(vectors: np.ndarray) -> np.ndarray:
    """Each component's group norm (..., 3) of ``vectors`` (..., 3): |(x, y)| for x and y,
    |z| for z."""
    return np.sqrt(np.dot(vectors * vectors, _GROUPS))


@dataclass(frozen=True)
class SqrtController:
    """ArduPilot's square-root controller, per component (3,) or for all: on each group's
    magnitude |e| of an error, a demand along it of gain |e| within linear = limit / gain^2 of
    zero and sqrt(2 limit (|e| - linear / 2)) beyond, so that ``limit`` is the demand's own
    rate of change."""

    gain_per_s: np.ndarray | float
    limit: np.ndarray | float

    def __post_init__(self) -> None:
        linear = self.limit / np.square(self.gain_per_s)
        object.__setattr__(self, "_constants", (linear, 0.5 * linear, 2.0 * self.limit))

    def __call__(self, error: np.ndarray) -> np.ndarray:
        """The demand (M, 3) for ``error`` (M, 3)."""
        linear, half_linear, twice_limit = self._constants
        dist = group_norm(error)
        far = np.sqrt(twice_limit * np.maximum(dist - half_linear, 0.0))
        ratio = np.where(dist > linear, far / np.maximum(dist, 1e-12), self.gain_per_s)
        return error * ratio


def _cap_norm(vectors: np.ndarray, limit) -> np.ndarray:
    """Each group of ``vectors`` (M, 3) scaled down to norm ``limit`` (scalar or (3,))
    where longer."""
    return vectors * np.minimum(1.0, limit / np.maximum(group_norm(vectors), 1e-12))


@dataclass(frozen=True)
class _Shaping:
    """A response's shaping per component (3,), x and y taking the horizontal limits: the
    speed caps above and below zero (z: the climb and descent rates), m/s; the position
    controller (gain 0.5 jerk / accel, limit 0.5 accel) and the velocity controller (gain
    jerk / accel, limit jerk); accel m/s^2; the jerk of one step, m/s^2."""

    speed_up: np.ndarray
    speed_down: np.ndarray
    position: SqrtController
    velocity: SqrtController
    accel: np.ndarray
    jerk_step: np.ndarray

    @classmethod
    @functools.cache
    def of(cls, p: ResponseParams) -> _Shaping:
        accel, jerk = p.accel_mps2, p.jerk_mps3
        position = SqrtController(0.5 * jerk / accel, 0.5 * accel)
        velocity = SqrtController(jerk / accel, jerk)
        if p.position_gain_h_per_s is not None:  # linear loops (PX4)
            gains = (p.position_gain_h_per_s, p.position_gain_z_per_s)
            position = SqrtController(np.array([gains[0], gains[0], gains[1]]), LINEAR)
        if p.velocity_gain_h_per_s is not None:
            gains = (p.velocity_gain_h_per_s, p.velocity_gain_z_per_s)
            velocity = SqrtController(np.array([gains[0], gains[0], gains[1]]), LINEAR)
        return cls(
            np.array([p.speed_h_mps, p.speed_h_mps, p.speed_up_mps]),
            np.array([p.speed_h_mps, p.speed_h_mps, p.speed_down_mps]),
            position,
            velocity,
            accel,
            jerk * p.step_s,
        )

    def cap_speed(self, velocity: np.ndarray) -> np.ndarray:
        """The speed limits: the horizontal speed, and the climb or descent rate."""
        return _cap_norm(velocity, np.where(velocity > 0, self.speed_up, self.speed_down))


def _step_flat(
    p: ResponseParams,
    state: tuple[np.ndarray, np.ndarray, np.ndarray],
    target: np.ndarray | None,
    ff: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``step`` on flat (M, 3) position, velocity and acceleration, target and feed-forward."""
    dt, s = p.step_s, _Shaping.of(p)
    pos, vel, acc = state
    pos = pos + vel * dt + acc * (0.5 * dt * dt)  # project forward, then shape
    vel = vel + acc * dt
    if target is None:
        demand = s.cap_speed(np.zeros_like(pos) if ff is None else ff)
    else:
        demand = s.cap_speed(s.position(target - pos))
        if ff is not None:
            demand = s.cap_speed(ff + demand)
    wanted = _cap_norm(s.velocity(demand - vel), s.accel)
    return pos, vel, acc + _cap_norm(wanted - acc, s.jerk_step)


def _flat(values: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray | None:
    """``values`` broadcast to ``shape`` (..., 3) as (M, 3) (None stays None)."""
    if values is None:
        return None
    values = np.asarray(values, dtype=float)
    return (values if values.shape == shape else np.broadcast_to(values, shape)).reshape(-1, 3)


def step(
    p: ResponseParams,
    motion: Motion,
    target_m: np.ndarray | None,
    feedforward_mps: np.ndarray | None = None,
) -> Motion:
    """One integration step of ``p.step_s`` toward ``target_m`` (..., 3) with velocity
    feed-forward (..., 3) (None: none); no target (None): follow ``feedforward_mps`` as a
    velocity target. Returns the new Motion (the target's own motion is the caller's):
    position error -> velocity demand -> acceleration demand -> jerk-limited change, the
    horizontal and vertical groups apart."""
    shape = motion.position_m.shape
    state = tuple(_flat(a, shape) for a in (motion.position_m, motion.velocity_mps,
                                             motion.acceleration_mps2))  # fmt: skip
    out = _step_flat(p, state, _flat(target_m, shape), _flat(feedforward_mps, shape))
    return Motion(*(a.reshape(shape) for a in out))


def advance(
    p: ResponseParams,
    motion: Motion,
    target_m: np.ndarray,
    duration_s: float,
    target_velocity_mps: np.ndarray | None = None,
) -> Motion:
    """Where vehicles in ``motion`` are ``duration_s`` after being sent ``target_m`` (..., 3)
    m (with ``target_velocity_mps`` (..., 3) m/s feed-forward, default none).

    ``ideal``: at the target, at rest (the target array itself, copied). Otherwise the
    whole ``step_s`` steps in ``duration_s`` (``ResponseClock``)."""
    target = np.asarray(target_m, dtype=float)
    if p.ideal:
        return Motion.at_rest(target)
    return ResponseClock(p).run(motion, duration_s, target, target_velocity_mps)[0]


def advance_to_moment(
    p: ResponseParams, motion: Motion, target_m: np.ndarray, duration_s: float
) -> Motion:
    """Like ``advance``, but ``duration_s`` need not be whole steps: what is left after the
    last whole step is flown at the velocity reached there (where a vehicle is between its
    model steps, as the stub reports it); velocity and acceleration as at that step."""
    moved = advance(p, motion, target_m, duration_s)
    if p.ideal:
        return moved
    rest_s = duration_s - math.floor(duration_s / p.step_s + 1e-9) * p.step_s
    position = moved.position_m + rest_s * moved.velocity_mps
    return Motion(position, moved.velocity_mps, moved.acceleration_mps2)


def command(
    p: ResponseParams,
    motion: Motion,
    waypoint_m: np.ndarray,
    duration_s: float,
    how: WaypointCommand = "position",
    bounds: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The position target (..., 3) and velocity feed-forward (..., 3) m/s (None: none) that
    send vehicles in ``motion`` to ``waypoint_m`` (..., 3) within ``duration_s``.

    - ``position``: the waypoint itself (what the paper's vehicle needs, and a lagging one
      ends the slot metres short of);
    - ``lead``: a position target placed so that the vehicle, flown by this model from its
      state, ends the slot at the waypoint: moved on by ``LEAD_GAIN`` times the predicted
      shortfall, ``LEAD_ROUNDS`` times, at most ``LEAD_MAX_M`` from the waypoint and kept
      inside ``bounds`` (the safety filter's floor and geofence: targets -> targets) --
      position targets alone, the commands the model is fitted to;
    - ``feedforward``: the leg's velocity (waypoint - position) / duration with a target
      that starts at the vehicle where the autopilot moves it along (ArduCopter), else at the
      waypoint (PX4). Measured on ArduCopter SITL it lags more than ``position``
      (docs/sitl.md), and this model does not reproduce it: kept for trials only.
    """
    waypoint = np.asarray(waypoint_m, dtype=float)
    if how == "position" or p.ideal:
        return waypoint, None
    if how == "feedforward":
        velocity = (waypoint - motion.position_m) / duration_s
        start = motion.position_m.copy() if p.feedforward_moves_target else waypoint
        return start, velocity
    target = waypoint
    for _ in range(LEAD_ROUNDS):
        short = waypoint - advance(p, motion, target, duration_s).position_m
        lead = target - waypoint + LEAD_GAIN * short
        length = np.sqrt(np.einsum("...i,...i->...", lead, lead))[..., None]
        target = waypoint + lead * np.minimum(1.0, LEAD_MAX_M / np.maximum(length, 1e-12))
        if bounds is not None:
            target = bounds(target)
    return target, None


def fly(
    p: ResponseParams,
    motion: Motion,
    waypoint_m: np.ndarray,
    duration_s: float,
    how: WaypointCommand = "position",
    bounds: Callable[[np.ndarray], np.ndarray] | None = None,
    known: Motion | None = None,
) -> Motion:
    """Where vehicles in ``motion`` are after ``duration_s`` of flying to ``waypoint_m``
    (..., 3) as ``command`` sends them, the command made from what the ground station knows
    of them (``known``, default ``motion``; telemetry tells positions and velocities, not the
    autopilot's acceleration). Ideal: at the waypoint, at rest."""
    if p.ideal:
        return Motion.at_rest(waypoint_m)
    target, velocity = command(
        p, motion if known is None else known, waypoint_m, duration_s, how, bounds
    )
    return advance(p, motion, target, duration_s, velocity)


class ResponseClock:
    """A response model driven by a clock of any step: it keeps the fixed-step remainder, so
    that the flown path depends on the commands and their times only, not on how finely the
    caller ticks (the stub's wall-clock ticks at any speed-up)."""

    def __init__(self, params: ResponseParams) -> None:
        self.params = params
        self._pending_s = 0.0

    @property
    def pending_s(self) -> float:
        """Simulated seconds run since the last whole step, kept for the next call."""
        return self._pending_s

    def run(
        self,
        motion: Motion,
        dt_s: float,
        target_m: np.ndarray | None,
        feedforward_mps: np.ndarray | None = None,
    ) -> tuple[Motion, np.ndarray | None, int]:
        """Advance ``dt_s`` of simulated time: whole ``step_s`` steps, the rest kept for the
        next call. Returns (motion, the target moved by its feed-forward, steps taken)."""
        p = self.params
        self._pending_s += dt_s
        steps = math.floor(self._pending_s / p.step_s + 1e-9)
        self._pending_s -= steps * p.step_s
        shape = motion.position_m.shape
        ff, target = _flat(feedforward_mps, shape), _flat(target_m, shape)
        state = tuple(_flat(a, shape) for a in (motion.position_m, motion.velocity_mps,
                                                 motion.acceleration_mps2))  # fmt: skip
        for _ in range(steps):
            state = _step_flat(p, state, target, ff)
            if target is not None and ff is not None and p.feedforward_moves_target:
                target = target + ff * p.step_s
        moved = None if target is None else target.reshape(shape)
        return Motion(*(a.reshape(shape) for a in state)), moved, steps
