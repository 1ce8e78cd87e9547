"""Standard-modes microservice (https://mavlink.io/en/services/standard_modes.html) as PX4 v1.15+ implements it,
docs/px4-compatibility.md §1.6.

- AVAILABLE_MODES (435) on REQUEST_MESSAGE, param2 = the mode's index (1..count) or 0 for all of them, one message
  per mode in PX4's order (its nav_state numbering), each with PX4's custom_mode, standard mode, properties and,
  for a mode that is not a standard one, PX4's name (PX4 mavlink/streams/AVAILABLE_MODES.hpp).
- CURRENT_MODE (436): a stream (streams/current_mode.py) and, here, a broadcast on every mode change.
- AVAILABLE_MODES_MONITOR (437): its seq bumps when the set of modes the vehicle reports changes; the stream
  (streams/available_modes_monitor.py) sends nothing before the first change, as PX4's.
- MAV_CMD_DO_SET_STANDARD_MODE (262): the mode mapped from the standard mode (PX4 lib/modes/standard_modes.hpp
  ``getNavStateFromStandardMode``), through the vehicle's own mode switch and its refusals (the ones DO_SET_MODE
  meets). Answers as PX4's Commander.cpp: FAILED for a standard mode the vehicle does not fly,
  TEMPORARILY_REJECTED when the switch is refused, each with the reason in a STATUSTEXT.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode, StandardMode
from autopilot.mavlink import dialect
from autopilot.mavlink.commands import Command, Result
from autopilot.mavlink.port import Handler, Port, Sender, Service
from autopilot.mavlink.streams import current_mode


@dataclass(frozen=True)
class AvailableMode:
    """The fields of one AVAILABLE_MODES message."""

    index: int  # 1..count
    count: int
    standard_mode: int
    custom_mode: int
    properties: int  # MAV_MODE_PROPERTY bits
    name: str  # PX4 names only the modes that are not standard ones; a ground station names those itself


def properties(mode: Mode) -> int:
    """MAV_MODE_PROPERTY bits as PX4 sets them: ADVANCED per mode_util::isAdvanced, NOT_USER_SELECTABLE for the
    modes outside can_set_nav_states_mask."""
    p = mode.px4
    return (dialect.MAV_MODE_PROPERTY_ADVANCED if p.advanced else 0) | (
        0 if p.user_selectable else dialect.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
    )


def available_modes(modes: Iterable[Mode]) -> list[AvailableMode]:
    """The AVAILABLE_MODES of a vehicle flying ``modes``: ordered by PX4 nav_state, indexed from 1."""
    ordered = sorted(set(modes), key=lambda mode: mode.px4.nav_state)
    n = len(ordered)
    return [
        AvailableMode(
            i,
            n,
            int(mode.standard_mode),
            mode.custom_mode,
            properties(mode),
            mode.px4.name if mode.standard_mode == StandardMode.NON_STANDARD else "",
        )
        for i, mode in enumerate(ordered, 1)
    ]


def _send(mav, a: AvailableMode) -> None:
    dialect.send_available_modes(mav, a.count, a.index, a.standard_mode, a.custom_mode, a.properties, a.name)


def request_available_modes(port: Port, link: Sender, c: Command) -> Result:
    """REQUEST_MESSAGE(AVAILABLE_MODES): param2 0 (or NaN, an unused parameter as MAVSDK sends it) for every mode,
    1..count for one; anything else DENIED, as PX4 denies an index beyond the count."""
    modes = available_modes(port.vehicle.available_modes)
    raw = c.params[1]
    index = 0 if math.isnan(raw) else round(raw) if math.isfinite(raw) else -1
    if not 0 <= index <= len(modes):
        return Result(m.MAV_RESULT_DENIED, f"available modes: no mode index {raw:g} (1-{len(modes)}, 0 all)")
    chosen = modes if index == 0 else [modes[index - 1]]

    def reply() -> None:
        for a in chosen:
            _send(link.mav, a)

    return Result(m.MAV_RESULT_ACCEPTED, then=reply)


def set_standard_mode(port: Port, link: Sender, c: Command) -> Result:
    raw = c.params[0]
    if not math.isfinite(raw):
        return Result(m.MAV_RESULT_FAILED, "set standard mode: param1 must be a standard mode")
    number = round(raw)
    mode = Mode.from_standard_mode(number)
    if mode is None or mode not in port.vehicle.available_modes:
        name = StandardMode(number).name if number in StandardMode._value2member_map_ else str(number)
        return Result(m.MAV_RESULT_FAILED, f"set standard mode: {name} not supported")
    ok, why = port.vehicle.set_mode(mode)
    return Result(m.MAV_RESULT_ACCEPTED) if ok else Result(m.MAV_RESULT_TEMPORARILY_REJECTED, why)


class StandardModesService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self._modes = frozenset(port.vehicle.available_modes)
        self._seq = 0
        self._changed = False  # PX4 sends AVAILABLE_MODES_MONITOR only after a first change
        self._mode: Mode | None = None

    def handlers(self) -> dict[str, Handler]:
        return {}  # its commands go through the command service (interface.py registers them)

    @property
    def monitor_seq(self) -> int | None:
        """AVAILABLE_MODES_MONITOR's seq, None until the set of modes has changed."""
        return self._seq if self._changed else None

    def poll(self, now: float) -> None:
        v = self.port.vehicle
        modes = frozenset(v.available_modes)
        if modes != self._modes:
            self._modes = modes
            self._seq = (self._seq + 1) & 0xFF
            self._changed = True
            seq = self._seq
            self.port.broadcast(lambda mav: dialect.send_available_modes_monitor(mav, seq))
        mode = v.mode
        if self._mode is not None and mode is not self._mode:
            self.port.broadcast(lambda mav: current_mode.send_mode(mav, mode))
        self._mode = mode
