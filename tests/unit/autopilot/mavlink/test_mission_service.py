"""The mission service in-process (MAVSDK's MavlinkMissionTransferServer tests are the model): staging, requests,
retries on the port's clock, refusals that keep the stored mission, download echo, progress."""

import math

from autopilot.commander import MissionProgress
from autopilot.common.modes import Mode
from autopilot.mavlink.commands import Command
from autopilot.mavlink.mission_service import ABORT_S, RETRY_S, MissionService
from tests.support.mavlink_fakes import Client, Rig

from pymavlink.dialects.v20 import common as m  # isort: skip

GCS = Client()
REL = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _item(seq, command=m.MAV_CMD_NAV_WAYPOINT, lat=47.3977, lon=8.5456, alt=5.0, frame=REL):
    return GCS.msg("mission_item_int", 1, 1, seq, frame, command, 0, 1, 0, 0.5, 0, math.nan,
                   round(lat * 1e7), round(lon * 1e7), alt, 0)  # fmt: skip


def _upload(rig, svc, n):
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, n, 0))
    for seq in range(n):
        (req,) = rig.link.sent("MISSION_REQUEST_INT")
        assert req.seq == seq and (req.target_system, req.target_component) == (255, 190)
        svc.handle(rig.link, _item(seq))
    return rig.link.sent("MISSION_ACK")


def test_upload_requests_each_item_then_accepts_and_loads_the_mission():
    rig = Rig()
    svc = MissionService(rig.port)
    (ack,) = _upload(rig, svc, 3)
    assert ack.type == m.MAV_MISSION_ACCEPTED
    waypoints, current, new = rig.vehicle.missions[-1]
    assert len(waypoints) == 3 and current == 0 and new
    assert [it.seq for it in svc.items] == [0, 1, 2] and rig.said("mission of 3 items accepted")


def test_a_lost_request_is_repeated_after_the_retry_time_and_the_upload_abandoned_later():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 2, 0))
    assert rig.link.sent("MISSION_REQUEST_INT")[0].seq == 0
    rig.clock = RETRY_S / 2
    svc.poll(rig.clock)
    assert rig.link.sent() == []  # not yet
    rig.clock = RETRY_S * 1.5
    svc.poll(rig.clock)
    assert rig.link.sent("MISSION_REQUEST_INT")[0].seq == 0
    rig.clock += ABORT_S + 0.1
    svc.poll(rig.clock)
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_OPERATION_CANCELLED and svc.upload is None and rig.said("timed out")


def test_a_refused_item_keeps_the_stored_mission():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, 2)
    before = list(svc.items)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 2, 0))
    rig.link.sent()
    svc.handle(rig.link, _item(0, command=m.MAV_CMD_NAV_LOITER_TURNS))
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_UNSUPPORTED and svc.items == before and len(rig.vehicle.missions) == 1
    assert rig.said("mission item 0 refused")


def test_fence_upload_is_unsupported():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 3, m.MAV_MISSION_TYPE_FENCE))
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_UNSUPPORTED and ack.mission_type == m.MAV_MISSION_TYPE_FENCE


def test_download_echoes_items_as_int_or_float_as_asked():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, 2)
    svc.handle(rig.link, GCS.msg("mission_request_list", 1, 1, 0))
    assert rig.link.sent("MISSION_COUNT")[0].count == 2
    svc.handle(rig.link, GCS.msg("mission_request_int", 1, 1, 1, 0))
    (it,) = rig.link.sent("MISSION_ITEM_INT")
    assert (it.seq, it.x, it.y, it.z) == (1, round(47.3977e7), round(8.5456e7), 5.0)
    svc.handle(rig.link, GCS.msg("mission_request", 1, 1, 0, 0))
    (it,) = rig.link.sent("MISSION_ITEM")
    assert abs(it.x - 47.3977) < 4e-6 and it.current == 1  # float32: one ulp at 47° is 3.8e-6
    svc.handle(rig.link, GCS.msg("mission_request_int", 1, 1, 7, 0))
    assert rig.link.sent("MISSION_ACK")[0].type == m.MAV_MISSION_INVALID_SEQUENCE


def test_set_current_command_moves_the_vehicle_to_that_item():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, 3)
    cmd = Command(m.MAV_CMD_DO_SET_MISSION_CURRENT, (2.0, *([math.nan] * 6)), False)
    assert svc.command_set_current(rig.port, rig.link, cmd).result == m.MAV_RESULT_ACCEPTED
    _, current, new = rig.vehicle.missions[-1]
    assert current == 2 and not new
    bad = Command(m.MAV_CMD_DO_SET_MISSION_CURRENT, (9.0, *([math.nan] * 6)), False)
    assert svc.command_set_current(rig.port, rig.link, bad).result == m.MAV_RESULT_DENIED


def test_reached_items_and_progress_go_to_every_link():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, 3)
    rig.link.sent()
    rig.vehicle.mode = Mode.MISSION
    rig.vehicle.progress = MissionProgress(True, False, 1)
    svc.on_reached((0,))
    sent = rig.link.sent()
    assert [x.get_type() for x in sent] == ["MISSION_ITEM_REACHED", "MISSION_CURRENT"]
    assert sent[0].seq == 0 and (sent[1].seq, sent[1].total, sent[1].mission_state) == (1, 3, m.MISSION_STATE_ACTIVE)
    rig.vehicle.progress = MissionProgress(True, True, None)
    assert svc.state() == m.MISSION_STATE_COMPLETE and svc.current_seq() == 2
