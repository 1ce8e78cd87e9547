"""The ground station's transfer objects against the vehicle's mission service in this process: results, the
items that arrive, a refusal with its MAV_MISSION_RESULT, and a vehicle that never answers."""

import math
from collections import deque
from types import SimpleNamespace

import pytest

from autopilot.common.mission import MissionItem
from autopilot.mavlink.mission_service import MissionService
from gcs.link import m
from gcs.mission_transfer import Clear, Download, MissionTransferError, TransferResult, Upload
from tests.support.mavlink_fakes import Rig

REL = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


class Bridge:
    """A gcs Vehicle whose link is a MissionService in this process: what the ground station writes is handled at
    once, the answers wait in an inbox; a wait with nothing there moves the vehicle's clock on by the timeout."""

    sysid, compid = 1, 1

    def __init__(self, svc: MissionService | None, rig: Rig) -> None:
        self.svc, self.rig = svc, rig
        self.conn = SimpleNamespace(mav=m.MAVLink(self, srcSystem=255, srcComponent=190))
        self.parser = m.MAVLink(None)
        self.inbox: deque = deque()
        self.waits = 0

    def write(self, data: bytes) -> None:
        for msg in self.parser.parse_buffer(data) or []:
            if self.svc is not None:
                self.svc.handle(self.rig.link, msg)
        self.inbox.extend(self.rig.link.sent())

    def recv(self, types, timeout, cond=lambda msg: True):
        while self.inbox:
            msg = self.inbox.popleft()
            if msg.get_type() in types and cond(msg):
                return msg
        self.waits += 1
        self.rig.clock += timeout
        return None


def _items(n: int, mtype: int = m.MAV_MISSION_TYPE_MISSION) -> list[MissionItem]:
    return [
        MissionItem(i, REL, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.5, 0.0, math.nan, 473977000 + i, 85456000, 5.0, mtype)
        for i in range(n)
    ]


def test_an_upload_then_a_download_then_a_clear_each_succeed_with_the_items():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=0)
    v = Bridge(svc, rig)
    progress: list[tuple[int, int]] = []
    up = Upload(v, _items(3), progress=lambda done, n: progress.append((done, n)))
    up.run()
    assert up.result is TransferResult.SUCCESS and progress == [(1, 3), (2, 3), (3, 3)]
    assert [(it.seq, it.x) for it in svc.items] == [(i, 473977000 + i) for i in range(3)]
    down = Download(v)
    got = down.run()
    assert down.result is TransferResult.SUCCESS
    assert [(it.seq, it.command, it.x, it.y, it.z) for it in got] == [
        (it.seq, it.command, it.x, it.y, it.z) for it in _items(3)
    ]
    clear = Clear(v)
    clear.run()
    assert clear.result is TransferResult.SUCCESS and svc.items == []


def test_a_refused_upload_ends_refused_with_the_vehicles_result():
    rig = Rig()
    v = Bridge(MissionService(rig.port, ack_repeats=0), rig)
    fence_item = _items(1)[0]._replace(command=m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)  # not a mission item
    up = Upload(v, [fence_item])
    with pytest.raises(MissionTransferError) as err:
        up.run()
    assert up.result is TransferResult.REFUSED and err.value.outcome is TransferResult.REFUSED
    assert err.value.result == m.MAV_MISSION_ERROR and "MAV_MISSION_ERROR" in str(err.value)


@pytest.mark.parametrize(("transfer", "waits"), [(Upload, Upload.tries), (Download, Download.tries)])
def test_a_vehicle_that_never_answers_times_out_after_the_transfers_tries(transfer, waits):
    rig = Rig()
    v = Bridge(None, rig)
    t = transfer(v, _items(2)) if transfer is Upload else transfer(v)
    with pytest.raises(MissionTransferError, match="timed out"):
        t.run()
    assert t.result is TransferResult.TIMEOUT and v.waits == waits
