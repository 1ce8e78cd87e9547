"""BATTERY_STATUS (147): the simple battery model (autopilot/battery.py), voltages per cell, as id 0; then each
battery another component of the vehicle reports (autopilot/mavlink/battery_service.py) with its own id."""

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
    for b in t.batteries:
        mav.battery_status_send(
            b.id,
            b.battery_function,
            b.type,
            b.temperature,
            list(b.voltages),
            b.current_battery,
            b.current_consumed,
            b.energy_consumed,
            b.battery_remaining,
        )
    return True


STREAM = Stream("BATTERY_STATUS", m.MAVLINK_MSG_ID_BATTERY_STATUS, 0.5, 0.5, send)
