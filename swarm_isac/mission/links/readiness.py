"""What a MAVLink vehicle tells about being ready to fly and how fast it flies.

Ready: an EKF origin (GPS_GLOBAL_ORIGIN, else HOME_POSITION), a position estimate
(LOCAL_POSITION_NED) and, where SYS_STATUS reports the pre-arm bit
(MAV_SYS_STATUS_PREARM_CHECK present; PX4 sets only its health bit), pre-arm checks
passing. Speeds: the autopilot's own parameters, read by name -- ArduCopter's classic names
(cm, cm/s, ms) and the SI names of 4.7 where it renamed them; PX4's MPC_* and RTL_* (m,
m/s) -- over the family's defaults.
"""

from __future__ import annotations

import dataclasses

from swarm_isac.mission.links.base import PX4_SPEEDS, FlightSpeeds

PREARM_CHECK = 0x10000000  # MAV_SYS_STATUS_PREARM_CHECK

# parameter -> (FlightSpeeds field, divisor to SI); later names win over earlier ones
SPEED_PARAMS: dict[str, dict[str, tuple[str, float]]] = {
    "ardupilot": {
        "WPNAV_SPEED_UP": ("climb_mps", 100.0),
        "WPNAV_SPEED_DN": ("descent_mps", 100.0),
        "LAND_SPEED_HIGH": ("land_speed_high", 100.0),
        "LAND_SPEED": ("land_mps", 100.0),
        "LAND_ALT_LOW": ("land_alt_low_m", 100.0),
        "WPNAV_SPEED": ("horizontal_mps", 100.0),
        "RTL_SPEED": ("rtl_speed", 100.0),
        "RTL_ALT": ("return_altitude_m", 100.0),
        "RTL_LOIT_TIME": ("return_hover_s", 1000.0),
        "LAND_SPD_HIGH_MS": ("land_speed_high", 1.0),  # ArduCopter 4.7 names
        "LAND_SPD_MS": ("land_mps", 1.0),
        "LAND_ALT_LOW_M": ("land_alt_low_m", 1.0),
        "RTL_SPEED_MS": ("rtl_speed", 1.0),
        "RTL_ALT_M": ("return_altitude_m", 1.0),
    },
    "px4": {
        "MPC_Z_VEL_MAX_UP": ("climb_mps", 1.0),
        "MPC_Z_VEL_MAX_DN": ("descent_mps", 1.0),
        "MPC_LAND_SPEED": ("land_mps", 1.0),
        "MPC_XY_CRUISE": ("horizontal_mps", 1.0),
        "RTL_RETURN_ALT": ("return_altitude_m", 1.0),
    },
}
DEFAULT_SPEEDS = {"ardupilot": FlightSpeeds(), "px4": PX4_SPEEDS}


def speeds_from_params(flavour: str, values: dict[str, float]) -> FlightSpeeds:
    """FlightSpeeds from the parameters the vehicle reported (name -> value as sent)."""
    fields: dict[str, float] = {}
    for name, (field, divisor) in SPEED_PARAMS[flavour].items():
        if name in values:
            fields[field] = values[name] / divisor
    high, rtl = fields.pop("land_speed_high", 0.0), fields.pop("rtl_speed", 0.0)
    speeds = dataclasses.replace(DEFAULT_SPEEDS[flavour], **fields)
    if high > 0:  # ArduCopter: 0 = descend at WPNAV_SPEED_DN above LAND_ALT_LOW
        speeds = dataclasses.replace(speeds, descent_mps=high)
    if rtl > 0:  # ArduCopter: 0 = fly home at WPNAV_SPEED
        speeds = dataclasses.replace(speeds, horizontal_mps=rtl)
    if min(speeds.climb_mps, speeds.descent_mps, speeds.land_mps, speeds.horizontal_mps) <= 0:
        return DEFAULT_SPEEDS[flavour]  # a nonsensical report: keep the defaults
    return speeds


def speeds_known(flavour: str, values: dict[str, float]) -> bool:
    """Whether every speed the vehicle has a parameter for has been reported under one of
    its names (an autopilot knows either ArduCopter's classic names or 4.7's)."""
    fields: dict[str, bool] = {}
    for name, (field, _) in SPEED_PARAMS[flavour].items():
        fields[field] = fields.get(field, False) or name in values
    return all(fields.values())


def prearm_passing(msg, flavour: str = "ardupilot") -> bool | None:
    """SYS_STATUS -> whether pre-arm checks pass (None: the vehicle does not report it).
    PX4 sets only the health bit, never the present one, so for PX4 the health bit rules."""
    if flavour != "px4" and not msg.onboard_control_sensors_present & PREARM_CHECK:
        return None
    return bool(msg.onboard_control_sensors_health & PREARM_CHECK)


def missing_items(origin: bool, position: bool, prearm: bool | None, why: str) -> list[str]:
    """The readiness items still missing, in the order a vehicle gets them."""
    out = []
    if not origin:
        out.append("EKF origin")
    if not position:
        out.append("position estimate")
    if prearm is False:
        out.append(f"pre-arm checks ({why})" if why else "pre-arm checks")
    return out
