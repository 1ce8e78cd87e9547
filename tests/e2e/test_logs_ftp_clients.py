"""Log download and MAVLink FTP through pymavlink's mavftp and the real MAVProxy (`log list/download`, `ftp
list/get/put`, `param ftp`, `param ftpload`), after an arm-disarm that leaves one complete ULog."""

import logging
import time
from pathlib import Path

import pytest

from autopilot.common import param_pack
from autopilot.common.fields import param_from_wire
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mavlink_dialect import mavftp
from tests.support.mavlink import _name, _start
from tests.support.mavproxy import MAVPROXY, MavProxy
from tests.support.procs import udp_port

pytestmark = pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed (test extra)")


def _one_log(storage: Path) -> Path:
    (path,) = sorted((storage / "log").glob("*/*.ulg"))
    return path


def _param_values(c) -> dict[str, float]:
    c.conn.mav.param_request_list_send(1, 1)
    out: dict[str, float] = {}
    total = None
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (total is None or len(out) < total):
        v = c.recv(["PARAM_VALUE"], timeout=5)
        total = v.param_count
        out[_name(v)] = param_from_wire(v.param_type, v.param_value)  # INT32 travels byte-wise
    return out


def _disarm(c) -> None:
    """Disarm, judged by the HEARTBEAT (a COMMAND_ACK answering a disarm soon after arming is sometimes not seen on
    this link; the vehicle has disarmed all the same)."""
    for _ in range(5):
        c.conn.mav.command_long_send(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
        try:
            c.recv(["HEARTBEAT"], timeout=2.0, cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
            time.sleep(0.3)  # the logger closes the file at the next control step
            return
        except AssertionError:
            continue
    raise AssertionError("the vehicle never disarmed")


def test_pymavlink_mavftp_and_mavproxy_log_and_ftp(procs, tmp_path):
    storage = tmp_path / "vehicle"
    gp = udp_port()
    c = _start(procs, "--storage", str(storage), "--mavlink", f"gcs=udpout:127.0.0.1:{gp}")
    try:
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        time.sleep(1.0)
        _disarm(c)
        log_file = _one_log(storage)
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == m.MAV_RESULT_ACCEPTED
        assert c.recv(["AUTOPILOT_VERSION"]).capabilities & m.MAV_PROTOCOL_CAPABILITY_FTP  # QGC's cue for param.pck
        day = log_file.parent.name

        # --- pymavlink's mavftp -------------------------------------------------------------------------
        logging.getLogger().setLevel(logging.WARNING)
        ftp = mavftp.MAVFTP(c.conn, 1, 1)
        ret = ftp.cmd_list([f"/log/{day}"])
        assert ret.error_code == mavftp.FtpError.Success
        assert [(e.name, e.is_dir, e.size_b) for e in ftp.list_result] == [
            (log_file.name, False, log_file.stat().st_size)
        ]
        local = tmp_path / "mavftp.ulg"
        ftp.cmd_get([f"/log/{day}/{log_file.name}", str(local)])
        assert ftp.process_ftp_reply("OpenFileRO", timeout=30).error_code == mavftp.FtpError.Success
        assert local.read_bytes() == log_file.read_bytes()
        up = tmp_path / "up.bin"
        up.write_bytes(bytes(range(256)) * 11)
        ftp.cmd_put([str(up), "/data/up.bin"])
        assert ftp.process_ftp_reply("CreateFile", timeout=30).error_code == mavftp.FtpError.Success
        assert (storage / "data" / "up.bin").read_bytes() == up.read_bytes()
        for escape in ("/..", "/data/../../"):
            assert ftp.cmd_list([escape]).error_code != mavftp.FtpError.Success
        assert ftp.read("/../../etc/hostname", 100) is None
        pck = tmp_path / "param.pck"
        ftp.cmd_get(["@PARAM/param.pck", str(pck)])
        assert ftp.process_ftp_reply("OpenFileRO", timeout=30).error_code == mavftp.FtpError.Success
        packed = param_pack.decode(pck.read_bytes())
        values = _param_values(c)
        assert len(packed) == len(values)
        for p in packed:
            assert p.value == pytest.approx(values[p.name], rel=1e-6, abs=1e-9)
        c.close()
        c = None

        # --- MAVProxy -----------------------------------------------------------------------------------
        mp = MavProxy(gp, tmp_path)
        try:
            mp.wait_for("online system 1", 30)
            mp.send("module load ftp")
            mp.send("log list")
            mp.wait_for("numLogs 1", 30)
            mp.send("log download 0 mavproxy.ulg")
            mp.wait_for("Finished downloading mavproxy.ulg", 60)
            assert (tmp_path / "mavproxy.ulg").read_bytes() == log_file.read_bytes()
            mark = len(mp.lines)
            mp.send(f"ftp list /log/{day}")
            mp.wait_for(log_file.name, 30, since=mark)
            mp.send(f"ftp get /log/{day}/{log_file.name} ftp.ulg")
            mp.wait_for("Wrote ", 60, since=mark)
            assert (tmp_path / "ftp.ulg").read_bytes() == log_file.read_bytes()
            (tmp_path / "note.txt").write_text("hello vehicle\n")
            mp.send("ftp put note.txt /data/note.txt")
            mp.wait_for("Sent file of length", 30, since=mark)
            assert (storage / "data" / "note.txt").read_text() == "hello vehicle\n"
            mp.send("param ftp")
            line = mp.wait_for("parameters (ftp)", 60, since=mark)
            assert f"Received {len(values)} parameters" in line
            (tmp_path / "changes.parm").write_text("MPC_LAND_SPEED 0.85\nSDLOG_MODE 2\n")
            mp.send("param ftpload changes.parm")
            mp.wait_for("Parameter upload done", 30, since=mark)
            mp.send("param fetch MPC_LAND_SPEED")
            mp.send("param fetch SDLOG_MODE")
            mp.send("param show MPC_LAND_SPEED")
            mp.wait_for("MPC_LAND_SPEED   0.85", 30, since=mark)
            mp.send("param show SDLOG_MODE")
            mp.wait_for("SDLOG_MODE       2", 30, since=mark)
        finally:
            mp.close()
    finally:
        if c is not None:
            c.close()
