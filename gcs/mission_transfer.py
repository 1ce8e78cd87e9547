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


class MissionTransferError(RuntimeError):
    def __init__(self, what: str, result: int | None = None) -> None:
        reason = "timed out" if result is None else m.enums["MAV_MISSION_RESULT"][result].name
        super().__init__(f"{what}: {reason}")
        self.result = result


def _send_item(v: Vehicle, it: MissionItem) -> None:
    v.conn.mav.mission_item_int_send(v.sysid, v.compid, it.seq, it.frame, it.command, it.current, it.autocontinue,
                                     it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, MISSION)  # fmt: skip


def upload(v: Vehicle, items: list[MissionItem], progress: Callable[[int, int], None] | None = None) -> None:
    n = len(items)
    v.conn.mav.mission_count_send(v.sysid, v.compid, n, MISSION)
    retries = 0
    sent: set[int] = set()
    while True:
        msg = v.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], ITEM_TIMEOUT if sent else ACK_TIMEOUT)
        if msg is None:
            retries += 1
            if retries > RETRIES:
                raise MissionTransferError("mission upload")
            if not sent:
                v.conn.mav.mission_count_send(v.sysid, v.compid, n, MISSION)
            continue
        retries = 0
        if msg.get_type() == "MISSION_ACK":
            if msg.type != m.MAV_MISSION_ACCEPTED:
                raise MissionTransferError("mission upload", msg.type)
            if len(sent) < n:
                raise MissionTransferError("mission upload ended early", msg.type)
            return
        if not 0 <= msg.seq < n:
            raise MissionTransferError(f"mission upload: vehicle asked for item {msg.seq} of {n}")
        _send_item(v, items[msg.seq])
        sent.add(msg.seq)
        if progress:
            progress(len(sent), n)


def download(v: Vehicle, progress: Callable[[int, int], None] | None = None) -> list[MissionItem]:
    count = None
    for _ in range(RETRIES):
        v.conn.mav.mission_request_list_send(v.sysid, v.compid, MISSION)
        msg = v.recv(["MISSION_COUNT"], ACK_TIMEOUT)
        if msg is not None:
            count = msg.count
            break
    if count is None:
        raise MissionTransferError("mission download")
    items: list[MissionItem] = []
    while len(items) < count:
        seq = len(items)
        for _ in range(RETRIES):
            v.conn.mav.mission_request_int_send(v.sysid, v.compid, seq, MISSION)
            msg = v.recv(["MISSION_ITEM_INT", "MISSION_ACK"], ITEM_TIMEOUT * 4,
                         lambda x, s=seq: getattr(x, "seq", s) == s)  # fmt: skip
            if msg is not None:
                break
        else:
            raise MissionTransferError(f"mission download of item {seq}")
        if msg.get_type() == "MISSION_ACK":
            raise MissionTransferError("mission download", msg.type)
        items.append(MissionItem(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1,
                                 msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z))  # fmt: skip
        if progress:
            progress(len(items), count)
    v.conn.mav.mission_ack_send(v.sysid, v.compid, m.MAV_MISSION_ACCEPTED, MISSION)
    return items


def clear(v: Vehicle) -> None:
    for _ in range(RETRIES):
        v.conn.mav.mission_clear_all_send(v.sysid, v.compid, MISSION)
        msg = v.recv(["MISSION_ACK"], ACK_TIMEOUT)
        if msg is not None:
            if msg.type != m.MAV_MISSION_ACCEPTED:
                raise MissionTransferError("mission clear", msg.type)
            return
        time.sleep(0)
    raise MissionTransferError("mission clear")
