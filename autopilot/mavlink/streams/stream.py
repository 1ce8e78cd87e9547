"""A telemetry stream: its message id, default rates on the two kinds of link, and the function that sends it.

``send(mav, telemetry)`` returns whether it sent, as PX4's streams do (``MavlinkStream::send``): a stream with
nothing to send yet (no sensor sample, no orbit, no modes change) sends nothing and says so, and REQUEST_MESSAGE
answers DENIED then (PX4's mavlink_receiver.cpp, handle_request_message_command).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autopilot.mavlink.telemetry import Telemetry

SendFn = Callable[[Any, Telemetry], bool]


@dataclass(frozen=True)
class Stream:
    name: str
    msg_id: int
    gcs_hz: float  # default rate on the ground-station link (0 = only on request)
    api_hz: float  # default rate on the API link
    send: SendFn


class HeldSends:
    """A stand-in for a link's encoder that holds what a stream sends, to go out later with ``release``.

    REQUEST_MESSAGE needs to know whether the stream sends before it ACKs, and the reply goes after the ACK.
    """

    def __init__(self, mav: Any) -> None:
        self._mav = mav
        self._held: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []

    def __getattr__(self, name: str) -> Callable[..., None]:
        method = getattr(self._mav, name)
        return lambda *args: self._held.append((method, args))

    def release(self) -> None:
        for method, args in self._held:
            method(*args)
        self._held.clear()
