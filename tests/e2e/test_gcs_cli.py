"""``python -m gcs heartbeat`` against a real MAVLink peer (pymavlink sending PX4-style heartbeats)."""

import json
import threading

from autopilot.common.mavlink_dialect import mavutil
from tests.support.plans import qgc_plan
from tests.support.procs import gcs, udp_port


def _gcs(*args, timeout=30):
    return gcs(*args, timeout=timeout)


def test_help():
    r = _gcs("--help")
    assert r.returncode == 0 and "heartbeat" in r.stdout


def test_heartbeat_reports_the_vehicle():
    port = udp_port()
    stop = threading.Event()
    vehicle = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=7, source_component=1)

    def beat():
        m = mavutil.mavlink
        while not stop.wait(0.2):
            vehicle.mav.heartbeat_send(
                m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0, m.MAV_STATE_STANDBY
            )

    t = threading.Thread(target=beat, daemon=True)
    t.start()
    try:
        r = _gcs("--url", f"udpin:127.0.0.1:{port}", "--json", "--timeout", "10", "heartbeat")
    finally:
        stop.set()
        t.join()
        vehicle.close()
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert info["sysid"] == 7 and info["autopilot"] == "MAV_AUTOPILOT_PX4" and info["type"] == "MAV_TYPE_QUADROTOR"
    assert info["armed"] is False and info["system_status"] == "MAV_STATE_STANDBY"


def test_no_heartbeat_is_a_clear_error():
    port = udp_port()
    r = _gcs("--url", f"udpin:127.0.0.1:{port}", "--timeout", "1", "heartbeat")
    assert r.returncode == 1
    assert f"udpin:127.0.0.1:{port}" in r.stdout and "14550" in r.stdout


def test_mission_and_commands_against_the_real_stack(procs, tmp_path):
    from tests.support.procs import autopilot_args, free_port, sim_args

    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "300", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"udpout:127.0.0.1:{up}"))
    url = ["--url", f"udpin:127.0.0.1:{up}", "--timeout", "20", "--json"]
    r = _gcs(*url, "mission", "upload", "paper")
    assert r.returncode == 0, r.stdout + r.stderr
    assert json.loads(r.stdout)["uploaded"] == 3
    out = tmp_path / "down.plan"
    r = _gcs(*url, "mission", "download", str(out), "--format", "plan")
    assert r.returncode == 0 and json.loads(r.stdout)["downloaded"] == 3
    r = _gcs("--json", "mission", "show", str(out))
    assert [it["command"] for it in json.loads(r.stdout)] == [16, 16, 16]
    bad = tmp_path / "bad.txt"
    bad.write_text("1, 2, 3, 0\n1, 2\n")
    r = _gcs(*url, "mission", "upload", str(bad))
    assert r.returncode == 2 and ":2:" in r.stderr and "expected 4 values" in r.stderr
    r = _gcs(*url, "takeoff")
    assert r.returncode == 3 and "TEMPORARILY_REJECTED" in r.stderr  # not armed: the vehicle's refusal
    assert _gcs(*url, "arm").returncode == 0
    assert _gcs(*url, "mode", "mission").returncode == 0
    r = _gcs(*url, "heartbeat")
    assert json.loads(r.stdout)["mode"] == "MISSION" and json.loads(r.stdout)["armed"] is True
    assert _gcs(*url, "mission", "clear").returncode == 0
    assert _gcs(*url, "disarm", "--force").returncode == 0


def test_param_commands_against_the_real_stack(procs, tmp_path):
    from tests.support.procs import autopilot_args, free_port, sim_args

    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "2", "--duration", "300", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"udpout:127.0.0.1:{up}"))
    url = ["--url", f"udpin:127.0.0.1:{up}", "--timeout", "20", "--json"]
    r = _gcs(*url, "param", "list")
    assert r.returncode == 0, r.stderr
    params = json.loads(r.stdout)["params"]
    assert params["ASMC_C_R"] == 2.0 and params["ATT_CTRL"] == 0
    assert json.loads(_gcs(*url, "param", "set", "ASMC_C_R", "3.5").stdout)["ASMC_C_R"] == 3.5
    assert json.loads(_gcs(*url, "param", "set", "ATT_CTRL", "1").stdout)["ATT_CTRL"] == 1
    r = _gcs(*url, "param", "set", "ASMC_C_R", "1000")
    assert r.returncode == 3 and "out of range" in r.stderr
    f = tmp_path / "p.parm"
    assert _gcs(*url, "param", "save", str(f)).returncode == 0
    text = f.read_text().replace("ASMC_C_R         3.5", "ASMC_C_R 2.5")
    f.write_text(text)
    assert json.loads(_gcs(*url, "param", "load", str(f)).stdout)["loaded"] >= 30
    assert json.loads(_gcs(*url, "param", "get", "ASMC_C_R").stdout)["ASMC_C_R"] == 2.5
    bad = tmp_path / "bad.parm"
    bad.write_text("ASMC_C_R 1 2\n")
    r = _gcs(*url, "param", "load", str(bad))
    assert r.returncode == 2 and ":1:" in r.stderr


def test_mission_fence_and_rally_through_the_cli(procs, tmp_path):
    from tests.support.procs import autopilot_args, free_port, sim_args

    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "300", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"udpout:127.0.0.1:{up}"))
    url = ["--url", f"udpin:127.0.0.1:{up}", "--timeout", "20", "--json"]
    plan = qgc_plan(
        [[47.3985, 8.5450], [47.3985, 8.5462], [47.3970, 8.5462], [47.3970, 8.5450]],
        [[47.3979, 8.5457, 20], [47.3975, 8.5455, 15]],
    )
    f = tmp_path / "field.plan"
    f.write_text(json.dumps(plan))
    r = _gcs(*url, "mission", "upload", str(f))
    assert r.returncode == 0, r.stdout + r.stderr
    up_ = json.loads(r.stdout)
    assert (up_["uploaded"], up_["fence_uploaded"], up_["rally_uploaded"]) == (1, 5, 2)
    out = tmp_path / "down.plan"
    r = _gcs(*url, "mission", "download", str(out), "--format", "plan")
    got = json.loads(r.stdout)
    assert r.returncode == 0 and [it["command"] for it in got["fence"]] == [5001] * 4 + [5004]
    assert [it["z"] for it in got["rally"]] == [20.0, 15.0]
    doc = json.loads(out.read_text())
    assert doc["geoFence"]["polygons"][0]["polygon"][0] == [47.3985, 8.545] and doc["rallyPoints"]["points"][1][2] == 15
    # an areas file replaces only the rally points; then clear the fence alone
    areas = tmp_path / "rally.txt"
    areas.write_text("# one rally point\nrally 47.3980 8.5460 12\n")
    r = _gcs(*url, "mission", "upload", str(areas))
    assert r.returncode == 0 and json.loads(r.stdout)["rally_uploaded"] == 1 and "uploaded" not in json.loads(r.stdout)
    assert _gcs(*url, "mission", "clear", "--type", "fence").returncode == 0
    got = json.loads(_gcs(*url, "mission", "download").stdout)
    assert got["downloaded"] == 1 and got["fence"] == [] and [it["z"] for it in got["rally"]] == [12.0]
    bad = tmp_path / "bad.txt"
    bad.write_text("rally 47.3980 8.5460 12\ncircle inclusion 47.39 8.54 -3\n")
    r = _gcs(*url, "mission", "upload", str(bad))
    assert r.returncode == 2 and ":2:" in r.stderr and "radius -3 m" in r.stderr
