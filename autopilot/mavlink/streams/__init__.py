"""Telemetry streams, one small module each (PX4's ``src/modules/mavlink/streams/`` layout).

A stream names its message id, its default rate on the ground-station link and on the API link (PX4's NORMAL and
ONBOARD defaults, mavlink-compat §1.2), and one ``send(mav, telemetry)`` function. SET_MESSAGE_INTERVAL only edits
a link's table of intervals; REQUEST_MESSAGE calls ``send`` once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autopilot.mavlink.telemetry import Telemetry

SendFn = Callable[[Any, Telemetry], None]


@dataclass(frozen=True)
class Stream:
    name: str
    msg_id: int
    gcs_hz: float  # default rate on the ground-station link (0 = only on request)
    api_hz: float  # default rate on the API link
    send: SendFn


def _registry() -> dict[int, Stream]:
    from autopilot.mavlink.streams import (
        asmc_debug,
        attitude,
        attitude_quaternion,
        attitude_target,
        battery_status,
        extended_sys_state,
        global_position_int,
        gps_raw_int,
        heartbeat,
        hil_state_quaternion,
        home_position,
        local_position_ned,
        mission_current,
        sys_status,
        vfr_hud,
    )

    mods = (heartbeat, sys_status, attitude, attitude_quaternion, attitude_target, local_position_ned,
            global_position_int, gps_raw_int, home_position, extended_sys_state, vfr_hud, hil_state_quaternion,
            asmc_debug, mission_current, battery_status)  # fmt: skip
    return {m.STREAM.msg_id: m.STREAM for m in mods}


STREAMS: dict[int, Stream] = _registry()
