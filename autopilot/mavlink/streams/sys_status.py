"""SYS_STATUS (1): sensor present/enabled/health bits; PREARM_CHECK healthy only while arming is allowed."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream

SENSORS = (
    m.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | m.MAV_SYS_STATUS_SENSOR_3D_MAG
    | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | m.MAV_SYS_STATUS_SENSOR_GPS
    | m.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | m.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | m.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | m.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | m.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | m.MAV_SYS_STATUS_AHRS
)
PREARM = m.MAV_SYS_STATUS_PREARM_CHECK


MONITORED = (
    m.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | m.MAV_SYS_STATUS_SENSOR_3D_MAG
    | m.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | m.MAV_SYS_STATUS_SENSOR_GPS
)


def send(mav, t) -> bool:
    health = SENSORS | (PREARM if t.armable else 0)
    if t.sensors_health != -1:  # the health monitor's judgement of the five sensors it watches
        health = (health & ~MONITORED) | (t.sensors_health & MONITORED)
    if t.failsafe:
        health &= ~(m.MAV_SYS_STATUS_SENSOR_3D_GYRO | m.MAV_SYS_STATUS_SENSOR_3D_ACCEL | m.MAV_SYS_STATUS_AHRS)
    mav.sys_status_send(
        SENSORS | PREARM,
        SENSORS | PREARM,
        health,
        200,
        round(t.battery_voltage * 1000),
        round(t.battery_current * 100),
        round(t.battery_remaining * 100),
        0,
        0,
        0,
        0,
        0,
        0,
    )
    return True


STREAM = Stream("SYS_STATUS", m.MAVLINK_MSG_ID_SYS_STATUS, 1.0, 5.0, send)
