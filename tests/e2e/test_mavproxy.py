"""The real MAVProxy 1.8.75, driven on stdin: parameter download, `wp load` of a QGC WPL 110 file, PX4 mode
change with `long DO_SET_MODE 1 4 4`, arm, fly the mission, land; its `fence` and `rally` modules (load, list,
clear)."""

import time
from pathlib import Path

import pytest

from tests.support.geo import HOME
from tests.support.geo import near_home as _ll
from tests.support.mavproxy import MAVPROXY, MavProxy
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

# Row 0 of a mission file is the ArduPilot-style home row (MAVProxy uploads it too; a PX4-style vehicle flies it as
# a waypoint, so it is written at home's position and AMSL altitude + 2 m).
HOME_ROW = (0, 1, 0, 16, HOME[0], HOME[1], HOME[2] + 2.0)


def _write_wpl(path: Path, rows: list[tuple]) -> None:
    """A QGC WPL 110 mission file of (seq, current, frame, command, lat, lon, alt) rows."""
    lines = ["QGC WPL 110"]
    for seq, cur, frame, cmd, lat, lon, alt in rows:
        lines.append(f"{seq}\t{cur}\t{frame}\t{cmd}\t0\t0.5\t0\t0\t{lat:.8f}\t{lon:.8f}\t{alt:.3f}\t1")
    path.write_text("\n".join(lines) + "\n")


def _wpl(path: Path) -> None:
    rows = [HOME_ROW]
    for i, (n, e, alt) in enumerate(((4.0, 0.0, 2.0), (4.0, 4.0, 2.5)), 1):
        lat, lon = _ll(n, e)
        rows.append((i, 0, 3, 16, lat, lon, alt))
    _write_wpl(path, rows)


needs_mavproxy = pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed (test extra)")


@pytest.fixture
def mavproxy(procs, tmp_path):
    """A simulator and autopilot (lockstep at 3×, the px4 profile) with MAVProxy on the GCS link, once online."""
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "900", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"udpout:127.0.0.1:{up}"))
    mp = MavProxy(up, tmp_path)
    try:
        mp.wait_for("online system 1", 30)
        yield mp
    finally:
        mp.close()


def _parameter_count() -> int:
    from autopilot.flight_controller import FlightController, FlightControllerConfig
    from autopilot.params import ParamStore

    return len(ParamStore(FlightController(FlightControllerConfig())))


@needs_mavproxy
def test_mavproxy_params_wp_load_mission_and_land(mavproxy, tmp_path):
    mp = mavproxy
    _wpl(tmp_path / "mission.txt")
    # the whole parameter table (after MAVProxy's FTP attempt times out)
    mp.wait_for(f"Received {_parameter_count()} parameters", 40)
    mp.send("param show ASMC_K0_R")
    assert "0.1" in mp.wait_for("ASMC_K0_R", 10)
    mp.send(f"wp load {tmp_path / 'mission.txt'}")
    mp.wait_for("mission of 3 items accepted", 20)
    mp.arm()
    mp.send("long DO_SET_MODE 1 4 4")
    mp.wait_for("MISSION", 10)
    mp.wait_for("waypoint 2", 60)  # MISSION_CURRENT as MAVProxy shows it
    mp.wait_for("mission finished", 60)
    mp.send("long DO_SET_MODE 1 4 6")
    mp.wait_for("disarmed after landing", 60)


def _wpl_with_landing(path: Path) -> None:
    """Home row, a near and a far waypoint, then the landing sequence: DO_LAND_START, a waypoint, LAND."""
    rows = [HOME_ROW]
    for i, (cmd, n, e, alt) in enumerate(
        ((16, 4.0, 0.0, 2.0), (16, 40.0, 0.0, 2.0), (189, 0.0, 0.0, 0.0), (16, 4.0, 4.0, 2.5), (21, 4.0, 4.0, 0.0)), 1
    ):
        lat, lon = _ll(n, e) if cmd != 189 else (0.0, 0.0)
        rows.append((i, 0, 3 if cmd != 189 else 2, cmd, lat, lon, alt))
    _write_wpl(path, rows)


@needs_mavproxy
def test_mavproxy_land_jumps_to_the_missions_landing_sequence(mavproxy, tmp_path):
    mp = mavproxy
    _wpl_with_landing(tmp_path / "mission.txt")
    mp.send(f"wp load {tmp_path / 'mission.txt'}")
    mp.wait_for("mission of 6 items accepted", 40)
    mp.arm()
    mp.send("long DO_SET_MODE 1 4 4")
    mp.wait_for("waypoint 2", 60)  # on the way to the far waypoint
    mp.send("land")  # MAV_CMD_DO_LAND_START
    mp.wait_for("DO_LAND_START: ACCEPTED", 10)
    mp.wait_for("waypoint 4", 20)  # to the marker (3), passed at once, then the item after it
    mp.wait_for("mission finished: landed", 60)
    mp.wait_for("disarmed after landing", 30)


def _fence_and_rally_files(fence: Path, rally: Path) -> None:
    """QGC WPL 110 files as MAVProxy's `fence save` / `rally save` write them: a 4-vertex inclusion polygon and
    an exclusion circle; two rally points."""
    rows = []
    for seq, (n, e) in enumerate(((30, 30), (30, -30), (-30, -30), (-30, 30))):
        rows.append((seq, 3, 5001, 4.0, *_ll(n, e), 0.0))
    rows.append((4, 3, 5004, 6.0, *_ll(-15, 0), 0.0))
    lines = ["QGC WPL 110"] + [
        f"{s}\t0\t{f}\t{c}\t{p1}\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t{z}\t1" for s, f, c, p1, lat, lon, z in rows
    ]
    fence.write_text("\n".join(lines) + "\n")
    points = [(0, *_ll(10, 5), 15.0), (1, *_ll(-10, 0), 12.0)]
    lines = ["QGC WPL 110"] + [
        f"{s}\t0\t3\t5100\t0\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t{z}\t1" for s, lat, lon, z in points
    ]
    rally.write_text("\n".join(lines) + "\n")


@needs_mavproxy
def test_mavproxy_fence_and_rally_modules(mavproxy, tmp_path):
    mp = mavproxy
    _fence_and_rally_files(tmp_path / "fence.txt", tmp_path / "rally.txt")
    mp.send(f"fence load {tmp_path / 'fence.txt'}")
    mp.wait_for("fence of 5 items accepted", 30)
    mp.send("fence list")
    lat, _ = _ll(30, 30)
    mp.wait_for(f"5001 3 {lat:.5f}", 20)  # the first vertex, as MAVProxy prints the downloaded items
    mp.wait_for("5004 3", 20)
    mp.send(f"rally load {tmp_path / 'rally.txt'}")
    mp.wait_for("rally of 2 items accepted", 30)
    mp.send("rally list")
    mp.wait_for("5100 3", 20)
    mp.send("fence clear")
    time.sleep(1.0)
    mp.send("fence list")
    mp.wait_for("Requesting 0 fence items", 20)
