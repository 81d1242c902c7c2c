"""The stub vehicle's autopilot in flight (a mixin of ``sim.vehicle.StubVehicle``): mode
changes, the failsafes and automatic disarms, the landing descent, RTL's phases.

Failsafes, ArduPilot flavour (as ArduCopter's ekf_check and AP_BattMonitor word them),
injected as on SITL by PARAM_SET of its simulation parameters: SIM_GPS1_ENABLE 0 makes the
EKF failsafe fire after EKF_FAILSAFE_S ("EKF variance", then LAND and "EKF Failsafe: changed
to LAND Mode"; FS_EKF_ACTION 0 only reports "EKF Failsafe"); SIM_BATT_VOLTAGE under
BATT_LOW_VOLT for BATT_LOW_TIMER s fires the battery failsafe ("Battery 1 is low ...",
"Battery Failsafe", then BATT_FS_LOW_ACT's LAND or RTL). A mode change from any ground
station is obeyed as the autopilot obeys it. SITL said exactly these lines (docs/sitl.md).

ArduPilot flavour, ArduCopter's parameters (``sim.params``): LAND descends at
LAND_SPEED_HIGH (0: WPNAV_SPEED_DN) above LAND_ALT_LOW and LAND_SPEED below; RTL climbs to
RTL_ALT (or stays higher), flies home at RTL_SPEED (0: WPNAV_SPEED), hovers RTL_LOIT_TIME,
then lands; touchdown in LAND or RTL disarms after the land detector's 1 s; armed on the
ground for DISARM_DELAY s it disarms itself. PX4 flavour: RTL at RTL_RETURN_ALT, lowered
to the distance from home (RTL_CONE_ANG's 45 degrees) and never below where it flies, with
no hover, landing at MPC_LAND_SPEED, the disarms COM_DISARM_PRFLT and COM_DISARM_LAND, the
offboard-loss failsafe (AUTO.RTL), no GCS-loss failsafe (NAV_DLL_ACT 0: "Connection to
ground station lost" only), Hold once a NAV_TAKEOFF reaches its altitude. Motion (the land
detector, RTL's hover) runs on simulated time; the failsafe and auto-disarm timers on the
wall clock.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sim.motion import MotionLimits
from swarm_isac.mission.modes import ROLES

LAND_DETECT_S = 1.0
EKF_FAILSAFE_S = 1.0  # wall s of bad EKF variance (here: from the GPS loss) before LAND
BATTERY_ACTIONS = {1: "LAND", 2: "RTL", 3: "RTL", 4: "RTL"}  # BATT_FS_LOW_ACT -> mode


class FlightModes:
    """What the modes make the body do; the vehicle's state lives in ``StubVehicle``."""

    def set_mode(self, name: str) -> None:
        if name == self.mode:
            return  # asking again for the current mode changes nothing
        self.mode, self.rtl_phase, self.landed_s = name, "", 0.0
        self.target_velocity = None
        role = {v: k for k, v in ROLES[self.flavour].items()}.get(name)
        if role in ("return", "land") and self.armed and not self.airborne:
            self._disarm()  # landed already: the land detector disarms
            self.text("Disarming: landed")
        elif role == "return":
            self.rtl_phase = "climb"
        elif role != "land":
            self.target = self.body.position_ned_m.copy() if self.airborne else None
        if name == "OFFBOARD" and self.last_setpoint_msg is not None:  # fly the streamed one
            self._setpoint(self.last_setpoint_msg)

    def fly(self, dt_s: float, now: float) -> None:
        b, roles = self.body, ROLES[self.flavour]
        self._failsafes(now)
        landing = self.mode == roles["land"] or self.rtl_phase == "land"
        if self.mode == roles["return"]:
            self._rtl_target(dt_s)
        elif self.mode == roles["land"]:
            self.target = np.array([*b.position_ned_m[:2], 0.0])
        if self.flavour == "ardupilot":
            p = self.params
            self.wind.step(dt_s, p["SIM_WIND_SPD"], p["SIM_WIND_DIR"], p["SIM_WIND_TURB"],
                           p["SIM_WIND_TC"], self.airborne)  # fmt: skip
        if not self.armed or (not self.airborne and self.target is None):
            return
        b.limits = self._flight_limits(landing)
        moved = b.step(dt_s, self.target, self.target_velocity)
        if self.target is not None:
            self.target = moved  # a position-and-velocity target moves along its velocity
        at_altitude = self.target is not None and np.allclose(
            b.position_ned_m, self.target, atol=0.1
        )
        if self.mode == "AUTO.TAKEOFF" and at_altitude:
            self.set_mode("AUTO.LOITER")  # PX4: at the take-off altitude, Hold
        self.airborne = not b.on_ground or (self.target is not None and self.target[2] < -0.05)
        self.flown = self.flown or self.airborne
        if self.airborne:
            self.ground_since, self.landed_s = None, 0.0
        elif self.ground_since is None:
            self.ground_since = now
        if not self.airborne and self.mode in (roles["return"], roles["land"]):
            self.landed_s += dt_s  # the land detector, then (PX4) COM_DISARM_LAND
            after_land = self.params["COM_DISARM_LAND"] if self.flavour == "px4" else 0.0
            if self.flavour == "px4" and after_land <= 0:
                return
            if self.landed_s >= LAND_DETECT_S + after_land:
                self.armed, self.armed_at, self.target = False, None, None
                self.ground_since = None
                self.text("Disarming: landed")

    def _failsafes(self, now: float) -> None:
        """GCS heartbeat loss, offboard loss (PX4), auto-disarm on the ground (wall-clock)."""
        roles = ROLES[self.flavour]
        gcs_silent = self.last_gcs is not None and now - self.last_gcs > self.gcs_failsafe_s
        if gcs_silent and self.flavour == "px4":  # NAV_DLL_ACT 0: no failsafe, a warning
            if not self.gcs_lost:
                self.text("Connection to ground station lost", mavlink.MAV_SEVERITY_WARNING)
        elif gcs_silent and self.airborne and self.mode not in (roles["return"], roles["land"]):
            self.text("GCS Failsafe: RTL", mavlink.MAV_SEVERITY_CRITICAL)
            self.set_mode(roles["return"])
        self.gcs_lost = gcs_silent
        offboard = self.mode == "OFFBOARD" and self.armed and self.airborne
        if offboard and now - self.last_setpoint > self.params["COM_OF_LOSS_T"]:
            self.text("Failsafe activated", mavlink.MAV_SEVERITY_CRITICAL)  # no RC: RTL
            self.set_mode("AUTO.RTL")
        if self.flavour == "ardupilot" and self.armed and self.airborne:
            self._ekf_failsafe(now)
            self._battery_failsafe(now)
        if not self.armed or self.airborne or self.ground_since is None:
            return
        if self.flavour == "ardupilot":
            delay = self.params["DISARM_DELAY"]
        else:  # PX4: only before the first take-off; after a landing COM_DISARM_LAND rules
            delay = -1.0 if self.flown else self.params["COM_DISARM_PRFLT"]
        if delay > 0 and now - self.ground_since >= delay:
            self.armed, self.armed_at, self.target, self.ground_since = False, None, None, None

    def _ekf_failsafe(self, now: float) -> None:
        """ArduCopter's EKF check: a GPS that went silent (SIM_GPS1_ENABLE 0) makes the
        position variance bad; after EKF_FAILSAFE_S "EKF variance" and FS_EKF_ACTION's LAND."""
        if self.params["SIM_GPS1_ENABLE"] >= 1:
            self.gps_lost_at = None
            return
        if self.gps_lost_at is None:
            self.gps_lost_at = now
        if now - self.gps_lost_at >= EKF_FAILSAFE_S and not self.ekf_failsafe:
            self.ekf_failsafe = True
            self.text("EKF variance", mavlink.MAV_SEVERITY_CRITICAL)
            if self.params["FS_EKF_ACTION"] < 1 or self.mode == "LAND":
                self.text("EKF Failsafe", mavlink.MAV_SEVERITY_CRITICAL)  # report only
                return
            self.set_mode("LAND")
            self.text("EKF Failsafe: changed to LAND Mode", mavlink.MAV_SEVERITY_CRITICAL)

    def _battery_failsafe(self, now: float) -> None:
        """AP_BattMonitor's low-voltage failsafe: SIM_BATT_VOLTAGE under BATT_LOW_VOLT for
        BATT_LOW_TIMER s gives "Battery 1 is low ..." and BATT_FS_LOW_ACT's mode, once."""
        p = self.params
        volts = p["SIM_BATT_VOLTAGE"]
        if not volts < p["BATT_LOW_VOLT"]:
            self.battery_low_since = None
            return
        if self.battery_low_since is None:
            self.battery_low_since = now
        if now - self.battery_low_since < p["BATT_LOW_TIMER"] or self.battery_failsafe:
            return
        self.battery_failsafe = True
        self.text(f"Battery 1 is low {volts:.2f}V used 0 mAh", mavlink.MAV_SEVERITY_WARNING)
        self.text("Battery Failsafe", mavlink.MAV_SEVERITY_WARNING)
        mode = BATTERY_ACTIONS.get(int(p["BATT_FS_LOW_ACT"]))
        if mode is not None and self.mode not in ("LAND", mode):
            self.set_mode(mode)

    def _flight_limits(self, landing: bool) -> MotionLimits:
        """The speed limits now: the descent of a landing follows LAND_SPEED(_HIGH)."""
        p = self.params
        if self.flavour != "ardupilot":
            if not landing:
                return self.limits
            return dataclasses.replace(self.limits, max_descent_mps=p["MPC_LAND_SPEED"])
        if self.rtl_phase == "return" and p["RTL_SPEED"] > 0:
            return dataclasses.replace(self.limits, max_speed_h_mps=p["RTL_SPEED"] / 100)
        if not landing:
            return self.limits
        low = p["LAND_SPEED"] / 100
        high = max(p["LAND_SPEED_HIGH"] / 100 or self.limits.max_descent_mps, low)
        above = -self.body.position_ned_m[2] > p["LAND_ALT_LOW"] / 100
        return dataclasses.replace(self.limits, max_descent_mps=high if above else low)

    def _rtl_target(self, dt_s: float) -> None:
        p = self.body.position_ned_m
        ardupilot = self.flavour == "ardupilot"
        if ardupilot:
            rtl_alt = self.params["RTL_ALT"] / 100
        else:  # PX4's 45 degree cone (RTL_CONE_ANG): near home it returns at its altitude
            rtl_alt = min(self.params["RTL_RETURN_ALT"], math.hypot(p[0], p[1]))
        if self.rtl_phase == "climb":
            self.target = np.array([p[0], p[1], min(p[2], -rtl_alt)])
            if abs(p[2] - self.target[2]) < 0.01 and abs(self.body.velocity_ned_mps[2]) < 0.05:
                self.rtl_phase = "return"
        if self.rtl_phase == "return":
            self.target = np.array([0.0, 0.0, p[2] if self.target is None else self.target[2]])
            if math.hypot(p[0], p[1]) < 0.1:
                self.rtl_phase = "loiter"
                self.rtl_loiter_s = self.params["RTL_LOIT_TIME"] / 1000 if ardupilot else 0.0
        if self.rtl_phase == "loiter":
            self.rtl_loiter_s -= dt_s
            if self.rtl_loiter_s <= 0:
                self.rtl_phase = "land"
        if self.rtl_phase == "land":
            self.target = np.array([0.0, 0.0, 0.0])
