"""Mission microservice: the vehicle side of the mission protocol (docs/px4-compatibility.md §2).

Upload goes into a staging buffer: the active mission stays until the last item arrives and the final
MISSION_ACK(ACCEPTED) is sent, and any error leaves it untouched. Items are requested with MISSION_REQUEST_INT.
Both MISSION_ITEM and MISSION_ITEM_INT are accepted. Items are re-requested after 250 ms and the upload is
abandoned after 5 s in which the client sent nothing for it (PX4's timings; our own re-requests do not keep it
alive, so a client that gave up does not hold the vehicle busy). Download echoes the items unchanged, answering
MISSION_REQUEST with MISSION_ITEM and MISSION_REQUEST_INT with MISSION_ITEM_INT. Clear (also type ALL), set
current (the message and DO_SET_MISSION_CURRENT), and progress (MISSION_CURRENT, MISSION_ITEM_REACHED) complete
the service. Only the plain mission type is stored; fence and rally uploads are refused as UNSUPPORTED.

The final MISSION_ACK(ACCEPTED) of an upload is sent again by itself, ACK_REPEATS more times ACK_REPEAT_S apart
(on the poll's clock), to that client only, and no more as soon as that client sends anything but the last item
again: a client that never re-sends the last item when the ACK is lost (MAVSDK) would otherwise fail the upload
over a lossy link. A client that does re-send it is acknowledged again at once, as before. The ACK of a clear or
a count-0 upload is not repeated: clients re-send MISSION_CLEAR_ALL / MISSION_COUNT when it is lost (MAVSDK,
QGC), and a stray ACCEPTED arriving during the client's next upload would end that one (MAVSDK takes any ACK there
as the answer). A download is helped the same way: the answer to a MISSION_REQUEST_LIST (the COUNT) or to an item
request goes out once more after ACK_REPEAT_S unless that client has asked for anything since (MAVSDK asks for
each item at most 5 times, which a 20 %-loss link in both directions defeats about once per 20-item download).
The environment variable AUTOPILOT_MISSION_ACK_REPEATS sets the number of ACK repeats (0: off, and no download
repeats either, as before; for tests/bench/bench_lossy_link.py's comparison).
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from autopilot import mission as mw
from autopilot.common import mission as mi
from autopilot.common.modes import Mode
from autopilot.mavlink.commands import Command, Result
from autopilot.mavlink.port import Handler, Port, Sender

from pymavlink.dialects.v20 import common as m  # isort: skip

log = logging.getLogger("autopilot.mavlink")

RETRY_S = 0.25
ABORT_S = 5.0
ACK_REPEATS = 3  # extra copies of an upload's final ACK (AUTOPILOT_MISSION_ACK_REPEATS overrides; 0: off)
ACK_REPEAT_S = 0.15  # between them; all within MAVSDK's 5 × 0.5 s wait for that ACK
ACK_REPEATS_ENV = "AUTOPILOT_MISSION_ACK_REPEATS"
MISSION = m.MAV_MISSION_TYPE_MISSION
MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT",
            "MISSION_REQUEST", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "MISSION_ACK")  # fmt: skip


@dataclass
class Upload:
    link: Sender
    partner: tuple[int, int]
    count: int
    items: list[mi.MissionItem] = field(default_factory=list)
    last: float = 0.0  # wall time of our last request (the retry timer)
    heard: float = 0.0  # wall time the client last sent this upload anything (the abandon timer)


@dataclass
class AckRepeat:
    """An upload's final ACK still to be sent again: ``left`` more times, the next at ``due``."""

    link: Sender
    left: int
    due: float


@dataclass
class ReplyRepeat:
    """A download answer to send once more at ``due`` unless its client speaks first."""

    send: Callable[[], None]
    due: float


def _env_repeats() -> int:
    text = os.environ.get(ACK_REPEATS_ENV, "")
    try:
        return max(0, int(text)) if text else ACK_REPEATS
    except ValueError:
        log.warning("%s=%r is not a number: %d repeats", ACK_REPEATS_ENV, text, ACK_REPEATS)
        return ACK_REPEATS


class MissionService:
    def __init__(self, port: Port, ack_repeats: int | None = None) -> None:
        self.port = port
        self.items: list[mi.MissionItem] = []
        self.mission_id = 0
        self.current = 0
        self.upload: Upload | None = None
        self.ack_repeats = _env_repeats() if ack_repeats is None else ack_repeats
        self.acks: dict[tuple[int, int], AckRepeat] = {}  # by client (sysid, compid)
        self.replies: dict[tuple[int, int], ReplyRepeat] = {}  # by client

    def handlers(self) -> dict[str, Handler]:
        return dict.fromkeys(MESSAGES, self.handle)

    def command_set_current(self, port: Port, link: Sender, c: Command) -> Result:
        """MAV_CMD_DO_SET_MISSION_CURRENT (registered with the command service)."""
        seq = int(c.params[0]) if math.isfinite(c.params[0]) else -1
        return Result(m.MAV_RESULT_ACCEPTED) if self.set_current(seq) else Result(m.MAV_RESULT_DENIED)

    # --- incoming -----------------------------------------------------------------------------------------------

    def handle(self, link: Sender, msg: Any) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        mtype = getattr(msg, "mission_type", MISSION)
        if partner in self.acks and not (kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._is_last(msg)):
            del self.acks[partner]  # the client has moved on: a late ACK could end its next operation
        self.replies.pop(partner, None)  # it heard the last answer (or asks again itself)
        if kind == "MISSION_COUNT":
            self._count(link, partner, msg.count, mtype)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._item(link, partner, msg, mtype)
        elif kind in ("MISSION_REQUEST_LIST",):
            count = len(self.items) if mtype == MISSION else 0
            self._answer(partner, partial(link.mav.mission_count_send, partner[0], partner[1], count, mtype))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._answer(
                partner, partial(self._send_item, link, partner, msg.seq, mtype, kind == "MISSION_REQUEST_INT")
            )
        elif kind == "MISSION_CLEAR_ALL":
            if mtype in (MISSION, m.MAV_MISSION_TYPE_ALL):
                self._replace([], 0)
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)
        elif kind == "MISSION_SET_CURRENT":
            self.set_current(msg.seq)
        elif kind == "MISSION_ACK" and self.upload is not None and partner == self.upload.partner:
            if msg.type == m.MAV_MISSION_OPERATION_CANCELLED:
                self.upload = None

    def _count(self, link: Sender, partner: tuple[int, int], count: int, mtype: int) -> None:
        up = self.upload
        if up is not None and up.partner == partner and up.count == count and not up.items:
            up.heard = self.port.now()
            self._request(up)  # our first request was lost: ask again
            return
        if up is not None and up.partner != partner:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_DENIED, mtype)  # busy with another
            return
        if mtype != MISSION:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_UNSUPPORTED, mtype)
            return
        if count > mi.MAX_ITEMS:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_NO_SPACE, mtype)
            return
        if count == 0:
            self.upload = None
            self._replace([], 0)
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)
            return
        self.upload = Upload(link, partner, count, heard=self.port.now())
        self._request(self.upload)

    def _request(self, up: Upload) -> None:
        up.last = self.port.now()
        up.link.mav.mission_request_int_send(up.partner[0], up.partner[1], len(up.items), MISSION)

    def _item(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        up = self.upload
        if up is None or up.partner != partner:
            if up is None and self._is_last(msg):
                # the final ACK was lost and the client re-sent the last item: acknowledge again
                link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)
            return
        up.heard = self.port.now()
        if mtype != MISSION:
            self._fail(up, m.MAV_MISSION_ERROR)
            return
        if msg.seq != len(up.items):
            self._request(up)  # out of order: drop it and ask for the one we need
            return
        item = mi.from_message(msg)
        result = mi.validate(item)
        if result != m.MAV_MISSION_ACCEPTED:
            self.port.statustext(f"mission item {item.seq} refused: {m.enums['MAV_MISSION_RESULT'][result].name}"[:50],
                           m.MAV_SEVERITY_WARNING)  # fmt: skip
            self._fail(up, result)
            return
        up.items.append(item)
        if len(up.items) < up.count:
            self._request(up)
            return
        result, why = mi.validate_sequence(up.items)
        if result != m.MAV_MISSION_ACCEPTED:
            self.port.statustext(f"mission refused: {why}"[:50], m.MAV_SEVERITY_WARNING)
            self._fail(up, result)
            return
        current = next((it.seq for it in up.items if it.current), 0)
        self.upload = None
        self._replace(up.items, current)
        link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, MISSION)
        if self.ack_repeats > 0:
            self.acks[partner] = AckRepeat(link, self.ack_repeats, self.port.now() + ACK_REPEAT_S)
        self.port.statustext(f"mission of {len(self.items)} items accepted", m.MAV_SEVERITY_INFO)

    def _answer(self, partner: tuple[int, int], send: Callable[[], None]) -> None:
        """Send a download answer now, and once more later unless the client speaks first."""
        send()
        if self.ack_repeats > 0:
            self.replies[partner] = ReplyRepeat(send, self.port.now() + ACK_REPEAT_S)

    def _is_last(self, msg: Any) -> bool:
        return bool(self.items) and msg.seq == len(self.items) - 1

    def _fail(self, up: Upload, result: int) -> None:
        up.link.mav.mission_ack_send(up.partner[0], up.partner[1], result, MISSION)
        self.upload = None

    def _replace(self, items: list[mi.MissionItem], current: int) -> None:
        self.items = list(items)
        self.mission_id = (self.mission_id + 1) & 0xFFFFFFFF
        self.current = current if 0 <= current < max(1, len(items)) else 0
        v = self.port.vehicle
        v.load_mission(mw.to_waypoints(self.items, v.home, v.position(), v.acceptance_radius), self.current)
        self._broadcast_current()

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self.items):
            self.port.statustext(f"set current refused: no mission item {seq}", m.MAV_SEVERITY_WARNING)
            return False
        self.current = seq
        v = self.port.vehicle
        v.load_mission(mw.to_waypoints(self.items, v.home, v.position(), v.acceptance_radius), seq, new=False)
        self._broadcast_current()
        return True

    def _send_item(self, link: Sender, partner: tuple[int, int], seq: int, mtype: int, as_int: bool) -> None:
        items = self.items if mtype == MISSION else []
        if not 0 <= seq < len(items):
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        it = items[seq]
        current = 1 if seq == self.current else 0
        if as_int:
            link.mav.mission_item_int_send(partner[0], partner[1], it.seq, it.frame, it.command, current,
                                           it.autocontinue, it.param1, it.param2, it.param3, it.param4, it.x, it.y,
                                           it.z, mtype)  # fmt: skip
        else:
            x, y = mi.float_xy(it)
            link.mav.mission_item_send(partner[0], partner[1], it.seq, it.frame, it.command, current,
                                       it.autocontinue, it.param1, it.param2, it.param3, it.param4, x, y, it.z,
                                       mtype)  # fmt: skip

    # --- progress -----------------------------------------------------------------------------------------------

    def state(self) -> int:
        if not self.items:
            return m.MISSION_STATE_NO_MISSION
        v = self.port.vehicle
        progress = v.mission_progress()
        if progress.finished and progress.started:
            return m.MISSION_STATE_COMPLETE
        if v.mode is Mode.MISSION:
            return m.MISSION_STATE_ACTIVE
        return m.MISSION_STATE_PAUSED if progress.started else m.MISSION_STATE_NOT_STARTED

    def current_seq(self) -> int:
        if not self.items:
            return 0
        progress = self.port.vehicle.mission_progress()
        if progress.finished:
            return len(self.items) - 1
        return progress.next_seq if progress.next_seq is not None else self.current

    def _broadcast_current(self) -> None:
        total = len(self.items) if self.items else 0xFFFF
        seq, state = self.current_seq(), self.state()
        self.port.broadcast(lambda mav: mav.mission_current_send(seq, total, state, 0))

    def on_reached(self, reached: tuple[int, ...]) -> None:
        """Mission items the vehicle completed: MISSION_ITEM_REACHED for each, then the new MISSION_CURRENT."""
        if not reached:
            return
        for seq in reached:
            self.port.broadcast(partial(_send_reached, seq=seq))
        self._broadcast_current()

    def poll(self, now: float) -> None:
        up = self.upload
        if up is not None:
            if now - up.heard > ABORT_S:  # a client that gave up: free the vehicle for the next upload
                log.warning("mission upload from %s abandoned: nothing from it for %.0f s", up.partner, ABORT_S)
                self.port.statustext("mission upload timed out", m.MAV_SEVERITY_WARNING)
                self._fail(up, m.MAV_MISSION_OPERATION_CANCELLED)
            elif now - up.last > RETRY_S:
                self._request(up)
        for partner, rep in list(self.acks.items()):
            if now >= rep.due:
                rep.link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, MISSION)
                rep.left -= 1
                rep.due = now + ACK_REPEAT_S
                if rep.left <= 0:
                    del self.acks[partner]
        for partner, reply in list(self.replies.items()):
            if now >= reply.due:
                del self.replies[partner]
                reply.send()


def _send_reached(mav: Any, seq: int) -> None:
    mav.mission_item_reached_send(seq)
