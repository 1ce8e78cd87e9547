"""Ground-station link supervision: GCS heartbeats in, reported to the vehicle as the time since the last one.

With signing on, only a signed heartbeat counts. What a silence means (PX4's data-link-loss failsafe, COM_DL_LOSS_T
and NAV_DLL_ACT) is the vehicle's failsafe's decision (autopilot/failsafe.py); this service only reports.
"""

from __future__ import annotations

from typing import Any

from autopilot.common.mavlink_dialect import common as m
from autopilot.failsafe import Link
from autopilot.mavlink.port import Handler, Port, Sender, Service


class GcsLinkService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self.seen: float | None = None  # wall time of the last ground-station heartbeat

    def handlers(self) -> dict[str, Handler]:
        return {"HEARTBEAT": self._on_heartbeat}

    def _on_heartbeat(self, link: Sender, msg: Any) -> None:
        if msg.type == m.MAV_TYPE_GCS and (not link.signing or msg.get_signed()):
            self.seen = self.port.now()

    def poll(self, now: float) -> None:
        self.port.vehicle.report_link(Link.GCS, None if self.seen is None else now - self.seen)
