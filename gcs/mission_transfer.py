"""Client side of the mission protocol: one object per upload, download or clear (like MAVSDK's
``mavlink_mission_transfer_client`` work items), each with its own timer, retries and :class:`TransferResult`.

Upload answers MISSION_REQUEST_INT and the legacy MISSION_REQUEST alike; a lost request is re-sent by
repeating MISSION_COUNT. Download requests with MISSION_REQUEST_INT and acknowledges at the end. A transfer that
does not succeed raises MissionTransferError with its result and, for a refusal, the vehicle's MAV_MISSION_RESULT.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum
from functools import partial
from typing import Any

from autopilot.common.mission import MissionItem, from_message
from gcs.link import Vehicle, m

ITEM_TIMEOUT = 0.25  # s per item (QGC, devguide)
ACK_TIMEOUT = 1.5
RETRIES = 5
MISSION = m.MAV_MISSION_TYPE_MISSION
NAMES = {
    m.MAV_MISSION_TYPE_MISSION: "mission",
    m.MAV_MISSION_TYPE_FENCE: "fence",
    m.MAV_MISSION_TYPE_RALLY: "rally",
    m.MAV_MISSION_TYPE_ALL: "mission, fence and rally",
}
Progress = Callable[[int, int], None]


class TransferResult(Enum):
    """How a transfer ended (the client's subset of MAVSDK's MavlinkMissionTransferClient::Result)."""

    SUCCESS = "done"
    TIMEOUT = "timed out"  # RETRIES waits in a row without an answer
    REFUSED = "refused"  # the vehicle's MISSION_ACK carries the MAV_MISSION_RESULT
    PROTOCOL_ERROR = "protocol error"  # the vehicle asked for an item that does not exist, or ended too early


class MissionTransferError(RuntimeError):
    def __init__(self, what: str, result: int | None = None, outcome: TransferResult | None = None) -> None:
        self.outcome = outcome or (TransferResult.TIMEOUT if result is None else TransferResult.REFUSED)
        reason = self.outcome.value if result is None else m.enums["MAV_MISSION_RESULT"][result].name
        super().__init__(f"{what}: {reason}")
        self.result = result


class Transfer:
    """One transfer of one mission type with one vehicle: ``run()`` carries it out and leaves its
    :class:`TransferResult` in ``result``, or raises. ``retries`` counts the waits in a row that got nothing; after
    ``tries`` of them the transfer has timed out."""

    what = "transfer"
    tries = RETRIES

    def __init__(self, v: Vehicle, mission_type: int = MISSION, progress: Progress | None = None) -> None:
        self.v, self.mtype, self.progress = v, mission_type, progress
        self.name = f"{NAMES[mission_type]} {self.what}"
        self.result: TransferResult | None = None
        self.retries = 0

    def _wait(
        self, types: list[str], timeout: float, cond: Callable[[Any], bool] = lambda msg: True, detail: str = ""
    ) -> Any:
        """The next answer of this mission type, or None (a retry spent, TIMEOUT when none is left)."""
        msg = self.v.recv(types, timeout, lambda x: getattr(x, "mission_type", MISSION) == self.mtype and cond(x))
        if msg is not None:
            self.retries = 0
            return msg
        self.retries += 1
        if self.retries >= self.tries:
            self._fail(TransferResult.TIMEOUT, None, detail)
        return None

    def _fail(self, outcome: TransferResult, ack: int | None = None, detail: str = "") -> None:
        self.result = outcome
        raise MissionTransferError(self.name + detail, ack, outcome)

    def _done(self) -> None:
        self.result = TransferResult.SUCCESS

    def _sent(self, done: int, total: int) -> None:
        if self.progress:
            self.progress(done, total)


class Upload(Transfer):
    what = "upload"
    tries = RETRIES + 1  # the first wait, then RETRIES more with MISSION_COUNT again while nothing was asked

    def __init__(
        self, v: Vehicle, items: list[MissionItem], mission_type: int = MISSION, progress: Progress | None = None
    ) -> None:
        super().__init__(v, mission_type, progress)
        self.items = items

    def _count(self) -> None:
        self.v.conn.mav.mission_count_send(self.v.sysid, self.v.compid, len(self.items), self.mtype)

    def run(self) -> None:
        n, sent = len(self.items), set[int]()
        self._count()
        while True:
            msg = self._wait(
                ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], ITEM_TIMEOUT if sent else ACK_TIMEOUT
            )
            if msg is None:
                if not sent:
                    self._count()
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type != m.MAV_MISSION_ACCEPTED:
                    self._fail(TransferResult.REFUSED, msg.type)
                if len(sent) < n:
                    self._fail(TransferResult.PROTOCOL_ERROR, msg.type, " ended early")
                return self._done()
            if not 0 <= msg.seq < n:
                self._fail(TransferResult.PROTOCOL_ERROR, None, f": vehicle asked for item {msg.seq} of {n}")
            item = self.items[msg.seq]._replace(mission_type=self.mtype)
            self.v.conn.mav.mission_item_int_send(self.v.sysid, self.v.compid, *item)
            sent.add(msg.seq)
            self._sent(len(sent), n)


def _is_item(seq: int, msg: Any) -> bool:
    return getattr(msg, "seq", seq) == seq


class Download(Transfer):
    what = "download"

    def run(self) -> list[MissionItem]:
        v = self.v
        count = None
        while count is None:
            v.conn.mav.mission_request_list_send(v.sysid, v.compid, self.mtype)
            msg = self._wait(["MISSION_COUNT"], ACK_TIMEOUT)
            count = None if msg is None else msg.count
        items: list[MissionItem] = []
        while len(items) < count:
            seq = len(items)
            v.conn.mav.mission_request_int_send(v.sysid, v.compid, seq, self.mtype)
            msg = self._wait(
                ["MISSION_ITEM_INT", "MISSION_ACK"],
                ITEM_TIMEOUT * 4,
                partial(_is_item, seq),
                f" of item {seq}",
            )
            if msg is None:
                continue
            if msg.get_type() == "MISSION_ACK":
                self._fail(TransferResult.REFUSED, msg.type)
            items.append(from_message(msg))
            self._sent(len(items), count)
        v.conn.mav.mission_ack_send(v.sysid, v.compid, m.MAV_MISSION_ACCEPTED, self.mtype)
        self._done()
        return items


class Clear(Transfer):
    what = "clear"

    def run(self) -> None:
        while True:
            self.v.conn.mav.mission_clear_all_send(self.v.sysid, self.v.compid, self.mtype)
            msg = self._wait(["MISSION_ACK"], ACK_TIMEOUT)
            if msg is not None:
                if msg.type != m.MAV_MISSION_ACCEPTED:
                    self._fail(TransferResult.REFUSED, msg.type)
                return self._done()


def upload(v: Vehicle, items: list[MissionItem], progress: Progress | None = None, mission_type: int = MISSION) -> None:
    Upload(v, items, mission_type, progress).run()


def download(v: Vehicle, progress: Progress | None = None, mission_type: int = MISSION) -> list[MissionItem]:
    return Download(v, mission_type, progress).run()


def clear(v: Vehicle, mission_type: int = MISSION) -> None:
    Clear(v, mission_type).run()
