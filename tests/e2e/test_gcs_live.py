"""End to end: ``python -m gcs fly|attitude|monitor|record|plot`` against the real stack (lockstep over Zenoh,
MAVLink over UDP), started by the ``sitl`` pytest plugin or by ``fly --sitl`` itself."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mavlink_dialect import mavutil
from autopilot.common.modes import Mode, px4_mode_name
from tests.support.procs import ROOT, gcs, project_processes

# in-process paper flight, s after the start (tests/unit/autopilot/control/test_paper_flight.py)
PAPER_ACCEPTED = (2.98, 8.76, 14.51)


def gcs_popen(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "gcs", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT
    )


@contextlib.contextmanager
def running(p: subprocess.Popen):
    """The process, killed and reaped on the way out if it is still running."""
    try:
        yield p
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def wait_mode(url: str, mode: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and mode_of(url)[0] != mode:
        time.sleep(0.2)
    assert mode_of(url)[0] == mode


def _wait_heartbeat_mode(conn, mode: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=1.0)
        if hb is not None and hb.get_srcSystem() == 1 and px4_mode_name(hb.custom_mode) == mode:
            return
    raise AssertionError(f"no heartbeat showed {mode} within {timeout} s")


def mode_of(url: str) -> tuple[str, bool]:
    r = gcs("--url", url, "--json", "heartbeat")
    assert r.returncode == 0, r.stdout + r.stderr
    hb = json.loads(r.stdout)
    return hb["mode"], hb["armed"]


def test_fly_sitl_paper_writes_the_report(tmp_path):
    """The main job: simulator, autopilot and the CLI as separate processes, the paper's mission, the report."""
    out = tmp_path / "report"
    r = gcs("--json", "fly", "paper", "--sitl", "--speed", "4", "--report", str(out), timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    res = json.loads(r.stdout)
    assert res["ok"] and res["items"] == 3 and res["reason"] == "mission completed, landed and disarmed"
    after = [x["after_start_s"] for x in res["reached"]]
    assert [x["seq"] for x in res["reached"]] == [0, 1, 2]
    # same controller, same mission: the waypoints are accepted when the in-process paper flight accepts them
    # (the start lands at a wall-time-dependent step, and ATTITUDE's 20 ms resolution adds a little)
    for got, want in zip(after, PAPER_ACCEPTED):
        assert abs(got - want) < 0.3, (after, PAPER_ACCEPTED)
    for name in ("mission.json", "flight.tlog", "telemetry.png", "summary.json", "log.npz", "figure.png"):
        assert (out / name).stat().st_size > 0, name
    assert sorted(res["report"]) == sorted(
        ["mission.json", "flight.tlog", "telemetry.png", "summary.json", "log.npz", "figure.png"]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["all_waypoints_reached"] and summary["rotor_commands_valid"]
    assert summary["attitude_error_deg"]["rms"] < 1.0 and len(summary["ka_final"]) == 3
    x, y, z = summary["final_position"]  # landed over the last waypoint, (5, 5) ENU, after settling there
    assert abs(x - 5.0) < 0.2 and abs(y - 5.0) < 0.2 and abs(z) < 0.05
    # pymavlink's mavlogdump reads the recording: the vehicle's messages and the commands we sent
    dump = subprocess.run(
        [
            sys.executable,
            "-m",
            "pymavlink.tools.mavlogdump",
            "--types",
            "HEARTBEAT,COMMAND_LONG,MISSION_ITEM_REACHED",
            str(out / "flight.tlog"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert dump.returncode == 0, dump.stderr
    assert "MISSION_ITEM_REACHED" in dump.stdout and "COMMAND_LONG" in dump.stdout
    assert "MAV_AUTOPILOT_PX4" in dump.stdout or "autopilot : 12" in dump.stdout
    assert not [c for c in project_processes() if "--listen" in c and "tcp/127.0.0.1" in c and str(out) in c]


def test_fly_a_wpl_mission_that_ends_with_land():
    """QGC WPL 110 with home in row 0, TAKEOFF, two waypoints (one with a 2 s hold) and LAND: the LAND item is
    reached on touchdown, at the LAND point, and the vehicle disarms by itself."""
    r = gcs("--json", "fly", "box-land", "--sitl", "--speed", "4", timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    res = json.loads(r.stdout)
    assert res["ok"] and res["items"] == 4 and [x["seq"] for x in res["reached"]] == [0, 1, 2, 3]
    t = [x["vehicle_time_s"] for x in res["reached"]]
    assert t[3] - t[2] > 3.0 / 0.7  # 5 m across and 3 m down at MPC_LAND_SPEED (0.7 m/s): not at the start of it
    assert "mission finished: landed" in res["statustexts"] and "disarmed after landing" in res["statustexts"]


def test_fly_errors_are_clear(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("1, 2, 3, 0\n1, 2\n")
    r = gcs("fly", str(bad), "--sitl")
    assert r.returncode == 2 and f"{bad}:2" in r.stdout
    r = gcs("--url", "udpin:127.0.0.1:9", "--timeout", "1", "--json", "fly", "paper")
    assert r.returncode == 1 and "no heartbeat" in r.stderr
    assert json.loads(r.stdout) == {
        "sysid": None,
        "url": "udpin:127.0.0.1:9",
        "exit_code": 1,
        "ok": False,
        "reason": json.loads(r.stdout)["reason"],
    }
    r = gcs("--url", "bogus", "--timeout", "1", "heartbeat")
    assert r.returncode == 1 and "cannot open bogus" in r.stdout
    blocker = tmp_path / "file"
    blocker.write_text("")
    r = gcs("fly", "paper", "--report", str(blocker / "sub"))
    assert r.returncode == 2 and "cannot write the report" in r.stdout


@pytest.mark.sitl(speed=4)
def test_fly_twice_on_one_link(sitl):
    """The vehicle keeps reporting the first mission COMPLETE until the second one runs: that must not end the
    second flight early (it would leave the vehicle flying unattended)."""
    from gcs import flight, missionfile
    from gcs.link import connect

    v = connect(sitl.vehicles[0].gcs_url, timeout=20)
    try:
        items = missionfile.load("paper", v.home())
        for _ in range(2):
            res = flight.fly(v, items)
            assert res.ok, res.reason
            assert sorted(res.reached) == [0, 1, 2]
            # this mission's own waypoints, reached after it started and before the flight ended (the landing's
            # length depends on when the CLI saw the vehicle settle, which a loaded machine shifts)
            assert res.start_time_s < res.reached[0] < res.reached[1] < res.reached[2] < res.end_time_s
            time.sleep(2.0)  # let stale MISSION_CURRENT COMPLETE messages pile up in the socket
    finally:
        v.conn.close()


@pytest.mark.sitl(speed=3)
def test_attitude_step_then_hold(sitl):
    url = sitl.vehicles[0].gcs_url
    assert gcs("--url", url, "arm").returncode == 0
    assert gcs("--url", url, "takeoff", "3").returncode == 0
    time.sleep(3.0)
    r = gcs(
        "--url",
        url,
        "--json",
        "attitude",
        "--profile",
        "step",
        "--axis",
        "roll",
        "--amplitude",
        "5",
        "--period",
        "2",
        "--duration",
        "4",
    )
    assert r.returncode == 0, r.stdout + r.stderr[-2000:]
    res = json.loads(r.stdout)
    assert res["ok"] and res["flown_s"] >= 4.0
    assert mode_of(url) == ("HOLD", True)
    # a disarmed vehicle is not armed behind the user's back
    assert gcs("--url", url, "land").returncode == 0
    r = gcs("--url", url, "attitude", "--roll", "100")
    assert r.returncode == 2 and "80" in r.stdout


@pytest.mark.sitl(speed=3)
def test_attitude_ctrl_c_leaves_hold_and_a_mode_change_fails_a_mission(sitl, tmp_path):
    v = sitl.vehicles[0]
    assert gcs("--url", v.gcs_url, "arm").returncode == 0
    assert gcs("--url", v.gcs_url, "takeoff", "2").returncode == 0
    time.sleep(2.0)
    with running(
        gcs_popen("--url", v.gcs_url, "attitude", "--profile", "sine", "--axis", "pitch", "--amplitude", "3")
    ) as p:
        wait_mode(v.api_url, "OFFBOARD")
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    assert p.returncode == 0, out + err[-2000:]
    assert "HOLD" in out
    assert mode_of(v.api_url) == ("HOLD", True)
    # a mission the vehicle abandons (another ground station switches it to HOLD) is a failed flight: exit 4
    api = mavutil.mavlink_connection(v.api_url, source_system=254, source_component=190)
    try:
        with running(gcs_popen("--url", v.gcs_url, "--json", "fly", "paper")) as fly:
            # The whole mission takes 5 s of wall time at 3x: switch within milliseconds of MISSION showing up on
            # a connection already open, not through two more CLI start-ups (that raced the mission's end).
            _wait_heartbeat_mode(api, "MISSION")
            hold_main, hold_sub = Mode.HOLD.value
            api.mav.command_long_send(
                1, 1, m.MAV_CMD_DO_SET_MODE, 0, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, hold_main, hold_sub, 0, 0, 0, 0
            )
            ack = api.recv_match(type="COMMAND_ACK", blocking=True, timeout=10)
            assert ack is not None and ack.result == m.MAV_RESULT_ACCEPTED
            out, err = fly.communicate(timeout=60)
    finally:
        api.close()
    assert fly.returncode == 4, out + err[-2000:]
    assert "switched to HOLD" in json.loads(out)["reason"]


@pytest.mark.sitl(speed=3)
def test_monitor_record_and_plot(sitl, tmp_path):
    pytest.importorskip("matplotlib")
    url = sitl.vehicles[0].gcs_url
    r = gcs("--url", url, "mission", "upload", "paper")
    assert r.returncode == 0
    assert gcs("--url", url, "arm").returncode == 0
    assert gcs("--url", url, "mode", "mission").returncode == 0
    r = gcs("--url", url, "--json", "monitor", "--duration", "3")
    assert r.returncode == 0, r.stderr[-2000:]
    snap = json.loads(r.stdout.strip().splitlines()[-1])
    assert snap["mode"] == "MISSION" and snap["armed"] is True
    assert snap["mission"]["total"] == 3 and snap["link"]["rates"]["ATTITUDE"] > 1
    assert snap["asmc"]["ka"] and all(k >= 0.1 for k in snap["asmc"]["ka"])
    for panel in ("Vehicle", "Link", "Attitude", "Position", "Mission", "ASMC", "MISSION", "ARMED"):
        assert panel in r.stderr, panel  # the dashboard goes to the console (stderr under --json)
    tlog = tmp_path / "flight.tlog"
    r = gcs("--url", url, "--json", "record", str(tlog), "--duration", "4")
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["messages"] > 50
    # the recording holds what we sent too: the 1 Hz GCS heartbeat that keeps PX4's GCS-loss failsafe quiet
    from pymavlink import mavutil

    log = mavutil.mavlogfile(str(tlog))
    ours = 0
    while (msg := log.recv_match(type="HEARTBEAT")) is not None:
        ours += msg.get_srcSystem() == 255
    assert ours >= 3
    r = gcs("--json", "plot", str(tlog), "-o", str(tmp_path / "t.png"))
    assert r.returncode == 0, r.stdout + r.stderr[-2000:]
    res = json.loads(r.stdout)
    assert res["panels"] == ["Trajectory", "Altitude", "Torque command", "Adaptive gains", "Roll / pitch", "Yaw"]
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = tmp_path / "broken.tlog"
    bad.write_bytes(os.urandom(300))
    r = gcs("plot", str(bad))
    assert r.returncode == 2 and "broken.tlog" in r.stdout
