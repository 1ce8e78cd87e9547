"""After a MAVSDK flight (take-off, hold, land): the ULog through MAVSDK's log_files, byte-identical and complete
by pyulog; MAVLink FTP through MAVSDK's ftp (list, get, put, param.pck, escapes refused)."""

import asyncio
import struct
import time
from pathlib import Path

import numpy as np
import pytest

mavsdk = pytest.importorskip("mavsdk")
pyulog = pytest.importorskip("pyulog")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.ftp.ftp import FtpAsync, FtpError  # noqa: E402
from mavsdk.asyncio.plugins.log_files.log_files import LogFilesAsync, LogFilesError  # noqa: E402
from mavsdk.asyncio.plugins.param.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.ftp import FilesystemEntry  # noqa: E402

from autopilot.common import param_pack  # noqa: E402
from tests.support.aio import first  # noqa: E402
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port  # noqa: E402
from tests.support.ulog_topics import FLIGHT_TOPICS  # noqa: E402


def _bits(value: float, integer: bool) -> int:
    return struct.unpack("<I", struct.pack("<i", int(value)) if integer else struct.pack("<f", value))[0]


async def _session(port: int, storage: Path, out: Path) -> dict:
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        logs, ftp, param = LogFilesAsync(system), FtpAsync(system), ParamAsync(system)
        await first(telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_armable, 30)
        await action.set_takeoff_altitude(2.5)
        await action.arm()
        await action.takeoff()
        await first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.2, 40)
        await asyncio.sleep(3.0)  # hold (wall s, ×3 simulated)
        await action.land()
        await first(telemetry.subscribe_armed(), lambda armed: not armed, 60)

        # --- log download ---------------------------------------------------------------------------------
        entries = await logs.get_entries()
        on_disk = sorted((storage / "log").glob("*/*.ulg"))
        assert len(entries) == len(on_disk) == 1
        assert entries[0].size_bytes == on_disk[0].stat().st_size
        target = out / "flight.ulg"
        t0 = time.perf_counter()
        async for _ in logs.download_log_file(entries[0], str(target)):
            pass
        seconds = time.perf_counter() - t0
        assert target.read_bytes() == on_disk[0].read_bytes()
        result = {"log": target, "on_disk": on_disk[0], "kB/s": target.stat().st_size / 1e3 / seconds}

        # --- FTP ------------------------------------------------------------------------------------------
        listing = await ftp.list_directory("/")
        dirs = {e.name for e in listing.entries if e.entry_type == FilesystemEntry.EntryType.DIRECTORY}
        assert {"log", "data"} <= dirs
        day = on_disk[0].parent.name
        listing = await ftp.list_directory(f"/log/{day}")
        assert [(e.name, e.entry_type, e.size_bytes) for e in listing.entries] == [
            (on_disk[0].name, FilesystemEntry.EntryType.FILE, on_disk[0].stat().st_size)
        ]
        for burst in (False, True):
            (out / on_disk[0].name).unlink(missing_ok=True)
            async for _ in ftp.download(f"/log/{day}/{on_disk[0].name}", str(out), burst):
                pass
            assert (out / on_disk[0].name).read_bytes() == on_disk[0].read_bytes()
        local = out / "notes.txt"
        local.write_bytes(bytes(range(256)) * 20)
        async for _ in ftp.upload(str(local), "/data"):
            pass
        assert (storage / "data" / "notes.txt").read_bytes() == local.read_bytes()
        assert await ftp.are_files_identical(str(local), "/data/notes.txt")
        await ftp.rename("/data/notes.txt", "/data/renamed.txt")
        await ftp.remove_file("/data/renamed.txt")
        assert not (storage / "data" / "renamed.txt").exists()
        for escape in ("/../", "../..", "/log/../../"):
            with pytest.raises(FtpError):
                await ftp.list_directory(escape)
        (storage.parent / "secret.txt").write_text("outside the root")
        with pytest.raises(FtpError):
            async for _ in ftp.download("/../secret.txt", str(out), False):
                pass
        leaked = out / "secret.txt"  # MAVSDK may leave an empty local file behind
        assert not leaked.exists() or leaked.read_bytes() == b""

        # --- param.pck against PARAM_VALUE ----------------------------------------------------------------
        all_params = await param.get_all_params()
        async for _ in ftp.download("@PARAM/param.pck?withdefaults=1", str(out), True):  # burst, as PX4's tester
            pass
        data = (out / "param.pck?withdefaults=1").read_bytes()
        magic, num, total = struct.unpack_from("<HHH", data)
        packed = {p.name: p for p in param_pack.decode(data)}
        expected = {p.name: (param_pack.INT32, _bits(p.value, True)) for p in all_params.int_params}
        expected.update({p.name: (param_pack.FLOAT, _bits(p.value, False)) for p in all_params.float_params})
        assert magic == param_pack.MAGIC_DEFAULTS and num == total == len(expected) == len(packed)
        got = {n: (p.type, _bits(p.value, p.type == param_pack.INT32)) for n, p in packed.items()}
        assert got == expected
        # upload: a param.pck to @PARAM sets what it holds
        before = await param.get_param_float("MPC_LAND_SPEED")
        upload = out / "param.pck"
        upload.write_bytes(param_pack.encode([param_pack.Packed("MPC_LAND_SPEED", param_pack.FLOAT, before + 0.25)]))
        async for _ in ftp.upload(str(upload), "@PARAM"):
            pass
        assert abs(await param.get_param_float("MPC_LAND_SPEED") - (before + 0.25)) < 1e-6

        # --- erase ------------------------------------------------------------------------------------------
        await logs.erase_all_log_files()  # LOG_ERASE has no answer: look until the vehicle has done it
        for _ in range(50):
            if not list((storage / "log").glob("*/*.ulg")):
                break
            await asyncio.sleep(0.1)
        assert not list((storage / "log").glob("*/*.ulg"))
        with pytest.raises(LogFilesError, match="NO_LOGFILES"):  # one LOG_ENTRY with num_logs 0, as PX4
            await logs.get_entries()
        return result


def test_mavsdk_flight_log_download_and_ftp(procs, tmp_path):
    zp, up = free_port(), udp_port()
    storage = tmp_path / "vehicle"
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "600", "--no-figure"))
    procs.start(
        "autopilot",
        autopilot_args(zp, "--profile", "px4", "--storage", str(storage), "--mavlink", f"api=udpout:127.0.0.1:{up}"),
    )
    out = tmp_path / "downloads"
    out.mkdir()
    r = asyncio.run(asyncio.wait_for(_session(up, storage, out), 240))
    print(f"log download through MAVSDK: {r['kB/s']:.0f} kB/s")
    u = pyulog.ULog(str(r["log"]))
    assert {d.name for d in u.data_list} >= FLIGHT_TOPICS
    att = u.get_dataset("vehicle_attitude").data["timestamp"]
    assert np.max(np.diff(att)) <= 100_000  # ≥ 10 Hz across the flight (20 Hz: PX4's 50 ms)
    status = u.get_dataset("vehicle_status").data
    assert set(status["arming_state"]) == {2}
    lpos = u.get_dataset("vehicle_local_position").data
    assert float(np.min(lpos["z"])) < -2.2  # the take-off altitude
    assert len(u.initial_parameters) > 80 and u.initial_parameters["SDLOG_MODE"] == 0
    texts = [m.message for m in u.logged_messages]
    assert texts[0] == "logging started" and "landed" in texts  # the status texts, as PX4 logs them
