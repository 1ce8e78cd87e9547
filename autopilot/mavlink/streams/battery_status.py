"""BATTERY_STATUS (147): the simple battery model (autopilot/battery.py), voltages per cell."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream

CELLS = 4


def send(mav, t) -> bool:
    cell_mv = round(t.battery_voltage * 1000 / CELLS)
    voltages = [cell_mv] * CELLS + [65535] * (10 - CELLS)
    mav.battery_status_send(
        0,
        m.MAV_BATTERY_FUNCTION_ALL,
        m.MAV_BATTERY_TYPE_LIPO,
        2500,
        voltages,
        round(t.battery_current * 100),
        round(t.battery_used_mah),
        -1,
        round(t.battery_remaining * 100),
    )
    return True


STREAM = Stream("BATTERY_STATUS", m.MAVLINK_MSG_ID_BATTERY_STATUS, 0.5, 0.5, send)
