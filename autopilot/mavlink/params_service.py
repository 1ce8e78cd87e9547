"""Parameter microservice: PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET → PARAM_VALUE (PX4 conventions,
docs/px4-compatibility.md §4).

INT32 values travel byte-wise in the float field (advertised as PARAM_ENCODE_BYTEWISE). The table and its indices
never change. A PARAM_SET is always answered with the value now in force, also when it was refused (with the
reason in a STATUSTEXT). A read of an unknown name gets no answer, as the protocol has no NACK.
"""

from __future__ import annotations

from typing import Any

from autopilot.common.fields import param_from_wire, param_to_wire, text
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.port import Handler, Port, Sender, Service
from autopilot.params import INT32, ParamError, ParamStore

PER_POLL = 20  # PARAM_VALUEs per poll while streaming the list (polls are ~5 ms apart)
MAV_TYPE = {INT32: m.MAV_PARAM_TYPE_INT32, "REAL32": m.MAV_PARAM_TYPE_REAL32}


class ParamService(Service):
    def __init__(self, store: ParamStore, port: Port) -> None:
        self.store = store
        self.port = port
        self._queues: dict[int, tuple[Sender, list[int]]] = {}  # per link: indices still to send

    def handlers(self) -> dict[str, Handler]:
        return {
            "PARAM_REQUEST_LIST": self._on_request_list,
            "PARAM_REQUEST_READ": self._on_request_read,
            "PARAM_SET": self._on_set,
        }

    def send_value(self, mav: Any, i: int) -> None:
        p = self.store.params[i]
        wire = param_to_wire(p.kind == INT32, self.store.value(i))
        mav.param_value_send(p.name.encode(), wire, MAV_TYPE[p.kind], len(self.store), i)

    def _on_request_list(self, link: Sender, msg: Any) -> None:
        self._queues[id(link)] = (link, list(range(len(self.store))))

    def _on_request_read(self, link: Sender, msg: Any) -> None:
        i = msg.param_index if msg.param_index >= 0 else self.store.index.get(text(msg.param_id), -1)
        if 0 <= i < len(self.store):
            self.send_value(link.mav, i)

    def _on_set(self, link: Sender, msg: Any) -> None:
        name = text(msg.param_id)
        i = self.store.index.get(name)
        if i is None:
            self.port.statustext(f"unknown parameter {name}"[:50], m.MAV_SEVERITY_WARNING)
            return
        p = self.store.params[i]
        if msg.param_type != MAV_TYPE[p.kind]:
            self.port.statustext(f"{name}: type {msg.param_type} != {MAV_TYPE[p.kind]}"[:50], m.MAV_SEVERITY_WARNING)
        else:
            try:
                self.store.set(name, param_from_wire(msg.param_type, msg.param_value))
            except ParamError as exc:
                self.port.statustext(str(exc)[:50], m.MAV_SEVERITY_WARNING)
        self.port.broadcast(lambda mav: self.send_value(mav, i))  # the value in force, to every link

    def poll(self, now: float) -> None:
        """Stream PER_POLL more values of each requested list."""
        for key, (link, q) in list(self._queues.items()):
            for i in q[:PER_POLL]:
                self.send_value(link.mav, i)
            del q[:PER_POLL]
            if not q:
                del self._queues[key]
