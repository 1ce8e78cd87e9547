"""The shared HEARTBEAT / SYS_STATUS decode the fleet, the SITL launcher and the dashboards read vehicles with."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.common.vehicle_status import armable, autopilot_heartbeat


def _heartbeat(autopilot: int, base_mode: int, custom_mode: int) -> object:
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_QUADROTOR, autopilot, base_mode, custom_mode, m.MAV_STATE_ACTIVE, 3)


def test_an_armed_px4_heartbeat_reads_as_armed_in_its_mode():
    hb = autopilot_heartbeat(_heartbeat(m.MAV_AUTOPILOT_PX4, m.MAV_MODE_FLAG_SAFETY_ARMED, Mode.MISSION.custom_mode))
    assert hb is not None and hb.armed and hb.mode == "MISSION" and hb.custom_mode == Mode.MISSION.custom_mode
    assert hb.system_status == m.MAV_STATE_ACTIVE and hb.vehicle_type == m.MAV_TYPE_QUADROTOR


def test_another_autopilot_has_no_px4_mode_name_and_a_camera_is_not_the_vehicle():
    other = autopilot_heartbeat(_heartbeat(m.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, Mode.MISSION.custom_mode))
    assert other is not None and other.mode is None and not other.armed
    assert autopilot_heartbeat(_heartbeat(m.MAV_AUTOPILOT_INVALID, 0, 0)) is None


def test_the_prearm_bit_of_sys_status_is_the_armable_state():
    def sys_status(health: int) -> object:
        return m.MAVLink_sys_status_message(0, 0, health, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)

    assert armable(sys_status(m.MAV_SYS_STATUS_PREARM_CHECK)) is True
    assert armable(sys_status(m.MAV_SYS_STATUS_SENSOR_3D_GYRO)) is False
    assert armable(_heartbeat(m.MAV_AUTOPILOT_PX4, 0, 0)) is None
    assert autopilot_heartbeat(sys_status(0)) is None
