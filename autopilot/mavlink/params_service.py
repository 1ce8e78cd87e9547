"""Parameter microservice: PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET → PARAM_VALUE (PX4 conventions,
docs/px4-compatibility.md §4).

INT32 values travel byte-wise in the float field (advertised as PARAM_ENCODE_BYTEWISE). The table and its indices
never change. A PARAM_SET is answered on its link with the value now in force, also when it was refused (with the
reason in a STATUSTEXT). An unknown name, to PARAM_SET or PARAM_REQUEST_READ, or an index past the table, gets a
PARAM_ERROR MAV_PARAM_ERROR_DOES_NOT_EXIST, as PX4 main answers it.

Every parameter whose value changed, by whatever path (PARAM_SET, a param.pck upload, a command that sets one
such as the take-off altitude), is sent again to every link once the change is CHANGE_DELAY_S old: PX4's
"untransmitted" parameters. A client learns of a change made by another one (or by itself through another of its
plugins: MAVSDK's failure plugin reads SYS_FAILURE_EN that way) from this second PARAM_VALUE, the first being
taken as the answer to the set.
"""

from __future__ import annotations

from typing import Any

from autopilot.common.fields import param_from_wire, param_to_wire, text
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.port import Handler, Port, Sender, Service
from autopilot.params import INT32, ParamError, ParamStore

PER_POLL = 20  # PARAM_VALUEs per poll while streaming the list (polls are ~5 ms apart)
MAV_TYPE = {INT32: m.MAV_PARAM_TYPE_INT32, "REAL32": m.MAV_PARAM_TYPE_REAL32}
CHANGE_DELAY_S = 0.005  # PX4 sends its changed parameters 5 ms after the parameter update


class ParamService(Service):
    def __init__(self, store: ParamStore, port: Port) -> None:
        self.store = store
        self.port = port
        self._queues: dict[int, tuple[Sender, list[int]]] = {}  # per link: indices still to send
        self._seen = (store.revision, store.fc.config)  # what the values below were read from
        self._values = store.values()
        self._changed_at: float | None = None  # wall time a change was first noticed, until it is broadcast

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

    def _does_not_exist(self, link: Sender, msg: Any, name: str, index: int) -> None:
        link.mav.param_error_send(
            msg.get_srcSystem(), msg.get_srcComponent(), name.encode(), index, m.MAV_PARAM_ERROR_DOES_NOT_EXIST
        )

    def _on_request_list(self, link: Sender, msg: Any) -> None:
        self._queues[id(link)] = (link, list(range(len(self.store))))

    def _on_request_read(self, link: Sender, msg: Any) -> None:
        name = text(msg.param_id)
        i = msg.param_index if msg.param_index >= 0 else self.store.index.get(name, -1)
        if 0 <= i < len(self.store):
            self.send_value(link.mav, i)
        else:
            self._does_not_exist(link, msg, "" if msg.param_index >= 0 else name, msg.param_index)

    def _on_set(self, link: Sender, msg: Any) -> None:
        name = text(msg.param_id)
        i = self.store.index.get(name)
        if i is None:
            self._does_not_exist(link, msg, name, -1)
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
        self.send_value(link.mav, i)  # the answer: the value in force

    def _broadcast_changes(self, now: float) -> None:
        seen = (self.store.revision, self.store.fc.config)
        if seen != self._seen:
            self._seen = seen
            if self._changed_at is None:
                self._changed_at = now
        if self._changed_at is None or now - self._changed_at < CHANGE_DELAY_S:
            return
        self._changed_at = None
        values = self.store.values()
        changed = [i for i, (old, new) in enumerate(zip(self._values, values, strict=True)) if old != new]
        self._values = values
        if changed:
            self.port.broadcast(lambda mav: self._send_values(mav, changed))

    def _send_values(self, mav: Any, indices: list[int]) -> None:
        for i in indices:
            self.send_value(mav, i)

    def poll(self, now: float) -> None:
        """Stream PER_POLL more values of each requested list; send the changed values to every link."""
        self._broadcast_changes(now)
        for key, (link, q) in list(self._queues.items()):
            for i in q[:PER_POLL]:
                self.send_value(link.mav, i)
            del q[:PER_POLL]
            if not q:
                del self._queues[key]
