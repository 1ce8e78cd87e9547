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
the fence to the geofence check, the rally points to RTL). One transfer runs at a time, whatever its type: an
:class:`Upload`, one object per upload with its own retry and abandon timers and an :class:`UploadResult`. A download
needs no state on the vehicle (each request is answered as it comes, as PX4 does); its answers, like an upload's
final ACK, go out again by themselves as a :class:`Repeat`.

The final MISSION_ACK of an upload and a download's answers go out more than once (MIS_ACK_RPT / REPLY_REPEATS
more times, ACK_REPEAT_S apart), each to its client only and no more once that client speaks again; the ACK of a
clear or a count-0 upload is sent once. Why, and what it buys over a lossy link: docs/px4-compatibility.md §2.6.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from functools import partial
from typing import Any

from autopilot import mission as mw
from autopilot.common import fence as fe
from autopilot.common import mission as mi
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.mavlink.commands import MAV_RESULT_CANCELLED, Command, Result
from autopilot.mavlink.port import Handler, Port, Sender, Service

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


class UploadResult(Enum):
    """How an upload ended (the outcomes of MAVSDK's MavlinkMissionTransferServer::Result a vehicle reaches)."""

    SUCCESS = "accepted"
    REFUSED = "refused"  # an item or the whole list failed its checks: the ACK names the reason
    MISSION_TYPE_NOT_CONSISTENT = "item of another mission type"
    TIMEOUT = "timed out"  # nothing from the client for ABORT_S
    CANCELLED = "cancelled by the client"  # MISSION_ACK(OPERATION_CANCELLED)


class Upload:
    """One upload from one client into a staging list (MAVSDK's ReceiveIncomingMission): it asks for each item in
    turn, asks again on its own retry timer, gives up on its own abandon timer, and ends with a :class:`UploadResult`
    (``result``, None while it runs) after sending the ACK that says so. ``apply`` takes the accepted items and
    the current item before the final ACK goes out; ``round_trip`` is told each measured request → item time."""

    def __init__(
        self,
        link: Sender,
        partner: tuple[int, int],
        count: int,
        mtype: int,
        store: Store,
        port: Port,
        retry_time: Callable[[], float],
        round_trip: Callable[[float], None],
        apply: Callable[[list[mi.MissionItem], int], None],
    ) -> None:
        self.link, self.partner, self.count, self.mtype, self.store = link, partner, count, mtype, store
        self.port, self.retry_time, self.round_trip, self.apply = port, retry_time, round_trip, apply
        self.items: list[mi.MissionItem] = []
        self.result: UploadResult | None = None
        self.asked_at = 0.0  # wall time of our last request (the retry timer)
        self.asked = 0  # requests sent for the item we wait for (a round trip is measured only when it was one)
        self.heard = port.now()  # wall time the client last sent this upload anything (the abandon timer)

    def request(self) -> None:
        self.asked_at = self.port.now()
        self.asked += 1
        self.link.mav.mission_request_int_send(self.partner[0], self.partner[1], len(self.items), self.mtype)

    def on_count(self, partner: tuple[int, int], mtype: int, count: int) -> bool:
        """The client's MISSION_COUNT again, before any item: our first request was lost, so ask again."""
        if (partner, mtype, count) != (self.partner, self.mtype, self.count) or self.items:
            return False
        self.heard = self.port.now()
        self.request()
        return True

    def on_item(self, msg: Any, mtype: int) -> None:
        self.heard = self.port.now()
        if mtype != self.mtype:
            self._say(f"{self.store.name} upload: item of another mission type")
            self._end(UploadResult.MISSION_TYPE_NOT_CONSISTENT, m.MAV_MISSION_ERROR)  # PX4: "Unexpected mission type"
            return
        if msg.seq != len(self.items):
            # Dropped, as PX4 does (mavlink_mission.cpp: "Item sequence not expected, ignore item"); the retry
            # timer asks again. Asking at once would answer the duplicate of an item that crossed our re-request
            # with a second request for the next one, which MAVSDK counts against that item's five tries, and
            # the duplicate answer to that makes the next item's pair, and so on to the end of the upload.
            return
        self._measure()
        item = mi.from_message(msg)
        result = self.store.validate_item(item)
        if result != m.MAV_MISSION_ACCEPTED:
            self._say(f"{self.store.name} item {item.seq} refused: {m.enums['MAV_MISSION_RESULT'][result].name}")
            self._end(UploadResult.REFUSED, result)
            return
        self.items.append(item)
        if len(self.items) < self.count:
            self.request()
            return
        result, why = self.store.validate_all(self.items)
        if result != m.MAV_MISSION_ACCEPTED:
            self._say(f"{self.store.name} refused: {why}")
            self._end(UploadResult.REFUSED, result)
            return
        self.apply(self.items, next((it.seq for it in self.items if it.current), 0))
        self._end(UploadResult.SUCCESS, m.MAV_MISSION_ACCEPTED)
        self.port.statustext(f"{self.store.name} of {len(self.store.items)} items accepted", m.MAV_SEVERITY_INFO)

    def poll(self, now: float) -> None:
        if now - self.heard > ABORT_S:  # a client that gave up: free the vehicle for the next upload
            log.warning(
                "%s upload from %s abandoned: nothing from it for %.0f s", self.store.name, self.partner, ABORT_S
            )
            self._say(f"{self.store.name} upload timed out")
            self._end(UploadResult.TIMEOUT, m.MAV_MISSION_OPERATION_CANCELLED)
        elif now - self.asked_at > self.retry_time():
            self.request()

    def cancel(self) -> None:
        self.result = UploadResult.CANCELLED

    def _measure(self) -> None:
        """The round trip of a request answered at the first try (Karn's rule: not when it was asked again)."""
        if self.asked == 1:
            self.round_trip(self.port.now() - self.asked_at)
        self.asked = 0

    def _say(self, text: str) -> None:
        self.port.statustext(text[:50], m.MAV_SEVERITY_WARNING)

    def _end(self, result: UploadResult, ack: int) -> None:
        self.link.mav.mission_ack_send(self.partner[0], self.partner[1], ack, self.mtype)
        self.result = result


@dataclass
class Repeat:
    """A reply to send again by itself, ``left`` more times ACK_REPEAT_S apart (the next at ``due``), until its
    client speaks first; an upload's final ACK also lives through that client re-sending the last item."""

    send: Callable[[], None]
    left: int
    due: float
    outlives_last_item: bool = False

    def poll(self, now: float) -> bool:
        """Send it if due; False once there is nothing more to send."""
        if now >= self.due:
            self.send()
            self.left -= 1
            self.due = now + ACK_REPEAT_S
        return self.left > 0


class MissionService(Service):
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
        self.repeats: dict[tuple[int, int], Repeat] = {}  # by client (sysid, compid): at most one reply each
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
        table: dict[str, Callable[[Sender, tuple[int, int], Any, int], None]] = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_SET_CURRENT": self._on_set_current,
            "MISSION_ACK": self._on_ack,
        }
        return {kind: partial(self._from_client, handler) for kind, handler in table.items()}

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

    def _from_client(
        self, handler: Callable[[Sender, tuple[int, int], Any, int], None], link: Sender, msg: Any
    ) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", MISSION)
        repeat = self.repeats.get(partner)
        last_item = msg.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._is_last(msg, mtype)
        if repeat is not None and not (repeat.outlives_last_item and last_item):
            del self.repeats[partner]  # the client has moved on: a late ACK could end its next operation
        handler(link, partner, msg, mtype)
        self._settle()

    def _on_count(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        up, count = self.upload, msg.count
        if up is not None and up.on_count(partner, mtype, count):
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
        self.upload = Upload(
            link,
            partner,
            count,
            mtype,
            store,
            self.port,
            partial(self.retry_time, partner),
            partial(self._round_trip, partner),
            partial(self._replace, mtype),
        )
        self.upload.request()

    def _on_item(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        up = self.upload
        if up is not None and up.partner == partner:
            up.on_item(msg, mtype)
        elif up is None and self._is_last(msg, mtype):
            # the final ACK was lost and the client re-sent the last item: acknowledge again
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)

    def _on_request_list(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        store = self.stores.get(mtype)
        count = len(store.items) if store is not None else 0
        self._answer(partner, partial(link.mav.mission_count_send, partner[0], partner[1], count, mtype))

    def _on_request(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        self._answer(partner, partial(self._send_item, link, partner, msg.seq, mtype, as_int))

    def _on_clear(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        self._clear(link, partner, mtype)

    def _on_set_current(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        self.set_current(msg.seq)

    def _on_ack(self, link: Sender, partner: tuple[int, int], msg: Any, mtype: int) -> None:
        up = self.upload
        if up is not None and partner == up.partner and msg.type == m.MAV_MISSION_OPERATION_CANCELLED:
            up.cancel()

    def _settle(self) -> None:
        """Drop an upload that has ended; an accepted one leaves its final ACK to be sent again."""
        up = self.upload
        if up is None or up.result is None:
            return
        self.upload = None
        log.info("%s upload from %s: %s", up.store.name, up.partner, up.result.value)
        if up.result is UploadResult.SUCCESS and self.ack_repeats > 0:
            ack = partial(up.link.mav.mission_ack_send, up.partner[0], up.partner[1], m.MAV_MISSION_ACCEPTED, up.mtype)
            self.repeats[up.partner] = Repeat(ack, self.ack_repeats, self.port.now() + ACK_REPEAT_S, True)

    def _clear(self, link: Sender, partner: tuple[int, int], mtype: int) -> None:
        types = tuple(self.stores) if mtype == ALL else (mtype,) if mtype in self.stores else ()
        if not types:
            link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_UNSUPPORTED, mtype)
            return
        for t in types:
            self._replace(t, [], 0)
        link.mav.mission_ack_send(partner[0], partner[1], m.MAV_MISSION_ACCEPTED, mtype)

    def _round_trip(self, partner: tuple[int, int], sample: float) -> None:
        old = self.rtt.get(partner)
        self.rtt[partner] = sample if old is None else 0.875 * old + 0.125 * sample

    def retry_time(self, partner: tuple[int, int]) -> float:
        """How long to wait for an item before asking again: 4 × that client's smoothed round trip, within
        [RETRY_MIN_S, RETRY_S] (PX4 always waits RETRY_S). Over loopback that is RETRY_MIN_S: MAVSDK counts the
        vehicle's re-requests against its five tries per item, and also counts each 0.5 s in which none
        arrived, which a 250 ms timer with one request lost in between reaches."""
        rtt = self.rtt.get(partner)
        return RETRY_S if rtt is None else min(RETRY_S, max(RETRY_MIN_S, 4 * rtt))

    def _answer(self, partner: tuple[int, int], send: Callable[[], None]) -> None:
        """Send a download answer now, and once more later unless the client speaks first."""
        send()
        if self.ack_repeats > 0:
            self.repeats[partner] = Repeat(send, REPLY_REPEATS, self.port.now() + ACK_REPEAT_S)

    def _is_last(self, msg: Any, mtype: int) -> bool:
        store = self.stores.get(mtype)
        return store is not None and bool(store.items) and msg.seq == len(store.items) - 1

    def _replace(self, mtype: int, items: list[mi.MissionItem], current: int) -> None:
        """Swap a type's stored items for new ones (validated) and apply them to the vehicle."""
        store = self.stores[mtype]
        store.items = fe.stored_fence_items(items) if mtype == FENCE else list(items)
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
        it = items[seq]._replace(current=1 if mtype == MISSION and seq == self.current else 0, mission_type=mtype)
        if as_int:
            link.mav.mission_item_int_send(partner[0], partner[1], *it)
        else:
            x, y = mi.float_xy(it)
            link.mav.mission_item_send(partner[0], partner[1], *it[:9], x, y, *it[11:])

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
        if self.upload is not None:
            self.upload.poll(now)
            self._settle()
        for partner, repeat in list(self.repeats.items()):
            if not repeat.poll(now):
                del self.repeats[partner]


def _send_reached(mav: Any, seq: int) -> None:
    mav.mission_item_reached_send(seq)
