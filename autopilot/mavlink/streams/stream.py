"""A telemetry stream: its message id, default rates on the two kinds of link, and the function that sends it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autopilot.mavlink.telemetry import Telemetry

SendFn = Callable[[Any, Telemetry], None]
ReadyFn = Callable[[Telemetry], bool]


def has_imu(t: Telemetry) -> bool:
    """A HIL_SENSOR sample has been stepped with: the IMU and barometer streams send nothing before."""
    return t.imu is not None


@dataclass(frozen=True)
class Stream:
    name: str
    msg_id: int
    gcs_hz: float  # default rate on the ground-station link (0 = only on request)
    api_hz: float  # default rate on the API link
    send: SendFn
    # Whether send() has anything to send now (None: always). PX4 answers REQUEST_MESSAGE with DENIED when its
    # stream sends nothing (mavlink_receiver.cpp, handle_request_message_command).
    ready: ReadyFn | None = None
