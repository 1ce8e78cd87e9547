"""Fence and rally through the mission service's one transfer engine, in-process with the fake sender: upload
(ITEM_INT and ITEM), staging, PX4's refusals, download, clear by type, ACK repeats and abandonment per type."""

import math

from autopilot.common.geo import DEFAULT_HOME, ned_to_geodetic
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.mission_service import ABORT_S, ACK_REPEAT_S, MissionService
from tests.support.mavlink_fakes import Client, Rig

GCS = Client()
REL = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
FENCE, RALLY, MISSION, ALL = (
    m.MAV_MISSION_TYPE_FENCE,
    m.MAV_MISSION_TYPE_RALLY,
    m.MAV_MISSION_TYPE_MISSION,
    m.MAV_MISSION_TYPE_ALL,
)
INC = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION


def _spec(seq, command, north, east, p1=0.0, z=0.0, frame=REL):
    g = ned_to_geodetic(DEFAULT_HOME, north, east, 0.0)
    return (seq, frame, command, p1, round(g.lat * 1e7), round(g.lon * 1e7), z)


def _msg(spec, mtype, as_float=False):
    seq, frame, command, p1, x, y, z = spec
    if as_float:
        return GCS.msg(
            "mission_item", 1, 1, seq, frame, command, 0, 1, p1, 0, 0, math.nan, x * 1e-7, y * 1e-7, z, mtype
        )
    return GCS.msg("mission_item_int", 1, 1, seq, frame, command, 0, 1, p1, 0, 0, math.nan, x, y, z, mtype)


def square(half=20.0):
    corners = ((half, half), (half, -half), (-half, -half), (-half, half))
    return [_spec(i, INC, n, e, p1=4) for i, (n, e) in enumerate(corners)]


def rally(*points):
    return [_spec(i, m.MAV_CMD_NAV_RALLY_POINT, n, e, z=10.0) for i, (n, e) in enumerate(points)]


def _upload(rig, svc, specs, mtype, as_float=False):
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, len(specs), mtype))
    for spec in specs:
        frames = rig.link.sent()
        acks = [f for f in frames if f.get_type() == "MISSION_ACK"]
        if acks:
            return acks
        (req,) = [f for f in frames if f.get_type() == "MISSION_REQUEST_INT"]
        assert req.seq == spec[0] and req.mission_type == mtype
        svc.handle(rig.link, _msg(spec, mtype, as_float))
    return rig.link.sent("MISSION_ACK")


def test_a_fence_upload_as_int_or_float_is_stored_and_given_to_the_vehicle():
    for as_float in (False, True):
        rig = Rig()
        svc = MissionService(rig.port)
        (ack,) = _upload(rig, svc, square(), FENCE, as_float)
        assert ack.type == m.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
        (fence,) = rig.vehicle.fences
        (poly,) = fence.polygons
        north, east = poly.vertices[0]
        assert poly.inclusion and abs(north - 20.0) < 0.3 and abs(east - 20.0) < 0.3  # float32 degrees
        assert len(svc.stores[FENCE].items) == 4 and svc.items == [] and rig.vehicle.missions == []
        assert rig.said("fence of 4 items accepted")


def test_rally_upload_and_download_echo_as_asked():
    rig = Rig()
    svc = MissionService(rig.port)
    specs = rally((30.0, 0.0), (0.0, -40.0))
    (ack,) = _upload(rig, svc, specs, RALLY)
    assert ack.type == m.MAV_MISSION_ACCEPTED and ack.mission_type == RALLY
    (points,) = rig.vehicle.rally
    assert abs(points[0][0] - 30.0) < 0.05 and abs(points[1][1] + 40.0) < 0.05 and abs(points[0][2] + 10.0) < 1e-6
    svc.handle(rig.link, GCS.msg("mission_request_list", 1, 1, RALLY))
    (count,) = rig.link.sent("MISSION_COUNT")
    assert count.count == 2 and count.mission_type == RALLY
    svc.handle(rig.link, GCS.msg("mission_request_int", 1, 1, 1, RALLY))
    (it,) = rig.link.sent("MISSION_ITEM_INT")
    assert (it.seq, it.command, it.x, it.y, it.z, it.mission_type) == (
        1,
        specs[1][2],
        specs[1][4],
        specs[1][5],
        10.0,
        RALLY,
    )
    svc.handle(rig.link, GCS.msg("mission_request", 1, 1, 0, RALLY))
    (f,) = rig.link.sent("MISSION_ITEM")
    assert abs(f.x - specs[0][4] * 1e-7) < 5e-6 and f.mission_type == RALLY
    svc.handle(rig.link, GCS.msg("mission_request_list", 1, 1, MISSION))
    assert rig.link.sent("MISSION_COUNT")[0].count == 0  # the types are stored apart


def test_refusals_keep_the_stored_fence_with_px4s_results():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, square(), FENCE)
    before = list(svc.stores[FENCE].items)
    cases = [
        ([_spec(0, INC, 1, 1, p1=2), *square()[1:3]], m.MAV_MISSION_INVALID_PARAM1, "fence item 0 refused"),  # < 3
        ([_spec(0, m.MAV_CMD_NAV_WAYPOINT, 1, 1)], m.MAV_MISSION_UNSUPPORTED, "fence item 0 refused"),
        ([_spec(0, INC, 1, 1, p1=4, frame=m.MAV_FRAME_LOCAL_NED)], m.MAV_MISSION_UNSUPPORTED_FRAME, "refused"),
        (square()[:3], m.MAV_MISSION_INVALID, "polygon at item 0 incomplete"),  # 3 of a 4-vertex polygon
        ([_spec(0, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 0, p1=-5)], m.MAV_MISSION_INVALID_PARAM1, "refused"),
    ]
    for specs, result, text in cases:
        rig.texts.clear()
        (ack,) = _upload(rig, svc, specs, FENCE)
        assert ack.type == result and ack.mission_type == FENCE, specs
        assert svc.stores[FENCE].items == before and len(rig.vehicle.fences) == 1 and rig.said(text)
        assert svc.upload is None


def test_an_item_of_another_type_ends_the_upload_with_error():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 2, FENCE))
    rig.link.sent()
    svc.handle(rig.link, _msg(square()[0], MISSION))
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_ERROR and ack.mission_type == FENCE and svc.upload is None


def test_fence_and_rally_items_in_a_mission_are_refused_as_px4_does():
    rig = Rig()
    svc = MissionService(rig.port)
    (ack,) = _upload(rig, svc, rally((5.0, 5.0)), MISSION)
    assert ack.type == m.MAV_MISSION_ERROR and ack.mission_type == MISSION and rig.vehicle.missions == []


def test_counts_beyond_px4s_storage_are_no_space():
    rig = Rig()
    svc = MissionService(rig.port)
    for mtype, n in ((FENCE, 65), (RALLY, 33)):
        svc.handle(rig.link, GCS.msg("mission_count", 1, 1, n, mtype))
        (ack,) = rig.link.sent("MISSION_ACK")
        assert ack.type == m.MAV_MISSION_NO_SPACE and ack.mission_type == mtype
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 1, 7))
    assert rig.link.sent("MISSION_ACK")[0].type == m.MAV_MISSION_UNSUPPORTED


def test_clear_by_type_and_all():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, square(), FENCE)
    _upload(rig, svc, rally((5.0, 5.0)), RALLY)
    svc.handle(rig.link, GCS.msg("mission_clear_all", 1, 1, FENCE))
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
    assert svc.stores[FENCE].items == [] and rig.vehicle.fences[-1].empty and len(svc.stores[RALLY].items) == 1
    _upload(rig, svc, square(), FENCE)
    svc.handle(rig.link, GCS.msg("mission_clear_all", 1, 1, ALL))
    assert rig.link.sent("MISSION_ACK")[0].mission_type == ALL
    assert all(not s.items for s in svc.stores.values())
    assert rig.vehicle.fences[-1].empty and rig.vehicle.rally[-1] == () and rig.vehicle.missions[-1][0] == ()
    _upload(rig, svc, rally((5.0, 5.0)), RALLY)
    (ack,) = _upload(rig, svc, [], RALLY)  # a count of 0 clears that type
    assert ack.type == m.MAV_MISSION_ACCEPTED and svc.stores[RALLY].items == [] and rig.vehicle.rally[-1] == ()


def test_one_transfer_at_a_time_whatever_the_type():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 4, FENCE))
    rig.link.sent()
    other = Client(245, 190)
    svc.handle(rig.link, other.msg("mission_count", 1, 1, 1, RALLY))
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_DENIED and ack.target_system == 245 and svc.upload.mtype == FENCE


def test_the_final_ack_repeats_carry_the_type_and_a_resent_last_item_is_acknowledged():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, rally((5.0, 5.0), (6.0, 6.0)), RALLY)
    rig.clock = ACK_REPEAT_S + 0.01
    svc.poll(rig.clock)
    (rep,) = rig.link.sent("MISSION_ACK")
    assert rep.type == m.MAV_MISSION_ACCEPTED and rep.mission_type == RALLY
    svc.handle(rig.link, _msg(rally((5.0, 5.0), (6.0, 6.0))[1], RALLY))
    (again,) = rig.link.sent("MISSION_ACK")
    assert again.type == m.MAV_MISSION_ACCEPTED and again.mission_type == RALLY


def test_a_lost_request_is_repeated_and_an_abandoned_fence_upload_keeps_the_old_fence():
    rig = Rig()
    svc = MissionService(rig.port)
    _upload(rig, svc, square(), FENCE)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 4, FENCE))
    svc.handle(rig.link, _msg(square(5.0)[0], FENCE))
    rig.link.sent()
    rig.clock = 0.3
    svc.poll(rig.clock)
    (req,) = rig.link.sent("MISSION_REQUEST_INT")
    assert req.seq == 1 and req.mission_type == FENCE
    rig.clock = ABORT_S + 1.0
    svc.poll(rig.clock)
    (ack,) = rig.link.sent("MISSION_ACK")
    assert ack.type == m.MAV_MISSION_OPERATION_CANCELLED and ack.mission_type == FENCE
    assert rig.said("fence upload timed out") and len(rig.vehicle.fences) == 1
    assert abs(svc.stores[FENCE].items[0].x - square()[0][4]) == 0


def test_a_repeated_count_re_requests_only_for_the_same_type():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 2, FENCE))
    rig.link.sent()
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 2, FENCE))  # our request was lost: ask again
    (req,) = rig.link.sent("MISSION_REQUEST_INT")
    assert req.seq == 0 and req.mission_type == FENCE
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 2, RALLY))  # the same client starts a rally upload
    (req,) = rig.link.sent("MISSION_REQUEST_INT")
    assert req.mission_type == RALLY and svc.upload.mtype == RALLY


def test_a_rounded_vertex_count_is_what_the_fence_stores():
    """PX4 rounds param1 of a vertex to the nearest integer (2.5 is 3) and the download returns the rounded count."""
    rig = Rig()
    svc = MissionService(rig.port)
    tri = [(seq, frame, command, 2.5, x, y, z) for seq, frame, command, _, x, y, z in square()[:3]]
    (ack,) = _upload(rig, svc, tri, FENCE)
    assert ack.type == m.MAV_MISSION_ACCEPTED
    assert [it.param1 for it in svc.stores[FENCE].items] == [3.0, 3.0, 3.0]
    assert len(rig.vehicle.fences[-1].polygons[0].vertices) == 3
