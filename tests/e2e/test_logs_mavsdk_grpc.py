"""MAVSDK-Python's gRPC API (mavsdk-grpc, its mavsdk_server): the ULog of an arm-disarm through log_files,
byte-identical, and @PARAM/param.pck through its ftp plugin."""

import asyncio

import pytest

mavsdk = pytest.importorskip("mavsdk_grpc")
pyulog = pytest.importorskip("pyulog")
from mavsdk_grpc import System  # noqa: E402

from autopilot.common import param_pack  # noqa: E402
from tests.support.aio import first  # noqa: E402
from tests.support.mavsdk_grpc import close_grpc_channels  # noqa: E402
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port  # noqa: E402


def test_grpc_log_files_download_and_param_pck(procs, tmp_path):
    zp, up = free_port(), udp_port()
    storage = tmp_path / "vehicle"
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "600", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--storage", str(storage), "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    grpc_port = procs.mavsdk_server(f"udpin://127.0.0.1:{up}").wait_grpc_port(60)
    out = tmp_path / "downloads"
    out.mkdir()

    async def body() -> None:
        drone = System(mavsdk_server_address="127.0.0.1", port=grpc_port)
        await drone.connect()
        try:
            await first(drone.telemetry.health(), lambda h: h.is_global_position_ok and h.is_armable, 30)
            await drone.action.arm()
            await asyncio.sleep(1.0)
            await drone.action.disarm()
            await first(drone.telemetry.armed(), lambda armed: not armed, 10)
            await asyncio.sleep(0.3)
            entries = await drone.log_files.get_entries()
            (on_disk,) = sorted((storage / "log").glob("*/*.ulg"))
            assert [e.size_bytes for e in entries] == [on_disk.stat().st_size]
            async for _ in drone.log_files.download_log_file(entries[0], str(out / "grpc.ulg")):
                pass
            assert (out / "grpc.ulg").read_bytes() == on_disk.read_bytes()
            assert pyulog.ULog(str(out / "grpc.ulg")).get_dataset("vehicle_attitude").data["timestamp"].size > 10
            async for _ in drone.ftp.download("@PARAM/param.pck", str(out), False):
                pass
            rows = param_pack.decode((out / "param.pck").read_bytes())
            every = await drone.param.get_all_params()
            assert len(rows) == len(every.int_params) + len(every.float_params)
        finally:
            del drone
            await close_grpc_channels()

    asyncio.run(asyncio.wait_for(body(), 180))
