"""Ground-station link supervision: GCS heartbeats in, PX4's data-link-loss failsafe out.

The clock starts at the first ground-station heartbeat (a vehicle nobody has connected to never fails safe). After
``gcs_loss_timeout`` s of wall time without one (PX4's COM_DL_LOSS_T) the vehicle, if flying, switches to the
action of ``gcs_loss_action`` (PX4's NAV_DLL_ACT numbering: 0 off, 1 hold, 2 RTL, 3 land); a heartbeat after that
says the link is back. With signing on, only a signed heartbeat counts.
"""

from __future__ import annotations

from typing import Any

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import LandedState, Mode
from autopilot.mavlink.port import Handler, Port, Sender, Service

ACTIONS = {1: Mode.HOLD, 2: Mode.RTL, 3: Mode.LAND}


class GcsLinkService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self.seen: float | None = None  # wall time of the last ground-station heartbeat
        self.lost = False

    def handlers(self) -> dict[str, Handler]:
        return {"HEARTBEAT": self._on_heartbeat}

    def _on_heartbeat(self, link: Sender, msg: Any) -> None:
        if msg.type == m.MAV_TYPE_GCS and (not link.signing or msg.get_signed()):
            self.seen = self.port.now()
            if self.lost:
                self.lost = False
                self.port.statustext("ground station link regained", m.MAV_SEVERITY_INFO)

    def poll(self, now: float) -> None:
        v = self.port.vehicle
        p = v.commander_params
        if self.seen is None or p.gcs_loss_action == 0 or self.lost:
            return
        if now - self.seen > p.gcs_loss_timeout:
            self.lost = True
            action = ACTIONS.get(p.gcs_loss_action, Mode.RTL)
            if v.armed and v.landed != LandedState.ON_GROUND:
                v.set_mode(action)
                self.port.statustext(f"ground station lost for {p.gcs_loss_timeout:g} s: {action.name}",
                                     m.MAV_SEVERITY_CRITICAL)  # fmt: skip
            else:
                self.port.statustext("ground station lost", m.MAV_SEVERITY_WARNING)
