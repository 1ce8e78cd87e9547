"""Every telemetry stream by message id: the table links schedule and REQUEST_MESSAGE answers from."""

from __future__ import annotations

from autopilot.mavlink.streams import (
    actuator_output_status,
    asmc_debug,
    attitude,
    attitude_quaternion,
    attitude_target,
    available_modes_monitor,
    battery_status,
    current_mode,
    extended_sys_state,
    global_position_int,
    gps_raw_int,
    heartbeat,
    highres_imu,
    hil_state_quaternion,
    home_position,
    local_position_ned,
    mission_current,
    orbit_execution_status,
    scaled_imu,
    scaled_pressure,
    servo_output_raw,
    sys_status,
    vfr_hud,
)
from autopilot.mavlink.streams.stream import Stream

_MODULES = (
    heartbeat,
    sys_status,
    attitude,
    attitude_quaternion,
    attitude_target,
    local_position_ned,
    global_position_int,
    gps_raw_int,
    home_position,
    extended_sys_state,
    vfr_hud,
    hil_state_quaternion,
    asmc_debug,
    mission_current,
    battery_status,
    highres_imu,
    scaled_imu,
    scaled_pressure,
    servo_output_raw,
    actuator_output_status,
    current_mode,
    available_modes_monitor,
    orbit_execution_status,
)
STREAMS: dict[int, Stream] = {mod.STREAM.msg_id: mod.STREAM for mod in _MODULES}
