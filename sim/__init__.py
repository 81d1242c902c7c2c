"""The built-in SITL-like MAVLink vehicle (see issue: MAVLink stub)."""
