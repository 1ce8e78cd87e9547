"""The logged topics: PX4's uORB message formats (names and fields as PX4's msg/*.msg, so Flight Review's and
PlotJuggler's standard views find them) and how each is filled from one control step, plus ``asmc_status``.

Each :class:`Topic` has PX4's default-profile interval (src/modules/logger/logged_topics.cpp; 0: every step) and
a ``sample`` that returns the flattened field values for a step, or None when the topic has nothing new (the GPS
between fixes). Fields PX4 has and this vehicle has no source for are logged as PX4's neutral value (0, NaN,
false); docs/px4-compatibility.md lists them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

from autopilot.commander import Setpoint
from autopilot.common.geo import ned_to_geodetic
from autopilot.common.rotations import euler_zyx_from_quat, yaw_from_quat
from autopilot.common.simlink.messages import FLAG_LARGE_ERROR, FLAG_SATURATED, HilGps, Slots
from autopilot.common.ulog import Field, Format, fields
from autopilot.control.sticks import Sticks
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.mavlink.streams.servo_output_raw import pwm
from autopilot.mavlink.telemetry import Telemetry

if TYPE_CHECKING:
    from autopilot.flight_controller import FlightController

NAN = math.nan
GRAVITY = 9.80665


class LogInput(NamedTuple):
    """What one control step offers the logger."""

    t_us: int  # the step's sensor time: the vehicle's boot clock
    tel: Telemetry
    gps: HilGps | None  # a fix stamped this step
    setpoint: Setpoint | None
    sticks: Sticks | None
    values: tuple[float, ...] | None  # the controller state (messages.Slots)
    sysid: int

    @classmethod
    def of(
        cls, fc: FlightController, t_us: int, gps: HilGps | None, values: tuple[float, ...] | None, sysid: int
    ) -> LogInput:
        """What the step just taken at ``t_us`` offers: the flight controller's state and its controller state."""
        return cls(t_us, telemetry_from(fc, values), gps, fc.last_setpoint, fc.commander.manual.sticks, values, sysid)


Sample = Callable[[LogInput], tuple | None]


@dataclass(frozen=True)
class Topic:
    fmt: Format
    interval_ms: int  # PX4's default profile; 0: every update
    sample: Sample
    high_rate_ms: int | None = None  # SDLOG_PROFILE's high-rate set (bit 4), when it changes the interval


def _q(tel: Telemetry) -> tuple[float, float, float, float]:
    return tel.q


def _ts(i: LogInput) -> tuple[int, int]:
    return i.t_us, i.t_us  # timestamp, timestamp_sample


# --- formats (PX4 msg/*.msg; padding fields are left out, ULog needs none) ---------------------------------------

VEHICLE_ATTITUDE = Format(
    "vehicle_attitude",
    fields(
        "uint64_t timestamp; uint64_t timestamp_sample; float[4] q; float[4] delta_q_reset; uint8_t quat_reset_counter"
    ),
)
VEHICLE_ATTITUDE_SETPOINT = Format(
    "vehicle_attitude_setpoint",
    fields(
        "uint64_t timestamp; float roll_body; float pitch_body; float yaw_body; float yaw_sp_move_rate; float[4] q_d; "
        "float[3] thrust_body"
    ),
)
VEHICLE_RATES_SETPOINT = Format(
    "vehicle_rates_setpoint",
    fields("uint64_t timestamp; float roll; float pitch; float yaw; float[3] thrust_body; bool reset_integral"),
)
VEHICLE_ANGULAR_VELOCITY = Format(
    "vehicle_angular_velocity",
    fields("uint64_t timestamp; uint64_t timestamp_sample; float[3] xyz; float[3] xyz_derivative"),
)
VEHICLE_LOCAL_POSITION = Format(
    "vehicle_local_position",
    fields(
        "uint64_t timestamp; uint64_t timestamp_sample; bool xy_valid; bool z_valid; bool v_xy_valid; bool v_z_valid; "
        "float x; float y; float z; float[2] delta_xy; uint8_t xy_reset_counter; float delta_z; "
        "uint8_t z_reset_counter; "
        "float vx; float vy; float vz; float z_deriv; float[2] delta_vxy; uint8_t vxy_reset_counter; float delta_vz; "
        "uint8_t vz_reset_counter; float ax; float ay; float az; float heading; float delta_heading; "
        "uint8_t heading_reset_counter; bool heading_good_for_control; bool xy_global; bool z_global; "
        "uint64_t ref_timestamp; double ref_lat; double ref_lon; float ref_alt; float dist_bottom; "
        "bool dist_bottom_valid; uint8_t dist_bottom_sensor_bitfield; float eph; float epv; float evh; float evv; "
        "bool dead_reckoning; float vxy_max; float vz_max; float hagl_min; float hagl_max"
    ),
)
VEHICLE_LOCAL_POSITION_SETPOINT = Format(
    "vehicle_local_position_setpoint",
    fields(
        "uint64_t timestamp; float x; float y; float z; float vx; float vy; float vz; float[3] acceleration; "
        "float[3] thrust; float yaw; float yawspeed"
    ),
)
VEHICLE_GLOBAL_POSITION = Format(
    "vehicle_global_position",
    fields(
        "uint64_t timestamp; uint64_t timestamp_sample; double lat; double lon; float alt; float alt_ellipsoid; "
        "float delta_alt; uint8_t lat_lon_reset_counter; uint8_t alt_reset_counter; float eph; float epv; "
        "float terrain_alt; bool terrain_alt_valid; bool dead_reckoning"
    ),
)
VEHICLE_GPS_POSITION = Format(
    "vehicle_gps_position",
    fields(
        "uint64_t timestamp; uint64_t timestamp_sample; uint32_t device_id; double latitude_deg; double longitude_deg; "
        "double altitude_msl_m; double altitude_ellipsoid_m; float s_variance_m_s; float c_variance_rad; "
        "uint8_t fix_type; float eph; float epv; float hdop; float vdop; int32_t noise_per_ms; "
        "uint16_t automatic_gain_control; uint8_t jamming_state; int32_t jamming_indicator; uint8_t spoofing_state; "
        "float vel_m_s; float vel_n_m_s; float vel_e_m_s; float vel_d_m_s; float cog_rad; bool vel_ned_valid; "
        "int32_t timestamp_time_relative; uint64_t time_utc_usec; uint8_t satellites_used; float heading; "
        "float heading_offset; float heading_accuracy"
    ),
)
SENSOR_COMBINED = Format(
    "sensor_combined",
    fields(
        "uint64_t timestamp; float[3] gyro_rad; uint32_t gyro_integral_dt; int32_t accelerometer_timestamp_relative; "
        "float[3] accelerometer_m_s2; uint32_t accelerometer_integral_dt; uint8_t accelerometer_clipping; "
        "uint8_t gyro_clipping; uint8_t accel_calibration_count; uint8_t gyro_calibration_count"
    ),
)
ACTUATOR_MOTORS = Format(
    "actuator_motors",
    fields("uint64_t timestamp; uint64_t timestamp_sample; uint16_t reversible_flags; float[12] control"),
)
ACTUATOR_OUTPUTS = Format("actuator_outputs", fields("uint64_t timestamp; uint32_t noutputs; float[16] output"))
VEHICLE_STATUS = Format(
    "vehicle_status",
    fields(
        "uint64_t timestamp; uint64_t armed_time; uint64_t takeoff_time; uint8_t arming_state; "
        "uint8_t latest_arming_reason; uint8_t latest_disarming_reason; uint64_t nav_state_timestamp; "
        "uint8_t nav_state_user_intention; uint8_t nav_state; uint8_t executor_in_charge; "
        "uint32_t valid_nav_states_mask; uint32_t can_set_nav_states_mask; uint16_t failure_detector_status; "
        "uint8_t hil_state; uint8_t vehicle_type; bool failsafe; bool failsafe_and_user_took_over; "
        "uint8_t failsafe_defer_state; bool gcs_connection_lost; uint8_t gcs_connection_lost_counter; "
        "bool high_latency_data_link_lost; bool is_vtol; bool is_vtol_tailsitter; bool in_transition_mode; "
        "bool in_transition_to_fw; uint8_t system_type; uint8_t system_id; uint8_t component_id; "
        "bool safety_button_available; bool safety_off; bool power_input_valid; bool usb_connected; "
        "bool open_drone_id_system_present; bool open_drone_id_system_healthy; bool parachute_system_present; "
        "bool parachute_system_healthy; bool rc_calibration_in_progress; bool calibration_enabled; "
        "bool pre_flight_checks_pass"
    ),
)
BATTERY_STATUS = Format(
    "battery_status",
    fields(
        "uint64_t timestamp; bool connected; float voltage_v; float current_a; float current_average_a; "
        "float discharged_mah; float remaining; float scale; float time_remaining_s; float temperature; "
        "uint8_t cell_count; uint8_t source; uint8_t priority; uint16_t capacity; uint16_t cycle_count; "
        "uint16_t average_time_to_empty; uint16_t serial_number; uint16_t manufacture_date; uint16_t state_of_health; "
        "uint16_t max_error; uint8_t id; uint16_t interface_error; float[14] voltage_cell_v; "
        "float max_cell_voltage_delta; bool is_powering_off; bool is_required; uint16_t faults; uint8_t warning"
    ),
)
MANUAL_CONTROL_SETPOINT = Format(
    "manual_control_setpoint",
    fields(
        "uint64_t timestamp; uint64_t timestamp_sample; bool valid; uint8_t data_source; float roll; float pitch; "
        "float yaw; float throttle; float flaps; float aux1; float aux2; float aux3; float aux4; float aux5; "
        "float aux6; bool sticks_moving; uint16_t buttons"
    ),
)
POSITION_SETPOINT = Format(
    "position_setpoint",
    fields(
        "uint64_t timestamp; bool valid; uint8_t type; float vx; float vy; float vz; double lat; double lon; "
        "float alt; float yaw; float loiter_radius; float loiter_minor_radius; "
        "bool loiter_direction_counter_clockwise; "
        "float loiter_orientation; uint8_t loiter_pattern; float acceptance_radius; float alt_acceptance_radius; "
        "float cruising_speed; bool gliding_enabled; float cruising_throttle"
    ),
)
POSITION_SETPOINT_TRIPLET = Format(
    "position_setpoint_triplet",
    (
        Field("uint64_t", "timestamp"),
        Field(POSITION_SETPOINT, "previous"),
        Field(POSITION_SETPOINT, "current"),
        Field(POSITION_SETPOINT, "next"),
    ),
)
_FAILSAFE_REQUIREMENTS = (
    "angular_velocity",
    "attitude",
    "local_alt",
    "local_position",
    "local_position_relaxed",
    "global_position",
    "global_position_relaxed",
    "mission",
    "offboard_signal",
    "home_position",
    "wind_and_flight_time_compliance",
    "prevent_arming",
    "manual_control",
    "other",
)
_FAILSAFE_CONDITIONS = (
    "angular_velocity_invalid",
    "attitude_invalid",
    "local_altitude_invalid",
    "local_position_invalid",
    "local_position_invalid_relaxed",
    "local_velocity_invalid",
    "global_position_invalid",
    "global_position_invalid_relaxed",
    "auto_mission_missing",
    "offboard_control_signal_lost",
    "home_position_invalid",
    "manual_control_signal_lost",
    "gcs_connection_lost",
)
_FAILSAFE_TAIL = (
    "battery_low_remaining_time",
    "battery_unhealthy",
    "geofence_breached",
    "mission_failure",
    "vtol_fixed_wing_system_failure",
    "wind_limit_exceeded",
    "flight_time_limit_exceeded",
    "position_accuracy_low",
    "navigator_failure",
    "fd_critical_failure",
    "fd_esc_arming_failure",
    "fd_imbalanced_prop",
    "fd_motor_failure",
)
FAILSAFE_FLAGS = Format(
    "failsafe_flags",
    (
        Field("uint64_t", "timestamp"),
        *(Field("uint32_t", f"mode_req_{r}") for r in _FAILSAFE_REQUIREMENTS),
        *(Field("bool", c) for c in _FAILSAFE_CONDITIONS),
        Field("uint8_t", "battery_warning"),
        *(Field("bool", c) for c in _FAILSAFE_TAIL),
    ),
)
ASMC_STATUS = Format(
    "asmc_status",
    fields(
        "uint64_t timestamp; float[3] s; float[3] ka; float[3] torque; float[3] gibbs; float[4] q_ref; "
        "float[3] rate_ref; float[3] rate_ref_derivative; float error_angle; bool saturated; bool large_error"
    ),
)


# --- samplers ----------------------------------------------------------------------------------------------------


def _attitude(i: LogInput) -> tuple:
    return (*_ts(i), *_q(i.tel), 0.0, 0.0, 0.0, 0.0, 0)


def _attitude_setpoint(i: LogInput) -> tuple:
    q_d = i.tel.q_ref
    roll, pitch, yaw = euler_zyx_from_quat(q_d)
    return (i.t_us, roll, pitch, yaw, NAN, *q_d, 0.0, 0.0, -i.tel.thrust_normalized)


def _rates_setpoint(i: LogInput) -> tuple:
    return (i.t_us, *i.tel.rate_ref, 0.0, 0.0, -i.tel.thrust_normalized, False)


def _angular_velocity(i: LogInput) -> tuple:
    return (*_ts(i), *i.tel.rates, NAN, NAN, NAN)


def _local_position(i: LogInput) -> tuple:
    t = i.tel
    (x, y, z), (vx, vy, vz) = t.position, t.velocity
    h = t.home
    imu = t.imu
    acc = imu.accel if imu is not None else (NAN, NAN, NAN)
    valid = t.failsafe is None or "position" not in t.failsafe
    return (
        *_ts(i),
        valid,
        True,
        valid,
        True,
        x,
        y,
        z,
        0.0,
        0.0,
        0,
        0.0,
        0,
        vx,
        vy,
        vz,
        vz,
        0.0,
        0.0,
        0,
        0.0,
        0,
        *acc,
        yaw_from_quat(t.q),
        0.0,
        0,
        True,
        True,
        True,
        0,
        h.lat,
        h.lon,
        h.alt,
        NAN,
        False,
        0,
        NAN,
        NAN,
        NAN,
        NAN,
        not valid,
        NAN,
        NAN,
        NAN,
        NAN,
    )


def _local_position_setpoint(i: LogInput) -> tuple | None:
    sp = i.setpoint
    if sp is None or sp.idle:
        return None
    return (i.t_us, *sp.position, *sp.velocity, *sp.acceleration, 0.0, 0.0, -i.tel.thrust_normalized, sp.yaw, NAN)


def _global_position(i: LogInput) -> tuple:
    t = i.tel
    g = ned_to_geodetic(t.home, *t.position)
    return (*_ts(i), g.lat, g.lon, g.alt, g.alt, 0.0, 0, 0, NAN, NAN, t.home.alt, True, False)


def _gps(i: LogInput) -> tuple | None:
    g = i.gps
    if g is None:
        return None
    vn, ve, vd = g.velocity
    return (
        i.t_us,
        i.t_us,
        0,
        g.lat,
        g.lon,
        g.alt,
        g.alt,
        NAN,
        NAN,
        g.fix_type,
        g.eph,
        g.epv,
        NAN,
        NAN,
        0,
        0,
        0,
        0,
        0,
        math.hypot(vn, ve),
        vn,
        ve,
        vd,
        math.atan2(ve, vn),
        True,
        0,
        0,
        g.satellites,
        NAN,
        NAN,
        NAN,
    )


def _sensor_combined(i: LogInput) -> tuple | None:
    s = i.tel.imu
    if s is None:
        return None
    return (i.t_us, *s.gyro, 10000, 0, *s.accel, 10000, 0, 0, 1, 1)


def _motors(i: LogInput) -> tuple | None:
    a = i.tel.actuators
    if a is None:
        return None
    return (*_ts(i), 0, *a.motors, *(NAN,) * 8)


def _outputs(i: LogInput) -> tuple | None:
    a = i.tel.actuators
    if a is None:
        return None
    return (i.t_us, 4, *(float(pwm(u, a.armed)) for u in a.motors), *(0.0,) * 12)


def _status(i: LogInput) -> tuple:
    t = i.tel
    nav = t.mode.px4.nav_state
    return (
        i.t_us,
        0,
        0,
        2 if t.armed else 1,
        0,
        0,
        0,
        nav,
        nav,
        0,
        0,
        0,
        0,
        1,
        1,
        t.failsafe is not None,
        False,
        0,
        False,
        0,
        False,
        False,
        False,
        False,
        False,
        2,
        i.sysid,
        1,
        False,
        True,
        True,
        False,
        False,
        False,
        False,
        False,
        False,
        False,
        t.armable,
    )


def _battery(i: LogInput) -> tuple:
    t = i.tel
    cells = 4
    warning = 0 if t.battery_remaining > 0.15 else 1 if t.battery_remaining > 0.07 else 2
    return (
        i.t_us,
        True,
        t.battery_voltage,
        t.battery_current,
        t.battery_current,
        t.battery_used_mah,
        t.battery_remaining,
        1.0,
        NAN,
        NAN,
        cells,
        0,
        0,
        5000,
        0,
        0,
        0,
        0,
        0,
        0,
        1,
        0,
        *(t.battery_voltage / cells,) * cells,
        *(0.0,) * (14 - cells),
        0.0,
        False,
        False,
        0,
        warning,
    )


def _manual(i: LogInput) -> tuple | None:
    s = i.sticks
    if s is None:
        return None
    return (*_ts(i), True, 3, s.roll, s.pitch, s.yaw, s.throttle, NAN, NAN, NAN, NAN, NAN, NAN, NAN, False, 0)


_NO_SETPOINT = (0, False, 0, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, False, NAN, 0, NAN, NAN, NAN, False, NAN)


def _triplet(i: LogInput) -> tuple | None:
    sp = i.setpoint
    if sp is None:
        return None
    g = ned_to_geodetic(i.tel.home, *sp.position)
    kind = 4 if sp.idle else 3 if sp.takeoff else 2  # SETPOINT_TYPE_IDLE, _TAKEOFF, _LOITER/_POSITION
    current = (
        i.t_us,
        True,
        kind,
        *sp.velocity,
        g.lat,
        g.lon,
        g.alt,
        sp.yaw,
        NAN,
        NAN,
        False,
        NAN,
        0,
        NAN,
        NAN,
        NAN if sp.speed_limit is None else sp.speed_limit,
        False,
        NAN,
    )
    return (i.t_us, *_NO_SETPOINT, *current, *_NO_SETPOINT)


def _failsafe_flags(i: LogInput) -> tuple:
    t = i.tel
    why = t.failsafe or ""
    conditions = {c: False for c in _FAILSAFE_CONDITIONS}
    conditions["local_position_invalid"] = conditions["global_position_invalid"] = "position" in why or "GPS" in why
    conditions["gcs_connection_lost"] = "GCS" in why or "link" in why.lower()
    conditions["manual_control_signal_lost"] = "manual" in why.lower() or "RC" in why
    conditions["home_position_invalid"] = False
    warning = 0 if t.battery_remaining > 0.15 else 1 if t.battery_remaining > 0.07 else 2
    return (i.t_us, *(0,) * len(_FAILSAFE_REQUIREMENTS), *conditions.values(), warning, *(False,) * len(_FAILSAFE_TAIL))


def _asmc(i: LogInput) -> tuple | None:
    v = i.values
    if v is None:
        return None
    flags = int(v[Slots.flags]) if math.isfinite(v[Slots.flags]) else 0
    return (
        i.t_us,
        *v[Slots.s],
        *v[Slots.Ka],
        *v[Slots.torque],
        *v[Slots.gibbs],
        *v[Slots.q_ref],
        *v[Slots.rate_ref],
        *v[Slots.accel_ref],
        v[Slots.error_angle],
        bool(flags & FLAG_SATURATED),
        bool(flags & FLAG_LARGE_ERROR),
    )


TOPICS: tuple[Topic, ...] = (
    Topic(VEHICLE_ATTITUDE, 50, _attitude, 0),
    Topic(VEHICLE_ATTITUDE_SETPOINT, 50, _attitude_setpoint, 0),
    Topic(VEHICLE_RATES_SETPOINT, 20, _rates_setpoint, 0),
    Topic(VEHICLE_ANGULAR_VELOCITY, 20, _angular_velocity, 0),
    Topic(VEHICLE_LOCAL_POSITION, 100, _local_position),
    Topic(VEHICLE_LOCAL_POSITION_SETPOINT, 100, _local_position_setpoint),
    Topic(VEHICLE_GLOBAL_POSITION, 200, _global_position),
    Topic(VEHICLE_GPS_POSITION, 100, _gps),
    Topic(SENSOR_COMBINED, 0, _sensor_combined),
    Topic(ACTUATOR_MOTORS, 100, _motors, 0),
    Topic(ACTUATOR_OUTPUTS, 100, _outputs),
    Topic(VEHICLE_STATUS, 500, _status),  # PX4 logs each publication: commander's 2 Hz heartbeat and changes
    Topic(BATTERY_STATUS, 200, _battery),
    Topic(MANUAL_CONTROL_SETPOINT, 200, _manual, 0),
    Topic(POSITION_SETPOINT_TRIPLET, 200, _triplet),
    Topic(FAILSAFE_FLAGS, 500, _failsafe_flags),  # as vehicle_status
    Topic(ASMC_STATUS, 20, _asmc, 0),
)
