"""Client side of the mission protocol: one engine for upload, download and clear (like MAVSDK's
``mavlink_mission_transfer_client``), with the devguide's retries and timeouts.

Upload answers MISSION_REQUEST_INT and the legacy MISSION_REQUEST alike; a lost request is re-sent by
repeating MISSION_COUNT. Download requests with MISSION_REQUEST_INT and acknowledges at the end. A refusal raises
MissionTransferError with the vehicle's MAV_MISSION_RESULT.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from autopilot.common.mission import MissionItem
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


class MissionTransferError(RuntimeError):
    def __init__(self, what: str, result: int | None = None) -> None:
        reason = "timed out" if result is None else m.enums["MAV_MISSION_RESULT"][result].name
        super().__init__(f"{what}: {reason}")
        self.result = result


def _send_item(v: Vehicle, it: MissionItem, mtype: int) -> None:
    v.conn.mav.mission_item_int_send(
        v.sysid,
        v.compid,
        it.seq,
        it.frame,
        it.command,
        it.current,
        it.autocontinue,
        it.param1,
        it.param2,
        it.param3,
        it.param4,
        it.x,
        it.y,
        it.z,
        mtype,
    )


def _of_type(mtype: int) -> Callable[[object], bool]:
    return lambda msg: getattr(msg, "mission_type", MISSION) == mtype


def upload(
    v: Vehicle,
    items: list[MissionItem],
    progress: Callable[[int, int], None] | None = None,
    mission_type: int = MISSION,
) -> None:
    n, name = len(items), NAMES[mission_type]
    v.conn.mav.mission_count_send(v.sysid, v.compid, n, mission_type)
    retries = 0
    sent: set[int] = set()
    while True:
        msg = v.recv(
            ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
            ITEM_TIMEOUT if sent else ACK_TIMEOUT,
            _of_type(mission_type),
        )
        if msg is None:
            retries += 1
            if retries > RETRIES:
                raise MissionTransferError(f"{name} upload")
            if not sent:
                v.conn.mav.mission_count_send(v.sysid, v.compid, n, mission_type)
            continue
        retries = 0
        if msg.get_type() == "MISSION_ACK":
            if msg.type != m.MAV_MISSION_ACCEPTED:
                raise MissionTransferError(f"{name} upload", msg.type)
            if len(sent) < n:
                raise MissionTransferError(f"{name} upload ended early", msg.type)
            return
        if not 0 <= msg.seq < n:
            raise MissionTransferError(f"{name} upload: vehicle asked for item {msg.seq} of {n}")
        _send_item(v, items[msg.seq], mission_type)
        sent.add(msg.seq)
        if progress:
            progress(len(sent), n)


def download(
    v: Vehicle, progress: Callable[[int, int], None] | None = None, mission_type: int = MISSION
) -> list[MissionItem]:
    name = NAMES[mission_type]
    count = None
    for _ in range(RETRIES):
        v.conn.mav.mission_request_list_send(v.sysid, v.compid, mission_type)
        msg = v.recv(["MISSION_COUNT"], ACK_TIMEOUT, _of_type(mission_type))
        if msg is not None:
            count = msg.count
            break
    if count is None:
        raise MissionTransferError(f"{name} download")
    items: list[MissionItem] = []
    while len(items) < count:
        seq = len(items)
        for _ in range(RETRIES):
            v.conn.mav.mission_request_int_send(v.sysid, v.compid, seq, mission_type)
            msg = v.recv(
                ["MISSION_ITEM_INT", "MISSION_ACK"],
                ITEM_TIMEOUT * 4,
                lambda x, s=seq: getattr(x, "seq", s) == s and _of_type(mission_type)(x),
            )
            if msg is not None:
                break
        else:
            raise MissionTransferError(f"{name} download of item {seq}")
        if msg.get_type() == "MISSION_ACK":
            raise MissionTransferError(f"{name} download", msg.type)
        items.append(
            MissionItem(
                msg.seq,
                msg.frame,
                msg.command,
                msg.current,
                msg.autocontinue,
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                msg.x,
                msg.y,
                msg.z,
                mission_type,
            )
        )
        if progress:
            progress(len(items), count)
    v.conn.mav.mission_ack_send(v.sysid, v.compid, m.MAV_MISSION_ACCEPTED, mission_type)
    return items


def clear(v: Vehicle, mission_type: int = MISSION) -> None:
    name = NAMES[mission_type]
    for _ in range(RETRIES):
        v.conn.mav.mission_clear_all_send(v.sysid, v.compid, mission_type)
        msg = v.recv(["MISSION_ACK"], ACK_TIMEOUT, _of_type(mission_type))
        if msg is not None:
            if msg.type != m.MAV_MISSION_ACCEPTED:
                raise MissionTransferError(f"{name} clear", msg.type)
            return
        time.sleep(0)
    raise MissionTransferError(f"{name} clear")
