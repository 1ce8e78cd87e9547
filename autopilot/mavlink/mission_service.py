"""Mission microservice: the vehicle side of the mission protocol (docs/px4-compatibility.md §2).

Upload goes into a staging buffer: the active mission stays until the last item arrives and the final
MISSION_ACK(ACCEPTED) is sent, and any error leaves it untouched. Items are requested with MISSION_REQUEST_INT.
Both MISSION_ITEM and MISSION_ITEM_INT are accepted. Items are re-requested after 4 × the client's measured round
trip, between 100 and 250 ms (PX4: 250 ms; see ``retry_time``), and the upload is abandoned after 5 s in which the
client sent nothing for it (PX4's timing; our own re-requests do not keep it alive, so a client that gave up does
not hold the vehicle busy). Download echoes the items unchanged, answering
MISSION_REQUEST with MISSION_ITEM and MISSION_REQUEST_INT with MISSION_ITEM_INT. Clear (also type ALL), set
current (the message and DO_SET_MISSION_CURRENT), and progress (MISSION_CURRENT, MISSION_ITEM_REACHED) complete
the service.

The three mission types, MISSION, FENCE and RALLY, go through this one transfer engine (MAVSDK's
MavlinkMissionTransferServer is the model; PX4's mavlink_mission.cpp does the same with one state machine): each
has a :class:`Store` with its item limit, its validation and what applying it means (the mission to the guidance,
the fence to the geofence check, the rally points to RTL). One transfer runs at a time, whatever its type.

The final MISSION_ACK(ACCEPTED) of an upload is sent again by itself, MIS_ACK_RPT more times ACK_REPEAT_S apart
(on the poll's clock), to that client only, and no more as soon as that client sends anything but the last item
again: a client that never re-sends the last item when the ACK is lost (MAVSDK) would otherwise fail the upload
over a lossy link. A client that does re-send it is acknowledged again at once, as before. The ACK of a clear or
a count-0 upload is not repeated: clients re-send MISSION_CLEAR_ALL / MISSION_COUNT when it is lost (MAVSDK,
QGC), and a stray ACCEPTED arriving during the client's next upload would end that one (MAVSDK takes any ACK there
as the answer). A download is helped the same way: the answer to a MISSION_REQUEST_LIST (the COUNT) or to an item
request goes out REPLY_REPEATS more times, ACK_REPEAT_S apart, unless that client has asked for anything since
(MAVSDK asks for each item at most 5 times, 0.5 s apart: with one copy of each answer, a request and its answer
both get through a 20 %-loss link 64 % of the time, and five misses in a row defeat about one 20-item download in
70; with three copies, 79 %, and one in 130).
The parameter MIS_ACK_RPT sets the number of ACK repeats, read at each upload's end (0: off, and no download
repeats either; for tests/bench/bench_lossy_link.py's comparison).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from autopilot import mission as mw
from autopilot.common import fence as fe
from autopilot.common import mission as mi
from autopilot.common.modes import Mode
from autopilot.mavlink.commands import MAV_RESULT_CANCELLED, Command, Result
from autopilot.mavlink.port import Handler, Port, Sender

from pymavlink.dialects.v20 import common as m  # isort: skip

log = logging.getLogger("autopilot.mavlink")

RETRY_S = 0.25  # PX4's re-request time (MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT), and ours until we know the link
RETRY_MIN_S = 0.1  # the shortest: on loopback, 4 × the round trip would be a few ms
ABORT_S = 5.0
ACK_REPEAT_S = 0.15  # between them; all within MAVSDK's 5 × 0.5 s wait for that ACK
REPLY_REPEATS = 2  # extra copies of a download answer, ACK_REPEAT_S apart: both before MAVSDK asks again (0.5 s)
MISSION = m.MAV_MISSION_TYPE_MISSION
FENCE = m.MAV_MISSION_TYPE_FENCE
RALLY = m.MAV_MISSION_TYPE_RALLY
ALL = m.MAV_MISSION_TYPE_ALL
MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT",
            "MISSION_REQUEST", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "MISSION_ACK")  # fmt: skip


@dataclass
class Store:
    """One mission type: its name in status texts, PX4's item limit, and its item and whole-list checks."""

    name: str
    max_items: int
    validate_item: Callable[[mi.MissionItem], int]
    validate_all: Callable[[list[mi.MissionItem]], tuple[int, str]]
    items: list[mi.MissionItem] = field(default_factory=list)


def _validate_mission_item(item: mi.MissionItem) -> int:
    if item.command in fe.FENCE_COMMANDS + fe.RALLY_COMMANDS:
        return m.MAV_MISSION_ERROR  # PX4 refuses fence and rally items in a mission ("wrong item" hardening)
    return mi.validate(item)


def _no_check(items: list[mi.MissionItem]) -> tuple[int, str]:
    return m.MAV_MISSION_ACCEPTED, ""


@dataclass
class Upload:
    link: Sender
    partner: tuple[int, int]
    count: int
    mtype: int
    items: list[mi.MissionItem] = field(default_factory=list)
    last: float = 0.0  # wall time of our last request (the retry timer)
    asked: int = 0  # requests sent for the item we wait for (a round trip is measured only when it was one)
    heard: float = 0.0  # wall time the client last sent this upload anything (the abandon timer)


@dataclass
class AckRepeat:
    """An upload's final ACK still to be sent again: ``left`` more times, the next at ``due``."""

    link: Sender
    left: int
    due: float
    mtype: int


@dataclass
class ReplyRepeat:
    """A download answer to send again, ``left`` more times, the next at ``due``, unless its client speaks first."""

    send: Callable[[], None]
    left: int
    due: float


class MissionService:
    def __init__(self, port: Port, ack_repeats: int | None = None) -> None:
        self.port = port
        self.stores = {
            MISSION: Store("mission", mi.MAX_ITEMS, _validate_mission_item, mi.validate_sequence),
            FENCE: Store("fence", fe.MAX_FENCE_ITEMS, fe.validate_fence_item, fe.validate_fence),
            RALLY: Store("rally", fe.MAX_RALLY_ITEMS, fe.validate_rally_item, _no_check),
        }
        self.mission_id = 0
        self.current = 0
        self.upload: Upload | None = None
        self._ack_repeats = ack_repeats  # None: the vehicle's MIS_ACK_RPT
        self.acks: dict[tuple[int, int], AckRepeat] = {}  # by client (sysid, compid)
        self.replies: dict[tuple[int, int], ReplyRepeat] = {}  # by client
        self.rtt: dict[tuple[int, int], float] = {}  # smoothed request → item round trip, s, by client

    @property
    def ack_repeats(self) -> int:
        """Extra copies of an upload's final ACK (and, when > 0, of each download answer)."""
        return self.port.vehicle.mission_ack_repeats if self._ack_repeats is None else self._ack_repeats

    @property
    def items(self) -> list[mi.MissionItem]:
        """The stored mission (the plain mission type)."""
        return self.stores[MISSION].items

    def handlers(self) -> dict[str, Handler]:
        return dict.fromkeys(MESSAGES, self.handle)

    def command_land_start(self, port: Port, link: Sender, c: Command) -> Result:
        """MAV_CMD_DO_LAND_START (registered with the command service), as PX4 navigator_main.cpp: fly the mission
        from its DO_LAND_START marker (a MISSION_START at the land start index) in MISSION mode; a mission without
        one → CANCELLED, "planned mission landing not available"."""
        seq = mi.land_start_index(self.items)
        if seq is None:
            return Result(MAV_RESULT_CANCELLED, "planned mission landing not available")
        v = port.vehicle
        if not v.armed:
            return Result(m.MAV_RESULT_TEMPORARILY_REJECTED, "land start refused: not armed")
        self.set_current(seq)
        ok, why = v.set_mode(Mode.MISSION)
        return Result(m.MAV_RESULT_ACCEPTED) if ok else Result(m.MAV_RESULT_TEMPORARILY_REJECTED, why)

    def command_set_current(self, port: Port, link: Sender, c: Command) -> Result:
        """MAV_CMD_DO_SET_MISSION_CURRENT (registered with the command service)."""
        seq = int(c.params[0]) if math.isfinite(c.params[0]) else -1
        return Result(m.MAV_RESULT_ACCEPTED) if self.set_current(seq) else Result(m.MAV_RESULT_DENIED)

    # --- incoming -----------------------------------------------------------------------------------------------

    def handle(self, link: Sender, msg: Any) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        mtype = getattr(msg, "mission_type", MISSION)
        if partner in self.acks and not (kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._is_last(msg, mtype)):
            del self.acks[partner]  # the client has moved on: a late ACK could end its next operation
        self.replies.pop(partner, None)  # it heard the last answer (or asks again itself)
        if kind == "MISSION_COUNT":
            self._count(link, partner, msg.count, mtype)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._item(link, partner, msg, mtype)
        elif kind in ("MISSION_REQUEST_LIST",):
            store = self.stores.get(mtype)
            count = len(store.items) if store is not None else 0
            self._answer(partner, partial(link.mav.mission_count_send, partner[0], partner[1], count, mtype))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._answer(
                partner, partial(self._send_item, link, partner, msg.seq, mtype, kind == "MISSION_REQUEST_INT")
            )
        elif kind == "MISSION_CLEAR_ALL":
            self._clear(link, partner, mtype)
        elif kind == "MISSION_SET_CURRENT":
            self.set_current(msg.seq)
        elif kind == "MISSION_ACK" and self.upload is not None and partner == self.upload.partner:
            if msg.type == m.MAV_MISSION_OPERATION_CANCELLED:
                self.upload = None

    def _count(self, link: Sender, partner: tuple[int, int], count: int, mtype: int) -> None:
        up = self.upload
        if up is not None and up.partner == partner and up.mtype == mtype and up.count == count and not up.items:
            up.heard = self.port.now()
            self._request(up)  # our first request was lost: ask again
            return
        if up is not None and up.partner != partner:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_DENIED, mtype)  # busy with another
            return
        store = self.stores.get(mtype)
        if store is None:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_UNSUPPORTED, mtype)
            return
        if count > store.max_items:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_NO_SPACE, mtype)
            return
        if count == 0:
            self.upload = None
            self._replace(mtype, [], 0)
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)
            return
        self.upload = Upload(link, partner, count, mtype, heard=self.port.now())
        self._request(self.upload)

    def _clear(self, link: Sender, partner: tuple[int, int], mtype: int) -> None:
        types = tuple(self.stores) if mtype == ALL else (mtype,) if mtype in self.stores else ()
        if not types:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_UNSUPPORTED, mtype)
            return
        for t in types:
            self._replace(t, [], 0)
        link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)

    def _request(self, up: Upload) -> None:
        up.last = self.port.now()
        up.asked += 1
        up.link.mav.mission_request_int_send(up.partner[0], up.partner[1], len(up.items), up.mtype)

    def _measure(self, up: Upload) -> None:
        """The round trip of a request answered at the first try (Karn's rule: not when it was asked again)."""
        if up.asked == 1:
            sample = self.port.now() - up.last
            old = self.rtt.get(up.partner)
            self.rtt[up.partner] = sample if old is None else 0.875 * old + 0.125 * sample
        up.asked = 0

    def retry_time(self, partner: tuple[int, int]) -> float:
        """How long to wait for an item before asking again: 4 × that client's smoothed round trip, within
        [RETRY_MIN_S, RETRY_S] (PX4 always waits RETRY_S). Over loopback that is RETRY_MIN_S: MAVSDK counts the
        vehicle's re-requests against its five tries per item, and also counts each 0.5 s in which none
        arrived, which a 250 ms timer with one request lost in between reaches."""
        rtt = self.rtt.get(partner)
        return RETRY_S if rtt is None else min(RETRY_S, max(RETRY_MIN_S, 4 * rtt))

    def _item(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        up = self.upload
        if up is None or up.partner != partner:
            if up is None and self._is_last(msg, mtype):
                # the final ACK was lost and the client re-sent the last item: acknowledge again
                link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)
            return
        up.heard = self.port.now()
        store = self.stores[up.mtype]
        if mtype != up.mtype:
            self.port.statustext(f"{store.name} upload: item of another mission type"[:50], m.MAV_SEVERITY_WARNING)
            self._fail(up, m.MAV_MISSION_ERROR)  # PX4: "Unexpected mission type"
            return
        if msg.seq != len(up.items):
            # Dropped, as PX4 does (mavlink_mission.cpp: "Item sequence not expected, ignore item"); the retry
            # timer asks again. Asking at once would answer the duplicate of an item that crossed our re-request
            # with a second request for the next one, which MAVSDK counts against that item's five tries, and
            # the duplicate answer to that makes the next item's pair, and so on to the end of the upload.
            return
        self._measure(up)
        item = mi.from_message(msg)
        result = store.validate_item(item)
        if result != m.MAV_MISSION_ACCEPTED:
            reason = m.enums["MAV_MISSION_RESULT"][result].name
            self.port.statustext(f"{store.name} item {item.seq} refused: {reason}"[:50], m.MAV_SEVERITY_WARNING)
            self._fail(up, result)
            return
        up.items.append(item)
        if len(up.items) < up.count:
            self._request(up)
            return
        result, why = store.validate_all(up.items)
        if result != m.MAV_MISSION_ACCEPTED:
            self.port.statustext(f"{store.name} refused: {why}"[:50], m.MAV_SEVERITY_WARNING)
            self._fail(up, result)
            return
        current = next((it.seq for it in up.items if it.current), 0)
        self.upload = None
        self._replace(up.mtype, up.items, current)
        link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, up.mtype)
        if self.ack_repeats > 0:
            self.acks[partner] = AckRepeat(link, self.ack_repeats, self.port.now() + ACK_REPEAT_S, up.mtype)
        self.port.statustext(f"{store.name} of {len(store.items)} items accepted", m.MAV_SEVERITY_INFO)

    def _answer(self, partner: tuple[int, int], send: Callable[[], None]) -> None:
        """Send a download answer now, and once more later unless the client speaks first."""
        send()
        if self.ack_repeats > 0:
            self.replies[partner] = ReplyRepeat(send, REPLY_REPEATS, self.port.now() + ACK_REPEAT_S)

    def _is_last(self, msg: Any, mtype: int) -> bool:
        store = self.stores.get(mtype)
        return store is not None and bool(store.items) and msg.seq == len(store.items) - 1

    def _fail(self, up: Upload, result: int) -> None:
        up.link.mav.mission_ack_send(up.partner[0], up.partner[1], result, up.mtype)
        self.upload = None

    def _replace(self, mtype: int, items: list[mi.MissionItem], current: int) -> None:
        """Swap a type's stored items for new ones (validated) and apply them to the vehicle."""
        store = self.stores[mtype]
        store.items = list(items)
        v = self.port.vehicle
        if mtype == FENCE:
            v.load_geofence(fe.build_fence(store.items, v.home))
            return
        if mtype == RALLY:
            v.load_rally_points(fe.rally_points(store.items, v.home))
            return
        self.mission_id = (self.mission_id + 1) & 0xFFFFFFFF
        self.current = current if 0 <= current < max(1, len(items)) else 0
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
        store = self.stores.get(mtype)
        items = store.items if store is not None else []
        if not 0 <= seq < len(items):
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        it = items[seq]
        current = 1 if mtype == MISSION and seq == self.current else 0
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
                name = self.stores[up.mtype].name
                log.warning("%s upload from %s abandoned: nothing from it for %.0f s", name, up.partner, ABORT_S)
                self.port.statustext(f"{name} upload timed out", m.MAV_SEVERITY_WARNING)
                self._fail(up, m.MAV_MISSION_OPERATION_CANCELLED)
            elif now - up.last > self.retry_time(up.partner):
                self._request(up)
        for partner, rep in list(self.acks.items()):
            if now >= rep.due:
                rep.link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, rep.mtype)
                rep.left -= 1
                rep.due = now + ACK_REPEAT_S
                if rep.left <= 0:
                    del self.acks[partner]
        for partner, reply in list(self.replies.items()):
            if now >= reply.due:
                reply.send()
                reply.left -= 1
                reply.due = now + ACK_REPEAT_S
                if reply.left <= 0:
                    del self.replies[partner]


def _send_reached(mav: Any, seq: int) -> None:
    mav.mission_item_reached_send(seq)
