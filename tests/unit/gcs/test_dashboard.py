"""gcs/dashboard.py: the ``monitor`` dashboard's state and rendering, fed real pymavlink messages over a byte wire."""

import json
import math

import pytest
from rich.console import Console

from autopilot.common.modes import LandedState, Mode
from autopilot.common.rotations import quat_from_euler_zyx
from gcs.dashboard import DASH, Dashboard
from gcs.link import m
from tests.support.gcs_wire import Wire, attitude, feed, heartbeat, text


@pytest.fixture
def flying():
    """A dashboard after one second of a PX4-style vehicle flying a 3-item mission."""
    dash, wire = Dashboard(1, clock=None), Wire()
    q = quat_from_euler_zyx(math.radians(10.0), math.radians(-5.0), math.radians(90.0))
    qt = quat_from_euler_zyx(math.radians(10.0), math.radians(-5.0), math.radians(60.0))
    feed(
        dash,
        wire,
        [
            heartbeat(),
            m.MAVLink_extended_sys_state_message(m.MAV_VTOL_STATE_UNDEFINED, int(LandedState.IN_AIR)),
            m.MAVLink_sys_status_message(0, 0, 0, 200, 15800, 1230, 92, 0, 0, 0, 0, 0, 0),
            m.MAVLink_attitude_target_message(0, 0, list(qt), 0.0, 0.0, 0.0, 0.55),
            m.MAVLink_attitude_quaternion_message(0, *q, 0.0, 0.0, 0.0, [0.0] * 4),
            m.MAVLink_local_position_ned_message(0, 1.5, -2.25, -10.5, 3.0, 4.0, -0.5),
            m.MAVLink_global_position_int_message(0, 473977420, 85455940, 498500, 10500, 300, 400, 50, 9000),
            m.MAVLink_vfr_hud_message(5.0, 5.0, 90, 55, 498.5, 0.5),
            m.MAVLink_gps_raw_int_message(0, m.GPS_FIX_TYPE_3D_FIX, 473977420, 85455940, 498500, 80, 120, 500, 0, 12),
            m.MAVLink_mission_item_reached_message(0),
            m.MAVLink_mission_current_message(1, 3, m.MISSION_STATE_ACTIVE, 0),
            m.MAVLink_debug_vect_message(b"ASMC_S", 0, 0.012345678, -0.5, 2.0),
            m.MAVLink_debug_vect_message(b"ASMC_KA", 0, 1.23456, 0.5, 2e-5),
            m.MAVLink_statustext_message(m.MAV_SEVERITY_INFO, b"Mission started"),
        ],
        0.0,
    )
    for i in range(50):
        dash.update(wire.send(attitude(math.radians(10.0), math.radians(-5.0), math.radians(90.0))), i * 0.02)
    return dash, wire


def test_render_before_any_message():
    dash = Dashboard(1, clock=None)
    for width in (120, 80, 50):
        out = text(dash, 0.0, width)
        for title in ("Vehicle", "Link", "Attitude", "Position", "Mission", "ASMC", "Status texts"):
            assert title in out
        assert DASH in out and "no heartbeat" in out and "ARMED" not in out
    snap = dash.snapshot(0.0)
    json.dumps(snap, allow_nan=False)
    assert snap["mode"] is None and snap["armed"] is None and snap["landed"] is None and snap["stale"] is True
    assert snap["link"]["loss_pct"] is None and snap["link"]["heartbeat_age_s"] is None
    assert snap["asmc"]["ka"] is None and snap["mission"]["seq"] is None and snap["statustexts"] == []


def test_vehicle_panel(flying):
    dash, wire = flying
    out = text(dash, 1.0)
    assert "MISSION" in out and "ARMED" in out and "IN_AIR" in out and "ACTIVE" in out
    assert "15.80 V" in out and "92 %" in out and "12.3 A" in out and "QUADROTOR" in out
    assert "1.0 s ago" in out and "STALE" not in out
    dash.update(wire.send(heartbeat(Mode.HOLD, armed=False, state=m.MAV_STATE_STANDBY)), 1.5)
    out = text(dash, 1.5)
    assert "HOLD" in out and "disarmed" in out and "ARMED" not in out and "STANDBY" in out
    snap = dash.snapshot(1.5)
    assert snap["mode"] == "HOLD" and snap["armed"] is False and snap["system_status"] == "MAV_STATE_STANDBY"


def test_stale_heartbeat(flying):
    dash, _ = flying
    assert "STALE" not in text(dash, 2.9) and not dash.snapshot(2.9)["stale"]
    out = text(dash, 4.0)
    assert "STALE" in out and "4.0 s ago" in out
    assert dash.snapshot(4.0)["stale"] is True


def test_clock_gives_the_time_when_render_has_none(flying):
    dash, _ = flying
    dash.clock = lambda: 10.0
    assert dash.snapshot()["link"]["heartbeat_age_s"] == pytest.approx(10.0)
    assert "STALE" in text(dash, None)


def test_message_rates(flying):
    dash, _ = flying
    rates = dash.snapshot(1.0)["link"]["rates"]
    assert rates["ATTITUDE"] == pytest.approx(50.0, rel=0.05)
    assert next(iter(rates)) == "ATTITUDE"  # sorted, highest first
    out = text(dash, 1.0)
    assert any("ATTITUDE " in line and f" {rates['ATTITUDE']:.1f} " in line for line in out.splitlines())
    assert dash.snapshot(1.0)["link"]["counts"]["ATTITUDE"] == 50
    # the window slides: a stream that stopped decays to 0 Hz
    assert dash.snapshot(7.0)["link"]["rates"]["ATTITUDE"] == 0.0


def test_loss_from_sequence_gaps_wraps_at_256():
    dash, wire = Dashboard(1, window=10.0, clock=None), Wire()
    for i in range(300):  # over 256: the sequence number wraps
        msg = wire.send(attitude(), deliver=i % 10 != 5)
        if msg is not None:
            dash.update(msg, i * 0.01)
    snap = dash.snapshot(3.0)
    assert snap["link"]["lost"] == 30 and snap["link"]["received"] == 270
    assert snap["link"]["loss_pct"] == pytest.approx(10.0)
    assert "10.0 %" in text(dash, 3.0)


def test_loss_is_per_component():
    dash, autopilot, camera = Dashboard(1, clock=None), Wire(1, 1), Wire(1, 100)
    for i in range(20):
        dash.update(autopilot.send(attitude()), i * 0.01)
        dash.update(
            camera.send(m.MAVLink_heartbeat_message(m.MAV_TYPE_CAMERA, m.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)), i * 0.01
        )
    snap = dash.snapshot(0.2)
    assert snap["link"]["loss_pct"] == 0.0
    assert snap["mode"] is None and snap["link"]["heartbeat_age_s"] is None  # a camera's heartbeat is not the vehicle's


def test_attitude_actual_target_and_error(flying):
    dash, _ = flying
    att = dash.snapshot(1.0)["attitude"]
    assert att["roll"] == pytest.approx(10.0, abs=1e-4) and att["yaw"] == pytest.approx(90.0, abs=1e-4)
    assert att["target_roll"] == pytest.approx(10.0, abs=1e-4) and att["target_pitch"] == pytest.approx(-5.0, abs=1e-4)
    assert att["target_yaw"] == pytest.approx(60.0, abs=1e-4)
    assert att["error_deg"] == pytest.approx(30.0, abs=1e-3)
    out = text(dash, 1.0)
    assert "90.0" in out and "60.0" in out and "30.00°" in out


def test_attitude_error_from_euler_without_quaternion():
    dash, wire = Dashboard(1, clock=None), Wire()
    dash.update(wire.send(attitude(yaw=math.radians(45.0))), 0.0)
    assert dash.snapshot(0.0)["attitude"]["error_deg"] is None  # no target yet
    qt = quat_from_euler_zyx(0.0, math.radians(20.0), math.radians(45.0))
    dash.update(wire.send(m.MAVLink_attitude_target_message(0, 0, list(qt), 0, 0, 0, 0.5)), 0.1)
    assert dash.snapshot(0.1)["attitude"]["error_deg"] == pytest.approx(20.0, abs=1e-3)


def test_position(flying):
    dash, _ = flying
    pos = dash.snapshot(1.0)["position"]
    assert pos["x"] == pytest.approx(1.5) and pos["z"] == pytest.approx(-10.5) and pos["vy"] == pytest.approx(4.0)
    assert pos["rel_alt"] == pytest.approx(10.5) and pos["ground_speed"] == pytest.approx(5.0)
    assert pos["lat"] == pytest.approx(47.397742) and pos["satellites"] == 12
    out = text(dash, 1.0)
    assert "1.50  -2.25  -10.50 m" in out and "10.50 m" in out and "5.00 m/s" in out and "3D_FIX, 12 sats" in out


def test_mission_progress(flying):
    dash, wire = flying
    out = text(dash, 1.0)
    assert "2/3" in out and "ACTIVE" in out and "33 %" in out and "seq 0" in out
    mis = dash.snapshot(1.0)["mission"]
    assert mis == {
        "seq": 1,
        "total": 3,
        "state": "MISSION_STATE_ACTIVE",
        "last_reached": 0,
        "progress": pytest.approx(1 / 3),
    }
    dash.update(wire.send(m.MAVLink_mission_current_message(2, 3, m.MISSION_STATE_COMPLETE, 0)), 1.1)
    assert "3/3" in text(dash, 1.1) and "100 %" in text(dash, 1.1)
    dash.update(wire.send(m.MAVLink_mission_current_message(0, 0xFFFF, m.MISSION_STATE_NO_MISSION, 0)), 1.2)
    assert "no mission" in text(dash, 1.2) and dash.snapshot(1.2)["mission"]["progress"] is None


def test_asmc_vectors(flying):
    dash, _ = flying
    asmc = dash.snapshot(1.0)["asmc"]
    assert asmc["ka"] == pytest.approx([1.23456, 0.5, 2e-5], rel=1e-6)  # float32 on the wire
    assert asmc["s"][1] == pytest.approx(-0.5) and asmc["g"] is None
    for width in (120, 80):
        out = text(dash, 1.0, width)
        assert "1.2346" in out and "2e-05" in out and "0.012346" in out


def test_debug_vect_name_as_str_with_nuls_and_nan():
    """Older pymavlink gives char[] fields as str with trailing NULs; the PD baseline sends NaN."""
    dash, wire = Dashboard(1, clock=None), Wire()
    msg = wire.send(m.MAVLink_debug_vect_message(b"ASMC_KA", 0, math.nan, math.nan, math.nan))
    msg.name = "ASMC_KA\x00\x00\x00"
    dash.update(msg, 0.0)
    msg = wire.send(m.MAVLink_debug_vect_message(b"ASMC_S", 0, 1.0, 2.0, 3.0))
    msg.name = b"ASMC_S\x00\x00\x00\x00"
    dash.update(msg, 0.0)
    snap = dash.snapshot(0.0)
    json.dumps(snap, allow_nan=False)
    assert snap["asmc"]["ka"] == [None, None, None] and snap["asmc"]["s"] == [1.0, 2.0, 3.0]
    assert "n/a" in text(dash, 0.0)


def test_statustexts_keep_the_last_eight(flying):
    dash, wire = flying
    for i in range(10):
        dash.update(wire.send(m.MAVLink_statustext_message(m.MAV_SEVERITY_WARNING, f"warning {i}".encode())), 0.5)
    texts = dash.snapshot(1.0)["statustexts"]
    assert [t["text"] for t in texts] == [f"warning {i}" for i in range(2, 10)]
    assert texts[-1]["severity"] == "MAV_SEVERITY_WARNING" and texts[-1]["age_s"] == pytest.approx(0.5)
    out = text(dash, 1.0)
    assert "warning 9" in out and "WARNING" in out and "warning 1" not in out and "Mission started" not in out


def test_other_systems_are_ignored():
    dash, other = Dashboard(1, clock=None), Wire(sysid=2)
    feed(dash, other, [heartbeat(Mode.OFFBOARD), m.MAVLink_statustext_message(6, b"not me"), attitude(1.0)], 0.0)
    snap = dash.snapshot(0.0)
    assert snap["mode"] is None and snap["link"]["counts"] == {} and snap["link"]["ignored"] == 3
    assert snap["attitude"]["roll"] is None and snap["statustexts"] == []
    out = text(dash, 0.0)
    assert "OFFBOARD" not in out and "not me" not in out


def test_bad_data_counts_as_link_error(flying):
    dash, _ = flying
    dash.update(m.MAVLink_bad_data(b"\xfd\x09\x00", "invalid MAVLink CRC"), 1.0)
    snap = dash.snapshot(1.0)
    assert snap["link"]["errors"] == 1 and "BAD_DATA" not in snap["link"]["rates"]
    assert "errors 1" in text(dash, 1.0)


def test_mode_names_beyond_this_vehicles_modes():
    dash, wire = Dashboard(1, clock=None), Wire()
    dash.update(wire.send(heartbeat(custom=7 << 16)), 0.0)  # PX4 STABILIZED, by its custom mode
    assert dash.snapshot(0.0)["mode"] == "STABILIZED"
    dash.update(wire.send(heartbeat(custom=4, autopilot=m.MAV_AUTOPILOT_ARDUPILOTMEGA)), 0.1)
    assert dash.snapshot(0.1)["mode"] == 4  # not PX4: the raw number


def test_full_dashboard_at_narrow_widths_and_json(flying):
    dash, _ = flying
    for width in (80, 60, 40):
        out = text(dash, 1.0, width)
        assert "MISSION" in out and "ARMED" in out and "2/3" in out
    snap = dash.snapshot(1.0)
    back = json.loads(json.dumps(snap, allow_nan=False))
    assert back["mode"] == "MISSION" and back["armed"] is True and back["landed"] == "IN_AIR"
    assert back["battery"] == {"voltage": 15.8, "current": 12.3, "remaining_pct": 92.0}
    assert back["link"]["heartbeat_age_s"] == pytest.approx(1.0) and back["sensors_unhealthy"] == []


def test_rate_of_a_steady_stream_longer_than_the_window():
    dash, wire = Dashboard(1, window=5.0, clock=None), Wire()
    for i in range(200):  # 10 Hz for 20 s
        dash.update(wire.send(attitude()), i * 0.1)
    assert dash.snapshot(19.95)["link"]["rates"]["ATTITUDE"] == pytest.approx(10.0, rel=0.03)
    assert dash.snapshot(19.95)["link"]["counts"]["ATTITUDE"] == 200


def test_long_statustext_chunks_are_joined():
    dash, wire = Dashboard(1, clock=None), Wire()
    first, rest = b"x" * 50, b"and the rest"
    dash.update(wire.send(m.MAVLink_statustext_message(m.MAV_SEVERITY_ERROR, first, 7, 0)), 0.0)
    dash.update(wire.send(m.MAVLink_statustext_message(m.MAV_SEVERITY_ERROR, rest, 7, 1)), 0.0)
    assert [t["text"] for t in dash.snapshot(0.0)["statustexts"]] == [(first + rest).decode()]


def test_in_a_rich_live(flying):
    import io

    from rich.live import Live

    dash, _ = flying
    console = Console(file=io.StringIO(), width=80, force_terminal=True, height=60)
    with Live(dash.render(1.0), console=console, auto_refresh=False) as live:
        live.update(dash.render(1.5), refresh=True)
    assert "MISSION" in console.file.getvalue()


def test_the_standard_modes_messages_are_decoded_and_cost_no_phantom_loss():
    # The vehicle sends CURRENT_MODE and AVAILABLE_MODES beyond the common dialect (autopilot/mavlink/dialect.py);
    # the gcs decodes with mavutil's dialect, so they count as received and their sequence numbers as no gap.
    from autopilot.mavlink import dialect
    from autopilot.mavlink.streams.current_mode import send_mode

    dash, wire = Dashboard(1, clock=None), Wire()
    dash.update(wire.send(heartbeat()), 0.0)
    send_mode(wire.tx, Mode.MISSION)
    dialect.send_available_modes(wire.tx, 6, 1, 6, Mode.MISSION.custom_mode, 1, "")
    data, wire.out = bytes(wire.out), bytearray()
    extra = wire.rx.parse_buffer(data)
    assert [x.get_type() for x in extra] == ["CURRENT_MODE", "AVAILABLE_MODES"]
    for x in extra:
        dash.update(x, 0.5)
    dash.update(wire.send(heartbeat()), 1.0)
    assert dash.lost == 0 and dash.received == 4 and dash.ignored == 0
