"""Zenoh key expressions of the simulator link: the one place that names them (docs/conventions.md, Simulator link).

    vehicle/<id>/sensors/imu          HIL_SENSOR            sim → autopilot, every step, published last
    vehicle/<id>/sensors/gps          HIL_GPS               sim → autopilot, at the GPS rate
    vehicle/<id>/sensors/truth        ODOMETRY              sim → autopilot, every step (ideal feedback, logs)
    vehicle/<id>/actuators/motors     HIL_ACTUATOR_CONTROLS autopilot → sim, echoes the sensor time_usec
    vehicle/<id>/controller/state     DEBUG_FLOAT_ARRAY     autopilot → sim, the controller's per-step state
    vehicle/<id>/failures             COMMAND_LONG          autopilot → sim, MAV_CMD_INJECT_FAILURE, published just
                                                            before the actuator message of the step it starts at
    vehicle/<id>/alive/{sim,autopilot} liveliness tokens
    vehicle/<id>/status/{sim,autopilot} JSON status (events, failsafes, loop statistics), about 1 Hz

Every payload except status is one MAVLink 2 frame (autopilot.common.simlink.messages); the Zenoh attachment is the
step number as a little-endian u64.
"""

from __future__ import annotations

import struct

SENSORS_IMU = "sensors/imu"
SENSORS_GPS = "sensors/gps"
SENSORS_TRUTH = "sensors/truth"
ACTUATORS = "actuators/motors"
CONTROLLER_STATE = "controller/state"
FAILURES = "failures"  # autopilot → sim: INJECT_FAILURE frames
ALIVE_SIM = "alive/sim"
ALIVE_AUTOPILOT = "alive/autopilot"
STATUS_SIM = "status/sim"
STATUS_AUTOPILOT = "status/autopilot"

_STEP = struct.Struct("<Q")

MAX_VEHICLE_ID = 244  # docs/conventions.md, Identity, ports, fleets: vehicle id = MAVLink sysid, 1–244


def check_vehicle_id(vehicle_id: int) -> int:
    if not 1 <= vehicle_id <= MAX_VEHICLE_ID:
        raise ValueError(f"vehicle id must be 1–{MAX_VEHICLE_ID}, not {vehicle_id}")
    return vehicle_id


def key(vehicle_id: int, name: str) -> str:
    return f"vehicle/{vehicle_id}/{name}"


def sensors_wildcard(vehicle_id: int) -> str:
    return f"vehicle/{vehicle_id}/sensors/**"


def alive_wildcard(vehicle_id: int) -> str:
    return f"vehicle/{vehicle_id}/alive/**"


def pack_step(step: int) -> bytes:
    return _STEP.pack(step)


def unpack_step(data: bytes | None) -> int | None:
    if data is None or len(data) != _STEP.size:
        return None
    return _STEP.unpack(data)[0]
