"""MAVSDK-Python 4.1.0 (its bundled C++ core) flying the vehicle end to end, unmodified."""

import asyncio
import math

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission import MissionPlan  # noqa: E402

from tests.support.aio import first as _first  # noqa: E402
from tests.support.geo import near_home as _ll  # noqa: E402
from tests.support.mavsdk_missions import waypoint as _item  # noqa: E402
from tests.support.procs import (  # noqa: E402
    autopilot_args,
    free_port,
    sim_args,
    udp_port,
)


async def _fly(port):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None
        telemetry, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        await _first(
            telemetry.subscribe_health(),
            lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
            30,
        )
        plan = MissionPlan([_item(0, 0, 2.0), _item(4, 0, 2.0), _item(4, 4, 2.5)])
        await mission.upload_mission(plan)
        down = await mission.download_mission()
        assert len(down.mission_items) == 3
        for a, b in zip(plan.mission_items, down.mission_items):
            assert abs(a.latitude_deg - b.latitude_deg) < 1e-7 and abs(a.longitude_deg - b.longitude_deg) < 1e-7
            assert abs(a.relative_altitude_m - b.relative_altitude_m) < 1e-3
        await action.arm()
        await mission.start_mission()
        await _first(mission.subscribe_mission_progress(), lambda p: p.current == p.total and p.total == 3, 60)
        assert await mission.is_mission_finished()
        await action.land()
        await _first(telemetry.subscribe_in_air(), lambda air: not air, 40)
        await _first(telemetry.subscribe_armed(), lambda armed: not armed, 20)  # auto-disarm after landing


def test_mavsdk_mission_plugin_flight(procs):
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "300", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    asyncio.run(asyncio.wait_for(_fly(up), 150))


class KaWatch:
    """Reads the ASMC's DEBUG_VECT "ASMC_KA" from the ground-station link with pymavlink, in a thread."""

    def __init__(self, port: int) -> None:
        import threading

        from tests.support.mavlink import Client

        self.client = Client(port)
        self.latest = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.client.conn.recv_match(type="DEBUG_VECT", blocking=True, timeout=0.2)
            if msg is not None and msg.name == "ASMC_KA":
                self.latest = (msg.x, msg.y, msg.z)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.client.close()


async def _raw_offboard_param(port, ka: KaWatch):
    from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionRawAsync
    from mavsdk.asyncio.plugins.offboard.offboard import OffboardAsync
    from mavsdk.asyncio.plugins.param.param import ParamAsync
    from mavsdk.plugins.mission_raw import MissionItem as RawItem
    from mavsdk.plugins.offboard import Attitude

    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        telemetry, action = TelemetryAsync(system), ActionAsync(system)
        raw, offboard, param = MissionRawAsync(system), OffboardAsync(system), ParamAsync(system)
        await _first(telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_armable, 30)
        # mission_raw passes frame 6 (GLOBAL_RELATIVE_ALT_INT) through; download returns it unchanged
        items = []
        for seq, (n, e) in enumerate(((0, 0), (3, 0), (3, 3))):
            lat, lon = _ll(n, e)
            items.append(
                RawItem(
                    seq,
                    6,
                    16,
                    int(seq == 0),
                    1,
                    0.0,
                    0.5,
                    0.0,
                    float("nan"),
                    round(lat * 1e7),
                    round(lon * 1e7),
                    2.0,
                    0,
                )
            )
        await raw.upload_mission(items)
        down = await raw.download_mission()
        assert len(down) == 3
        for a, b in zip(items, down):
            assert (b.frame, b.command, b.x, b.y) == (a.frame, a.command, a.x, a.y)
            assert abs(b.z - a.z) < 1e-6 and abs(b.param2 - a.param2) < 1e-6
            assert math.isnan(b.param4)
        await action.set_takeoff_altitude(3.0)
        await action.arm()
        await action.takeoff()
        await _first(telemetry.subscribe_in_air(), lambda air: air, 20)
        await _first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.7, 40)
        # a controller parameter set through MAVSDK, and its effect in the controller's telemetry: with Γ_roll
        # raised 4000-fold, Ka_roll leaves its 0.1 while Ka_pitch stays put
        before = ka.latest
        assert before is not None and before[0] < 0.12
        await param.set_param_float("ASMC_GAM_R", 40.0)
        assert abs(await param.get_param_float("ASMC_GAM_R") - 40.0) < 1e-6
        for _ in range(100):
            await asyncio.sleep(0.1)
            if ka.latest[0] > before[0] + 0.02:
                break
        assert ka.latest[0] > before[0] + 0.02 and abs(ka.latest[1] - before[1]) < 0.01
        # offboard attitude: the stream first, then start; the ASMC takes the vehicle to the commanded roll
        await offboard.set_attitude(Attitude(0.0, 0.0, 90.0, 0.53))
        await offboard.start()
        await offboard.set_attitude(Attitude(10.0, 0.0, 90.0, 0.53))
        await _first(telemetry.subscribe_attitude_euler(), lambda a: abs(a.roll_deg - 10.0) < 1.0, 20)
        await offboard.set_attitude(Attitude(0.0, 0.0, 90.0, 0.53))
        await asyncio.sleep(1.0)
        await offboard.stop()  # DO_SET_MODE hold
        await action.land()
        await _first(telemetry.subscribe_armed(), lambda armed: not armed, 60)


def test_mavsdk_mission_raw_params_and_offboard_attitude(procs):
    zp, up, gp = free_port(), udp_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "2", "--duration", "600", "--no-figure"))
    procs.start(
        "autopilot",
        autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}", "--mavlink", f"gcs=udpout:127.0.0.1:{gp}"),
    )
    ka = KaWatch(gp)
    try:
        asyncio.run(asyncio.wait_for(_raw_offboard_param(up, ka), 150))
    finally:
        ka.close()
