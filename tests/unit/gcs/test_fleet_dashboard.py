"""gcs/fleet_dashboard.py: ``monitor`` on a link several vehicles share, fed real encoded messages of three systems
(two vehicles and a ground station) over byte wires, rendered on a recording console."""

import argparse
import json
import math

import pytest

from autopilot.common.modes import Mode
from autopilot.common.rotations import quat_from_euler_zyx
from gcs import live
from gcs.dashboard import DASH, Dashboard
from gcs.fleet_dashboard import COLUMNS, FleetDashboard
from gcs.link import m
from tests.support.gcs_wire import Wire, feed, heartbeat, text


def flying_messages(yaw_error_deg: float, mission_seq: int, ka: float, north: float):
    q = quat_from_euler_zyx(0.0, 0.0, math.radians(90.0))
    qt = quat_from_euler_zyx(0.0, 0.0, math.radians(90.0 - yaw_error_deg))
    return [
        heartbeat(),
        m.MAVLink_attitude_target_message(0, 0, list(qt), 0.0, 0.0, 0.0, 0.55),
        m.MAVLink_attitude_quaternion_message(0, *q, 0.0, 0.0, 0.0, [0.0] * 4),
        m.MAVLink_local_position_ned_message(0, north, -2.25, -10.5, 0.0, 0.0, 0.0),
        m.MAVLink_global_position_int_message(0, 473977420, 85455940, 498500, 10500, 0, 0, 0, 9000),
        m.MAVLink_mission_current_message(mission_seq, 3, m.MISSION_STATE_ACTIVE, 0),
        m.MAVLink_debug_vect_message(b"ASMC_KA", 0, ka, 0.5, 2e-5),
    ]


@pytest.fixture
def fleet():
    """Vehicle 1 flying a mission, vehicle 2 disarmed in HOLD, and a ground station's heartbeat, all at t = 0."""
    dash = FleetDashboard(clock=None)
    one, two, gcs = Wire(sysid=1), Wire(sysid=2), Wire(sysid=255, compid=190)
    feed(dash, one, flying_messages(30.0, 1, 1.23456, 1.5), 0.0)
    feed(dash, two, [heartbeat(Mode.HOLD, armed=False), m.MAVLink_mission_current_message(0, 0, 0, 0)], 0.0)
    feed(dash, gcs, [m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)], 0.0)
    return dash, one, two


def row_of(out: str, sysid: int) -> str:
    rows = [line for line in out.splitlines() if line.split()[:2] in ([str(sysid), "MISSION"], [str(sysid), "HOLD"])]
    assert len(rows) == 1, out
    return rows[0]


def test_a_row_per_vehicle_heard(fleet):
    dash, _, _ = fleet
    assert dash.sysids == [1, 2]  # the ground station (MAV_AUTOPILOT_INVALID) is not a vehicle
    out = text(dash, 0.5, width=140)
    assert "2 vehicles on this link" in out and "--sysid N" in out
    for col in COLUMNS:
        assert col in out, col
    one, two = row_of(out, 1), row_of(out, 2)
    assert "MISSION" in one and "ARMED" in one and "0 %, 0.5 s" in one  # loss, heartbeat age
    assert "1.5, -2.2, 10.5" in one  # north, east from LOCAL_POSITION_NED, altitude above home
    assert "2/3 33 %" in one and "30.00°" in one and "1.2346 0.5000 0.0000" in one
    assert "HOLD" in two and "disarmed" in two and "no mission" in two
    assert row_of(out, 2).count(DASH) >= 3  # no position, attitude or Ka from vehicle 2 yet


def test_snapshot_lists_every_vehicle(fleet):
    dash, _, _ = fleet
    snap = json.loads(json.dumps(dash.snapshot(0.5), allow_nan=False))
    assert [v["sysid"] for v in snap["vehicles"]] == [1, 2]
    one, two = snap["vehicles"]
    assert one["mode"] == "MISSION" and one["armed"] is True and one["mission"]["progress"] == pytest.approx(1 / 3)
    assert one["attitude"]["error_deg"] == pytest.approx(30.0, abs=1e-4)
    assert one["asmc"]["ka"][0] == pytest.approx(1.23456, rel=1e-6)  # float32 on the wire
    assert two["mode"] == "HOLD" and two["armed"] is False and two["position"]["x"] is None
    assert snap["ignored"] == 1  # the ground station's heartbeat


def test_one_vehicle_heard_keeps_the_single_vehicle_dashboard():
    fleet, single = FleetDashboard(clock=None), Dashboard(1, clock=None)
    wire = Wire(sysid=1)
    for msg in flying_messages(10.0, 2, 0.1, 0.0):
        decoded = wire.send(msg)
        fleet.update(decoded, 0.0)
        single.update(decoded, 0.0)
    assert text(fleet, 1.0) == text(single, 1.0)
    for panel in ("Vehicle", "Link", "Attitude", "Position", "Mission", "ASMC"):
        assert panel in text(fleet, 1.0)
    assert fleet.snapshot(1.0) == single.snapshot(1.0)


def test_a_vehicle_appears_with_its_first_autopilot_heartbeat():
    dash = FleetDashboard(clock=None)
    wire = Wire(sysid=3)
    dash.update(wire.send(m.MAVLink_attitude_message(0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0)), 0.0)
    camera = Wire(sysid=3, compid=100)
    dash.update(camera.send(heartbeat(autopilot=m.MAV_AUTOPILOT_INVALID)), 0.0)
    assert dash.sysids == [] and dash.ignored == 2
    assert "no vehicle heard yet" in text(dash, 0.0) and dash.snapshot(0.0)["vehicles"] == []
    dash.update(wire.send(heartbeat()), 0.1)
    assert dash.sysids == [3] and dash.snapshot(0.1)["mode"] == "MISSION"


def test_the_first_vehicle_known_before_its_next_heartbeat():
    dash = FleetDashboard(first=7, clock=None)
    assert dash.sysids == [7]
    assert "no heartbeat" in text(dash, 0.0)


def test_a_silent_vehicle_is_marked_stale_in_its_row(fleet):
    dash, one, _ = fleet
    feed(dash, one, [heartbeat()], 3.0)
    out = text(dash, 4.0, width=140)
    assert "STALE" in row_of(out, 2) and "4.0 s" in row_of(out, 2)
    assert "STALE" not in row_of(out, 1)
    assert [v["stale"] for v in dash.snapshot(4.0)["vehicles"]] == [False, True]


def test_loss_and_bad_data_per_link(fleet):
    dash, one, _ = fleet
    for i in range(9):
        msg = one.send(m.MAVLink_attitude_message(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), deliver=i % 3 != 0)
        if msg is not None:
            dash.update(msg, 0.2)
    assert "lost" not in row_of(text(dash, 0.3, 140), 1)
    assert dash.vehicles[1].lost == 3
    bad = m.MAVLink_bad_data(b"\x00\x01", "bad")
    dash.update(bad, 0.3)
    assert dash.link_errors == 1 and dash.snapshot(0.3)["errors"] == 1
    assert all(d.link_errors == 1 for d in dash.vehicles.values())


@pytest.mark.parametrize("width", [80, 60])
def test_narrow_consoles(fleet, width):
    dash, _, _ = fleet
    out = text(dash, 0.5, width=width)
    assert "2 vehicles" in out and "MISSION" in out and "HOLD" in out


class FakeVehicle:
    """What ``live.monitor`` needs of a Vehicle: its sysid and the next message of any system on the link."""

    def __init__(self, sysid, messages):
        self.sysid, self.messages = sysid, list(messages)

    def next_message(self, timeout):
        return self.messages.pop(0) if self.messages else None


def _monitor(sysid, messages, capsys):
    import io

    from rich.console import Console

    console = Console(file=io.StringIO(), record=True, width=140, force_terminal=False)
    args = argparse.Namespace(duration=0.3, json=True, sysid=sysid)
    assert live.monitor(args, FakeVehicle(1 if sysid is None else sysid, messages), console) == 0
    return json.loads(capsys.readouterr().out), console.export_text()


def test_monitor_shows_the_fleet_unless_sysid_is_given(capsys):
    one, two = Wire(sysid=1), Wire(sysid=2)
    msgs = [one.send(heartbeat()), two.send(heartbeat(Mode.HOLD, armed=False)), one.send(heartbeat())]
    snap, out = _monitor(None, msgs, capsys)
    assert [v["sysid"] for v in snap["vehicles"]] == [1, 2] and "2 vehicles on this link" in out
    one, two = Wire(sysid=1), Wire(sysid=2)
    msgs = [one.send(heartbeat()), two.send(heartbeat(Mode.HOLD, armed=False))]
    snap, out = _monitor(2, msgs, capsys)
    assert snap["sysid"] == 2 and snap["mode"] == "HOLD" and "Vehicle" in out and "vehicles on this link" not in out
