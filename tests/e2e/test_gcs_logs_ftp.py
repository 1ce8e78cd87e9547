"""The ground station's `log list|download|erase`, `ftp ls|get|put`, `param save|load` in QGC's .params format
and `plot` of the downloaded .ulg, against a live vehicle; bad parameter files get file:line errors."""

import json
import time
from pathlib import Path

import pytest

from tests.support.procs import autopilot_args, free_port, gcs, sim_args, udp_port


def _ok(*args: str) -> dict:
    r = gcs(*args, "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout)


def test_gcs_log_ftp_and_qgc_params(procs, tmp_path):
    zp, gp = free_port(), udp_port()
    storage = tmp_path / "vehicle"
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "600", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--storage", str(storage), "--mavlink", f"gcs=udpout:127.0.0.1:{gp}"))
    url = f"udpin:127.0.0.1:{gp}"
    for _ in range(20):  # until the estimator lets it arm
        if gcs("arm", "--url", url, "--timeout", "30").returncode == 0:
            break
        time.sleep(1.0)
    time.sleep(1.0)
    assert gcs("disarm", "--url", url).returncode == 0
    time.sleep(0.5)
    (on_disk,) = sorted((storage / "log").glob("*/*.ulg"))

    listed = _ok("log", "list", "--url", url)["logs"]
    assert [e["size"] for e in listed] == [on_disk.stat().st_size]
    got = _ok("log", "download", "--url", url, "-o", str(tmp_path))
    assert Path(got["file"]).read_bytes() == on_disk.read_bytes()
    assert got["kB_per_s"] > 0

    plot = gcs("plot", got["file"], "-o", str(tmp_path / "fig.png"))
    assert plot.returncode == 0, plot.stdout + plot.stderr
    assert (tmp_path / "fig.png").stat().st_size > 10_000

    day = on_disk.parent.name
    entries = _ok("ftp", "ls", f"/log/{day}", "--url", url)["entries"]
    assert entries == [{"name": on_disk.name, "is_dir": False, "size": on_disk.stat().st_size}]
    local = tmp_path / "ftp.ulg"
    assert _ok("ftp", "get", f"/log/{day}/{on_disk.name}", str(local), "--url", url)["bytes"] == local.stat().st_size
    assert local.read_bytes() == on_disk.read_bytes()
    note = tmp_path / "note.txt"
    note.write_bytes(bytes(range(256)) * 3)
    assert _ok("ftp", "put", str(note), "/data/", "--url", url)["remote"] == "/data/note.txt"
    assert (storage / "data" / "note.txt").read_bytes() == note.read_bytes()
    refused = gcs("ftp", "get", "/../secret", "--url", url)
    assert refused.returncode == 3 and "FILE_PROTECTED" in refused.stdout

    qgc = tmp_path / "vehicle.params"
    assert _ok("param", "save", str(qgc), "--url", url)["saved"] > 80
    rows = [line.split("\t") for line in qgc.read_text().splitlines() if not line.startswith("#")]
    assert all(len(r) == 5 and r[:2] == ["1", "1"] for r in rows)
    kinds = {r[2]: r[4] for r in rows}
    assert kinds["SDLOG_MODE"] == "6" and kinds["MPC_LAND_SPEED"] == "9"  # MAV_PARAM_TYPE_INT32, _REAL32
    changed = tmp_path / "changed.params"
    changed.write_text("# QGC\n1\t1\tMPC_LAND_SPEED\t0.9\t9\n1\t1\tSDLOG_MODE\t2\t6\n")
    assert _ok("param", "load", str(changed), "--url", url)["loaded"] == 2
    assert _ok("param", "get", "MPC_LAND_SPEED", "--url", url)["MPC_LAND_SPEED"] == pytest.approx(0.9)
    bad = tmp_path / "bad.params"
    bad.write_text("1\t1\tMPC_LAND_SPEED\t0.9\t9\n1\t1\tSDLOG_MODE\ttwo\t6\n")
    r = gcs("param", "load", str(bad), "--url", url)
    assert r.returncode == 2 and f"{bad}:2: not a number" in r.stdout.replace("\n", "")

    # SDLOG_MODE 2 (from boot until shutdown) has started a log at once: erase keeps the one being written
    assert _ok("log", "erase", "--url", url)["erased"]
    for _ in range(50):
        if not on_disk.exists():
            break
        time.sleep(0.1)
    (writing,) = sorted((storage / "log").glob("*/*.ulg"))
    assert writing != on_disk and len(_ok("log", "list", "--url", url)["logs"]) == 1
