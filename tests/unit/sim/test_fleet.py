"""sim/fleet.py without processes: options → SitlStack (PX4 SITL's ports by default), the connection strings, and the
live status table fed real encoded MAVLink messages."""

import io

import pytest
from rich.console import Console

from autopilot.common.modes import Mode
from sim import fleet
from sim.stack import SitlStack, VehicleEndpoints

m = fleet.m


def stack(*argv: str) -> SitlStack:
    return fleet.stack_from_args(fleet.build_parser().parse_args(list(argv)))


def test_px4_sitl_ports_unless_told_otherwise():
    s = stack("--vehicles", "3")
    assert (s.gcs_port, s.api_port, s.zenoh_port) == (14550, 14540, 7447)
    assert s.shared_gcs_port and s.monitor and s.duration is None and s.speed == 1.0 and not s.realtime
    s = stack("--free-ports")
    assert (s.gcs_port, s.api_port, s.zenoh_port) == (None, None, None)
    s = stack("--free-ports", "--gcs-port", "24550")
    assert (s.gcs_port, s.api_port, s.zenoh_port) == (24550, None, None)
    s = stack("--router", "tcp/127.0.0.1:7447", "--realtime", "--speed", "2", "--first-id", "11")
    assert s.zenoh_router == "tcp/127.0.0.1:7447" and s.zenoh_port is None and s.realtime and s.first_id == 11


@pytest.mark.parametrize(
    "argv, text",
    [
        (["--vehicles", "0"], "--vehicles"),
        (["--vehicles", "10", "--first-id", "240"], "--first-id"),
        (["--speed", "0"], "--speed"),
        (["--api-port", "65535", "--vehicles", "2"], "api_port 65535"),
        (["--zenoh-config", "x.json5"], "--router"),
    ],
)
def test_options_that_cannot_work(argv, text):
    with pytest.raises(ValueError, match=text):
        stack(*argv)


def test_connection_strings():
    ep = VehicleEndpoints(2, 14550, 14541, "tcp/127.0.0.1:7448")
    c = fleet.connections(ep, fleet=True)
    assert c["pymavlink"] == "udpin:127.0.0.1:14550" and c["pymavlink_api"] == "udpin:127.0.0.1:14541"
    assert c["mavsdk"] == "udpin://127.0.0.1:14541" and c["qgc"].startswith("UDP 14550 (QGC's default")
    assert c["mavproxy"] == "mavproxy.py --master=udpin:127.0.0.1:14550 --target-system 2"
    assert c["gcs_cli"] == "python -m gcs --url udpin:127.0.0.1:14550 --sysid 2"
    alone = fleet.connections(VehicleEndpoints(1, 30000, 30001, "tcp/127.0.0.1:30002"), fleet=False)
    assert "--target-system" not in alone["mavproxy"] and "Comm Link" in alone["qgc"]


class Wire:
    def __init__(self, sysid):
        self.tx, self.rx, self.out = m.MAVLink(self, srcSystem=sysid, srcComponent=1), m.MAVLink(None), bytearray()

    def write(self, data):
        self.out += data

    def send(self, msg):
        self.tx.send(msg)
        data, self.out = bytes(self.out), bytearray()
        return self.rx.parse_buffer(data)[0]


def heartbeat(mode, armed):
    base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (m.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, base, mode.custom_mode, 4, 3)


def test_live_status_table():
    status = fleet.FleetStatus([1, 2])
    one, two, stranger = Wire(1), Wire(2), Wire(9)
    health = m.MAV_SYS_STATUS_PREARM_CHECK
    for t in range(5):  # 5 s of vehicle 1 at 2x in lockstep
        status.update(one.send(m.MAVLink_global_position_int_message(2000 * t, 0, 0, 0, 3000, 0, 0, 0, 0)), t / 2)
    for msg in (
        heartbeat(Mode.MISSION, True),
        m.MAVLink_sys_status_message(0, health, health, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0),
        m.MAVLink_local_position_ned_message(0, 1.0, -2.0, -3.0, 0, 0, 0),
        m.MAVLink_mission_current_message(1, 3, m.MISSION_STATE_ACTIVE, 0),
    ):
        status.update(one.send(msg), 2.0)
    status.update(two.send(heartbeat(Mode.HOLD, False)), 0.0)
    status.update(stranger.send(heartbeat(Mode.HOLD, True)), 0.0)  # not one of ours
    assert sorted(status.vehicles) == [1, 2]
    console = Console(file=io.StringIO(), width=140, record=True)
    console.print(status.render(4.0))
    out = console.export_text()
    row1 = next(line for line in out.splitlines() if "MISSION" in line)
    row2 = next(line for line in out.splitlines() if "HOLD" in line)
    assert "ARMED" in row1 and "yes" in row1 and "3.0" in row1 and "1.0, -2.0" in row1 and "2/3" in row1
    assert "8 s" in row1 and "4.00×" in row1 and "2.0 s ago" in row1
    assert "disarmed" in row2 and "4.0 s ago" in row2  # stale: more than 3 s
