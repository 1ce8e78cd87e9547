"""Batteries other components of this vehicle report (BATTERY_STATUS from a smart battery, a power module on a
companion computer, …), taken in as PX4's mavlink receiver takes them (handle_message_battery_status): only from
this system's other components, never from another system or from the autopilot itself, and never a payload's
battery (MAV_BATTERY_FUNCTION_PAYLOAD: it does not power the vehicle). Each battery id is one battery, its last
report kept as received (temperature, cells, charge); the autopilot's BATTERY_STATUS stream then reports them
after its own (id 0), as PX4 republishes each battery_status instance, at most MAX_EXTERNAL of them (PX4's
battery_status instances beside its own; a new id past that is ignored). The messages themselves are also
forwarded to the other links, by the interface's forwarding rule.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.port import Handler, Port, Sender, Service

MAX_EXTERNAL = 3
AUTOPILOT_COMPID = 1


class Battery(NamedTuple):
    """A BATTERY_STATUS's fields, as the autopilot sends them again."""

    id: int
    battery_function: int
    type: int
    temperature: int
    voltages: tuple[int, ...]
    current_battery: int
    current_consumed: int
    energy_consumed: int
    battery_remaining: int


class BatteryService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self.batteries: dict[int, Battery] = {}  # by battery id, in order of arrival

    def handlers(self) -> dict[str, Handler]:
        return {"BATTERY_STATUS": self._on_battery}

    def _on_battery(self, link: Sender, msg: Any) -> None:
        if msg.get_srcSystem() != self.port.sysid or msg.get_srcComponent() == AUTOPILOT_COMPID:
            return
        if msg.battery_function == m.MAV_BATTERY_FUNCTION_PAYLOAD or msg.id == 0:  # 0: the autopilot's own
            return
        if msg.id not in self.batteries and len(self.batteries) >= MAX_EXTERNAL:
            return
        self.batteries[msg.id] = Battery(
            msg.id,
            msg.battery_function,
            msg.type,
            msg.temperature,
            tuple(msg.voltages),
            msg.current_battery,
            msg.current_consumed,
            msg.energy_consumed,
            msg.battery_remaining,
        )
