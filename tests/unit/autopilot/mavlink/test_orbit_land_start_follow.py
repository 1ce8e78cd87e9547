"""DO_ORBIT, DO_LAND_START, FOLLOW_TARGET and ORBIT_EXECUTION_STATUS in-process, through the port only."""

import math

from autopilot.common import mission as mi
from autopilot.common.geo import DEFAULT_HOME, GeoPoint, geodetic_to_ned
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import LandedState, Mode
from autopilot.control.orbit import Orbit
from autopilot.mavlink.commands import MAV_RESULT_CANCELLED, Command, CommandService
from autopilot.mavlink.follow_target_service import FollowTargetService
from autopilot.mavlink.mission_service import MissionService
from autopilot.mavlink.streams import orbit_execution_status
from autopilot.mavlink.streams.registry import STREAMS
from tests.support.mavlink_fakes import Client, FakeSender, FakeVehicle, Rig

NAN = math.nan
GCS = Client()
REL = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _flying() -> Rig:
    return Rig(FakeVehicle(armed=True, landed=LandedState.IN_AIR))


def _ack(link: FakeSender):
    (ack,) = link.sent("COMMAND_ACK")
    return ack


def test_orbit_long_passes_radius_speed_yaw_and_the_centre_in_local_ned():
    rig = _flying()
    svc = CommandService(rig.port)
    lat, lon = DEFAULT_HOME.lat + 1e-4, DEFAULT_HOME.lon
    svc.handle(
        rig.link,
        GCS.msg("command_long", 1, 1, m.MAV_CMD_DO_ORBIT, 0, -7.0, 3.0, 3, NAN, lat, lon, DEFAULT_HOME.alt + 12.0),
    )
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED
    ((what, (center, z, radius, speed, yaw)),) = rig.vehicle.calls
    assert what == "orbit" and (radius, speed, yaw) == (-7.0, 3.0, 3)
    n, e, _ = geodetic_to_ned(DEFAULT_HOME, GeoPoint(lat, lon, DEFAULT_HOME.alt))
    assert math.isclose(center[0], n, abs_tol=0.05) and abs(center[1]) < 0.05
    assert math.isclose(z, -12.0, abs_tol=1e-3)  # param7 AMSL


def test_orbit_int_with_unset_centre_and_an_amsl_altitude_in_any_frame():
    rig = _flying()
    unset = 2**31 - 1
    alt = DEFAULT_HOME.alt + 9.0  # AMSL even in a relative frame, as PX4 reads it (and MAVSDK sends it)
    msg = GCS.msg("command_int", 1, 1, REL, m.MAV_CMD_DO_ORBIT, 0, 0, 5.0, NAN, NAN, NAN, unset, unset, alt)
    CommandService(rig.port).handle(rig.link, msg)
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED
    ((_, (center, z, radius, _, _)),) = rig.vehicle.calls
    # no centre: the vehicle's (or the current orbit's)
    assert center is None and math.isclose(z, -9.0, abs_tol=1e-3) and radius == 5.0


def test_orbit_refusals_change_nothing():
    rig = Rig()  # disarmed, on the ground
    svc = CommandService(rig.port)
    svc.handle(rig.link, GCS.msg("command_long", 1, 1, m.MAV_CMD_DO_ORBIT, 0, 5.0, 2.0, NAN, NAN, NAN, NAN, NAN))
    assert _ack(rig.link).result == m.MAV_RESULT_TEMPORARILY_REJECTED and rig.said("orbit refused: not flying")
    rig = _flying()
    svc = CommandService(rig.port)
    svc.handle(rig.link, GCS.msg("command_long", 1, 1, m.MAV_CMD_DO_ORBIT, 0, 5.0, 2.0, NAN, NAN, 91.0, 8.0, NAN))
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED and rig.said("invalid centre")
    svc.handle(rig.link, GCS.msg("command_long", 1, 1, m.MAV_CMD_DO_ORBIT, 0, 5.0, 2.0, 7, NAN, NAN, NAN, NAN))
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED and rig.said("yaw behaviour 7")
    assert rig.vehicle.calls == []


def test_orbit_execution_status_only_while_orbiting():
    link = FakeSender()
    assert STREAMS[m.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS] is orbit_execution_status.STREAM
    assert (orbit_execution_status.STREAM.gcs_hz, orbit_execution_status.STREAM.api_hz) == (2.0, 5.0)

    class T:
        time_boot_ms = 1500
        home = DEFAULT_HOME
        orbit = None

    orbit_execution_status.send(link.mav, T)
    assert link.sent() == []
    T.orbit = Orbit((0.0, 0.0, -10.0), 6.0, -2.0)
    orbit_execution_status.send(link.mav, T)
    (st,) = link.sent("ORBIT_EXECUTION_STATUS")
    assert st.radius == -6.0 and st.frame == m.MAV_FRAME_GLOBAL and st.time_usec == 1_500_000
    assert (st.x, st.y) == (round(DEFAULT_HOME.lat * 1e7), round(DEFAULT_HOME.lon * 1e7))
    assert math.isclose(st.z, DEFAULT_HOME.alt + 10.0, abs_tol=1e-3)


def test_requesting_orbit_execution_status_outside_orbit_is_denied_as_px4_does():
    class T:
        time_boot_ms = 1500
        home = DEFAULT_HOME
        orbit = None

    rig = Rig(FakeVehicle(armed=True, landed=LandedState.IN_AIR), telemetry=T)
    svc = CommandService(rig.port)
    request = GCS.msg(
        "command_long", 1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, m.MAVLINK_MSG_ID_ORBIT_EXECUTION_STATUS, 0, 0, 0, 0, 0, 0
    )
    svc.handle(rig.link, request)
    (ack,) = rig.link.sent()  # and nothing else
    assert ack.get_type() == "COMMAND_ACK" and ack.result == m.MAV_RESULT_DENIED
    assert rig.said("no ORBIT_EXECUTION_STATUS now")
    T.orbit = Orbit((0.0, 0.0, -10.0), 5.0, 2.0)  # an orbit runs
    svc.handle(rig.link, request)
    ack, st = rig.link.sent()
    assert ack.get_type() == "COMMAND_ACK" and ack.result == m.MAV_RESULT_ACCEPTED
    assert st.get_type() == "ORBIT_EXECUTION_STATUS" and st.radius == 5.0


_item = GCS.mission_item


def _upload(rig, svc, commands):
    svc.handle(rig.link, GCS.msg("mission_count", 1, 1, len(commands), 0))
    for seq, cmd in enumerate(commands):
        rig.link.sent("MISSION_REQUEST_INT")
        svc.handle(rig.link, _item(seq, cmd))
    (ack,) = rig.link.sent("MISSION_ACK")
    return ack.type


WP, LS, LAND = m.MAV_CMD_NAV_WAYPOINT, m.MAV_CMD_DO_LAND_START, m.MAV_CMD_NAV_LAND
LAND_START = Command(m.MAV_CMD_DO_LAND_START, (NAN,) * 7, False)


def test_land_start_jumps_to_the_marker_in_mission_mode():
    rig = _flying()
    svc = MissionService(rig.port)
    assert _upload(rig, svc, [WP, WP, LS, WP, LAND]) == m.MAV_MISSION_ACCEPTED
    res = svc.command_land_start(rig.port, rig.link, LAND_START)
    assert res.result == m.MAV_RESULT_ACCEPTED
    waypoints, current, new = rig.vehicle.missions[-1]
    assert current == 2 and not new  # flown from the marker (passed at once) to item 3, then the landing
    assert rig.vehicle.mode is Mode.MISSION


def test_land_start_without_a_landing_sequence_is_cancelled_as_px4():
    rig = _flying()
    svc = MissionService(rig.port)
    _upload(rig, svc, [WP, WP, LAND])
    res = svc.command_land_start(rig.port, rig.link, LAND_START)
    assert (res.result, res.text) == (MAV_RESULT_CANCELLED, "planned mission landing not available")
    assert rig.vehicle.mode is Mode.HOLD and len(rig.vehicle.missions) == 1
    disarmed = Rig()
    svc = MissionService(disarmed.port)
    _upload(disarmed, svc, [WP, LS, LAND])
    assert svc.command_land_start(disarmed.port, disarmed.link, LAND_START).result == m.MAV_RESULT_TEMPORARILY_REJECTED


def test_land_start_items_pass_validation_with_px4s_sequence_rules():
    def items(cmds):
        return [mi.MissionItem(i, REL, c, 0, 1, 0, 0, 0, 0, 0, 0, 5.0) for i, c in enumerate(cmds)]

    assert mi.validate(items([LS])[0]) == m.MAV_MISSION_ACCEPTED
    assert mi.validate_sequence(items([WP, LS, WP, LAND]))[0] == m.MAV_MISSION_ACCEPTED
    assert mi.validate_sequence(items([WP, LS, LS, LAND])) == (m.MAV_MISSION_INVALID, "more than one land start")
    assert mi.validate_sequence(items([WP, LS, WP]))[0] == m.MAV_MISSION_INVALID  # nothing to land on
    assert mi.land_start_index(items([WP, LS, WP, LAND])) == 1
    assert mi.land_start_index(items([LS, WP, LAND])) is None  # PX4 searches from item 1


def _target(lat=DEFAULT_HOME.lat, lon=DEFAULT_HOME.lon, alt=DEFAULT_HOME.alt, caps=3, vel=(1.0, 0.0, 0.0)):
    return GCS.msg(
        "follow_target",
        0,
        caps,
        round(lat * 1e7),
        round(lon * 1e7),
        alt,
        list(vel),
        [0.0] * 3,
        [1.0, 0.0, 0.0, 0.0],
        [0.0] * 3,
        [0.0] * 3,
        0,
    )


def test_follow_target_messages_become_ned_targets_and_loss_after_3_s():
    rig = _flying()
    rig.vehicle.mode = Mode.FOLLOW_TARGET
    svc = FollowTargetService(rig.port)
    assert "FOLLOW_TARGET" in svc.handlers()
    svc.handle(rig.link, _target(lat=DEFAULT_HOME.lat + 1e-4, alt=DEFAULT_HOME.alt + 2.0))
    ((pos, vel),) = rig.vehicle.targets
    assert math.isclose(pos[0], 11.1, abs_tol=0.1) and abs(pos[1]) < 1e-6 and math.isclose(pos[2], -2.0, abs_tol=1e-3)
    assert vel == (1.0, 0.0, 0.0)
    svc.handle(rig.link, _target(caps=1))
    assert rig.vehicle.targets[-1][1] is None  # no velocity bit: no velocity
    rig.clock = 2.9
    svc.poll(rig.clock)
    assert len(rig.vehicle.targets) == 2
    rig.clock = 3.1
    svc.poll(rig.clock)
    assert rig.vehicle.targets[-1] == (None, None) and rig.said("follow target lost")


def test_follow_target_without_a_position_is_refused_once():
    rig = _flying()
    svc = FollowTargetService(rig.port)
    svc.handle(rig.link, _target(caps=2))
    svc.handle(rig.link, _target(caps=2))
    svc.handle(rig.link, _target(lat=95.0))
    assert rig.vehicle.targets == []
    assert [t for t, _ in rig.texts] == ["follow target: message without a position"]


def test_set_mode_reaches_orbit_and_follow_target_by_px4s_numbers():
    from autopilot.common.modes import px4_mode_name

    rig = _flying()
    svc = CommandService(rig.port)
    for (main, sub), mode in (((3, 1), Mode.ORBIT), ((4, 8), Mode.FOLLOW_TARGET)):
        svc.handle(rig.link, GCS.msg("command_long", 1, 1, m.MAV_CMD_DO_SET_MODE, 0, 1, main, sub, 0, 0, 0, 0))
        assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED and rig.vehicle.mode is mode
        assert mode.custom_mode == (main << 16) | (sub << 24) and px4_mode_name(mode.custom_mode) == mode.name
    svc.handle(rig.link, GCS.msg("command_long", 1, 1, m.MAV_CMD_DO_SET_MODE, 0, 1, 3, 7, 0, 0, 0, 0))
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED  # a POSCTL sub-mode PX4 does not have


def test_every_stream_with_nothing_to_send_yet_is_denied_on_request():
    """PX4 answers REQUEST_MESSAGE with DENIED when the stream sends nothing (no sample yet, no modes change)."""

    class Empty:  # a vehicle before its first step
        imu = actuators = modes_seq = orbit = None

    def sends_nothing_yet(st) -> bool:
        try:
            return not st.send(FakeSender().mav, Empty)
        except AttributeError:  # a stream that always sends reads fields the empty vehicle does not have
            return False

    guarded = {sid: st for sid, st in STREAMS.items() if sends_nothing_yet(st)}
    assert {st.name for st in guarded.values()} >= {
        "HIGHRES_IMU",
        "SCALED_IMU",
        "SCALED_PRESSURE",
        "SERVO_OUTPUT_RAW",
        "AVAILABLE_MODES_MONITOR",
        "ORBIT_EXECUTION_STATUS",
    }
    rig = Rig(FakeVehicle(), telemetry=Empty)
    svc = CommandService(rig.port)
    for sid, st in guarded.items():
        svc.handle(rig.link, GCS.msg("command_long", 1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, sid, 0, 0, 0, 0, 0, 0))
        (ack,) = rig.link.sent()
        assert ack.get_type() == "COMMAND_ACK" and ack.result == m.MAV_RESULT_DENIED, st.name
        assert rig.said(f"no {st.name} now")
