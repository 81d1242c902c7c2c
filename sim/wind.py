"""Wind for the stub vehicle: how far it pushes the vehicle off the point its controller flies.

SITL's parameters name it (ArduPilot flavour, ``sim.params``): SIM_WIND_SPD m/s from
SIM_WIND_DIR degrees (the direction it comes from, 180 = from the south), changed smoothly
with time constant SIM_WIND_TC s as SITL changes it, plus gusts of standard deviation
SIM_WIND_TURB m/s (an Ornstein-Uhlenbeck process on each horizontal axis, time constant
GUST_S: SITL's turbulence changes within a second). A multicopter's position controller
learns a steady wind (its integrator, time constant INTEGRATOR_S) and leans into it; what it
has not yet learnt pushes it: the stub's reported position is the controlled point plus a
horizontal offset d (m) that relaxes, with the position loop's time constant TAU_S, toward
``COMPLIANCE_S`` times the wind not yet learnt (m/s). A steady wind therefore moves it only
while it sets in, as on ArduCopter SITL, whose waypoint-tracking error in a steady 5 or
10 m/s wind stayed that of still air; gusts keep it moving. ``COMPLIANCE_S`` is fitted to
SITL in 5 m/s with 2 m/s of SIM_WIND_TURB: there the mean slot-end error rose from 2.05 to
2.20 m, 0.80 m in quadrature, which the stub's mean offset matches (docs/sitl.md, "Wind").
On the ground there is no offset.
"""

from __future__ import annotations

import math

import numpy as np

COMPLIANCE_S = 0.66  # m of offset per m/s of wind not yet learnt, fitted to SITL
TAU_S = 1.0  # s, how fast the offset follows
INTEGRATOR_S = 2.0  # s, how fast the controller learns a steady wind
GUST_S = 1.0  # s, the gusts' time constant


class Wind:
    """offset_ned_m: (3,) the wind's push on the vehicle now (its down part is 0);
    learnt_mps: (2,) north, east, the wind its controller has learnt."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.steady_mps = np.zeros(2)  # north, east: the steady wind now
        self.gust_mps = np.zeros(2)
        self.learnt_mps = np.zeros(2)  # the wind the position controller leans into
        self.offset_ned_m = np.zeros(3)

    def step(
        self, dt_s: float, speed_mps: float, from_deg: float, turb_mps: float, tc_s: float,
        airborne: bool,
    ) -> None:  # fmt: skip
        """Advance ``dt_s`` of simulated time."""
        towards = math.radians(from_deg + 180.0)  # the wind blows away from where it comes
        wanted = speed_mps * np.array([math.cos(towards), math.sin(towards)])
        ease = 1.0 - math.exp(-dt_s / tc_s) if tc_s > 0 else 1.0
        self.steady_mps += (wanted - self.steady_mps) * ease
        if turb_mps > 0:  # exact OU step: stationary std turb_mps
            keep = math.exp(-dt_s / GUST_S)
            kick = turb_mps * math.sqrt(1.0 - keep * keep)
            self.gust_mps = keep * self.gust_mps + kick * self.rng.standard_normal(2)
        else:
            self.gust_mps[:] = 0.0
        if not airborne:
            self.learnt_mps[:] = 0.0
            self.offset_ned_m[:] = 0.0
            return
        wind = self.steady_mps + self.gust_mps
        self.learnt_mps += (wind - self.learnt_mps) * (1.0 - math.exp(-dt_s / INTEGRATOR_S))
        goal = COMPLIANCE_S * (wind - self.learnt_mps)
        self.offset_ned_m[:2] += (goal - self.offset_ned_m[:2]) * (1.0 - math.exp(-dt_s / TAU_S))
