"""The mission service in-process (MAVSDK's MavlinkMissionTransferServer tests are the model): staging, requests,
retries on the port's clock, refusals that keep the stored mission, download echo, progress."""

import math

from autopilot.commander import MissionProgress
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.mavlink.commands import Command
from autopilot.mavlink.mission_service import (
    ABORT_S,
    ACK_REPEAT_S,
    REPLY_REPEATS,
    RETRY_MIN_S,
    RETRY_S,
    MissionService,
)
from tests.support.mavlink_fakes import Client, FakeSender, Rig

GCS = Client()
REL = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


_item = GCS.mission_item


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


def test_the_retry_time_follows_the_measured_round_trip_within_its_bounds():
    rig = Rig()
    svc = MissionService(rig.port)
    assert svc.retry_time((255, 190)) == RETRY_S  # nothing known yet: PX4's
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 4, 0))
    for seq, rtt in ((0, 0.002), (1, 0.002)):  # loopback: a few ms
        rig.clock += rtt
        svc.handle(rig.link, _item(seq))
    assert svc.retry_time((255, 190)) == RETRY_MIN_S
    rig.clock += RETRY_MIN_S * 1.5
    svc.poll(rig.clock)  # item 2 lost: asked again at the short timer
    assert [r.seq for r in rig.link.sent("MISSION_REQUEST_INT")] == [0, 1, 2, 2]
    rig.clock += 1.0
    svc.handle(rig.link, _item(2))  # answered late, but it was asked twice: not a round trip (Karn)
    assert svc.retry_time((255, 190)) == RETRY_MIN_S
    other = MissionService(rig.port)
    other.rtt[(255, 190)] = 0.05  # a slow link: 4 × its round trip
    assert abs(other.retry_time((255, 190)) - 0.2) < 1e-12
    other.rtt[(255, 190)] = 1.0
    assert other.retry_time((255, 190)) == RETRY_S


def test_a_duplicate_or_out_of_order_item_is_dropped_without_a_new_request():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 3, 0))
    svc.handle(rig.link, _item(0))
    assert [r.seq for r in rig.link.sent("MISSION_REQUEST_INT")] == [0, 1]
    svc.handle(rig.link, _item(0))  # crossed our re-request of item 0: PX4 ignores it, so does the vehicle
    svc.handle(rig.link, _item(2))
    assert rig.link.sent() == []  # a request now would cost MAVSDK one of item 1's five tries
    rig.clock = RETRY_S * 1.5
    svc.poll(rig.clock)
    assert [r.seq for r in rig.link.sent("MISSION_REQUEST_INT")] == [1]  # the timer asks again
    svc.handle(rig.link, _item(1))
    svc.handle(rig.link, _item(2))
    assert rig.link.sent("MISSION_ACK")[0].type == m.MAV_MISSION_ACCEPTED and len(svc.items) == 3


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


# --- the final ACK, sent again by itself (MAVSDK never re-sends the last item when that ACK is lost) -----------


def _acks_until(rig, svc, until, step=0.01):
    """Poll on the fake clock every ``step`` up to ``until``: the times at which an ACK went out, and the ACKs."""
    times, acks = [], []
    while rig.clock < until - 1e-9:
        rig.clock = round(rig.clock + step, 6)
        svc.poll(rig.clock)
        sent = rig.link.sent("MISSION_ACK")
        times += [rig.clock] * len(sent)
        acks += sent
    return times, acks


def test_the_final_ack_is_repeated_at_the_spacing_then_stops():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=3)
    rig.clock = 10.0
    (first,) = _upload(rig, svc, 3)
    times, acks = _acks_until(rig, svc, 10.0 + 10 * ACK_REPEAT_S)
    gaps = [b - a for a, b in zip((10.0, *times), times)]
    assert len(gaps) == 3 and all(ACK_REPEAT_S - 1e-9 <= g <= ACK_REPEAT_S + 0.01 + 1e-9 for g in gaps)  # ≤ 1 poll late
    for ack in (first, *acks):
        assert (ack.type, ack.mission_type) == (m.MAV_MISSION_ACCEPTED, m.MAV_MISSION_TYPE_MISSION)
        assert (ack.target_system, ack.target_component) == (255, 190)
    assert 0.1 <= ACK_REPEAT_S <= 0.25 and svc.repeats == {}
    rig.clock += ABORT_S
    svc.poll(rig.clock)
    assert rig.link.sent() == []  # nothing more, ever


def test_the_default_is_three_repeats_and_mis_ack_rpt_can_turn_them_off():
    rig = Rig()
    assert MissionService(rig.port).ack_repeats == rig.vehicle.mission_ack_repeats == 3
    rig.vehicle.mission_ack_repeats = 0  # MIS_ACK_RPT 0, read at the upload's end
    svc = MissionService(rig.port)
    assert svc.ack_repeats == 0
    _upload(rig, svc, 2)
    assert _acks_until(rig, svc, 1.0)[1] == []  # off: one ACK only


def test_anything_new_from_that_client_stops_the_repeats_at_once():
    starts = {
        "count": lambda: GCS.msg("mission_count", 1, 1, 2, 0),
        "request list": lambda: GCS.msg("mission_request_list", 1, 1, 0),
        "clear": lambda: GCS.msg("mission_clear_all", 1, 1, 0),
        "request int": lambda: GCS.msg("mission_request_int", 1, 1, 0, 0),
        "request": lambda: GCS.msg("mission_request", 1, 1, 0, 0),
        "set current": lambda: GCS.msg("mission_set_current", 1, 1, 0),
    }
    for name, msg in starts.items():
        rig = Rig()
        svc = MissionService(rig.port, ack_repeats=3)
        _upload(rig, svc, 2)
        rig.clock = ACK_REPEAT_S  # the first repeat is due, but the client has already moved on
        svc.handle(rig.link, msg())
        rig.link.sent()
        assert _acks_until(rig, svc, 10 * ACK_REPEAT_S)[1] == [], name


def test_a_new_upload_after_a_repeat_gets_only_its_own_requests_and_ack():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=3)
    _upload(rig, svc, 2)
    assert len(_acks_until(rig, svc, ACK_REPEAT_S * 1.5)[1]) == 1  # one repeat went out
    (ack,) = _upload(rig, svc, 3)  # the client starts again: MISSION_COUNT
    assert ack.type == m.MAV_MISSION_ACCEPTED and len(svc.items) == 3
    times, acks = _acks_until(rig, svc, rig.clock + 10 * ACK_REPEAT_S)
    assert len(acks) == 3  # the new upload's own repeats, not the old one's leftovers


def test_a_resent_last_item_is_acknowledged_at_once_and_the_repeats_go_on():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=3)
    _upload(rig, svc, 2)
    rig.clock = ACK_REPEAT_S / 2
    svc.handle(rig.link, _item(1))  # the client's ACK was lost and it re-sent the last item (QGC, PX4's clients)
    assert [a.type for a in rig.link.sent("MISSION_ACK")] == [m.MAV_MISSION_ACCEPTED]
    assert len(_acks_until(rig, svc, 10 * ACK_REPEAT_S)[1]) == 3


def test_repeats_go_to_the_uploading_client_on_its_link_only():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=2)
    other, qgc = FakeSender(), Client(sysid=254, compid=191)
    _upload(rig, svc, 2)
    svc.handle(other, qgc.msg("mission_request_list", 1, 1, 0))  # another client, on another link, downloads
    assert other.sent("MISSION_COUNT")[0].count == 2
    _, acks = _acks_until(rig, svc, 10 * ACK_REPEAT_S)
    assert [(a.target_system, a.target_component) for a in acks] == [(255, 190)] * 2
    # the other client gets no ACK, only its own download answer again (it never asked for anything else)
    assert [x.get_type() for x in other.sent()] == ["MISSION_COUNT"] * REPLY_REPEATS


def test_a_download_answer_is_sent_again_twice_unless_the_client_asks_first():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=3)
    _upload(rig, svc, 3)
    _acks_until(rig, svc, 10 * ACK_REPEAT_S)
    svc.handle(rig.link, GCS.msg("mission_request_int", 1, 1, 0, 0))
    assert [x.seq for x in rig.link.sent("MISSION_ITEM_INT")] == [0]
    rig.clock += ACK_REPEAT_S / 2
    svc.poll(rig.clock)
    svc.handle(rig.link, GCS.msg("mission_request_int", 1, 1, 1, 0))  # it heard item 0 and moved on
    rig.clock += ACK_REPEAT_S
    svc.poll(rig.clock)
    assert [x.seq for x in rig.link.sent("MISSION_ITEM_INT")] == [1, 1]  # item 1 again (silence), never item 0
    rig.clock += ACK_REPEAT_S
    svc.poll(rig.clock)
    assert [x.seq for x in rig.link.sent("MISSION_ITEM_INT")] == [1]  # and once more, still before 0.5 s
    assert REPLY_REPEATS * ACK_REPEAT_S < 0.5  # all before MAVSDK asks again
    rig.clock += 10 * ACK_REPEAT_S
    svc.poll(rig.clock)
    assert rig.link.sent() == []  # twice only
    off = MissionService(Rig().port, ack_repeats=0)
    assert off.ack_repeats == 0  # the benchmark's "before": no repeats of either kind


def test_the_ack_of_a_clear_or_an_empty_upload_is_not_repeated():
    rig = Rig()
    svc = MissionService(rig.port, ack_repeats=3)
    svc.handle(rig.link, GCS.msg("mission_clear_all", 1, 1, 0))
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 0, 0))
    assert [a.type for a in rig.link.sent("MISSION_ACK")] == [m.MAV_MISSION_ACCEPTED] * 2
    assert _acks_until(rig, svc, 10 * ACK_REPEAT_S)[1] == []


def test_an_upload_the_client_gave_up_is_abandoned_although_we_keep_re_requesting():
    rig = Rig()
    svc = MissionService(rig.port)
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, 3, 0))
    svc.handle(rig.link, _item(0))
    rig.link.sent()
    requests = 0
    while svc.upload is not None and rig.clock < 3 * ABORT_S:  # polled as the vehicle does, every 10 ms
        rig.clock = round(rig.clock + 0.01, 6)
        svc.poll(rig.clock)
        sent = rig.link.sent()
        requests += sum(x.get_type() == "MISSION_REQUEST_INT" for x in sent)
    assert ABORT_S < rig.clock <= ABORT_S + 0.02 and requests >= ABORT_S / RETRY_S - 2
    assert [a.type for a in sent if a.get_type() == "MISSION_ACK"] == [m.MAV_MISSION_OPERATION_CANCELLED]
    other = Client(sysid=254, compid=191)  # and the vehicle is free for the next client
    svc.handle(rig.link, other.msg("mission_count", 1, 1, 1, 0))
    (req,) = rig.link.sent("MISSION_REQUEST_INT")
    assert (req.seq, req.target_system) == (0, 254)
