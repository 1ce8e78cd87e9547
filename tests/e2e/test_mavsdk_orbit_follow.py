"""MAVSDK-Python 4.1.0 (native core): Action.do_orbit and the FollowMe plugin against the real processes (lockstep,
3× speed), checked on the vehicle's own telemetry through MAVSDK."""

import asyncio
import math

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.follow_me.follow_me import FollowMeAsync  # noqa: E402
from mavsdk.asyncio.plugins.param.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.action import OrbitYawBehavior  # noqa: E402
from mavsdk.plugins.follow_me import Config, TargetLocation  # noqa: E402

from tests.support.aio import first as _first  # noqa: E402
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port  # noqa: E402

HOME = (47.397742, 8.545594, 488.0)
M_PER_DEG = 111194.9


def _ne(lat, lon):
    return (lat - HOME[0]) * M_PER_DEG, (lon - HOME[1]) * M_PER_DEG * math.cos(math.radians(HOME[0]))


async def _connect(sdk, port):
    await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = await sdk.first_autopilot(timeout_s=30.0)
    assert system is not None
    telemetry, action = TelemetryAsync(system), ActionAsync(system)
    await _first(
        telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 30
    )
    await action.set_takeoff_altitude(3.0)
    await action.arm()
    await action.takeoff()
    await _first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.8, 40)
    return system, telemetry, action


async def _orbit(port):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        system, telemetry, action = await _connect(sdk, port)
        p = await _first(telemetry.subscribe_position(), lambda p: True, 5)
        await action.do_orbit(
            4.0,
            1.5,
            OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER,
            p.latitude_deg,
            p.longitude_deg,
            p.absolute_altitude_m,
        )
        cn, ce = _ne(p.latitude_deg, p.longitude_deg)
        # MAVSDK 4.1 has no ORBIT flight mode: it shows PX4's POSCTL.ORBIT by its main mode
        await _first(telemetry.subscribe_flight_mode(), lambda m: m.name == "POSCTL", 10)

        def radius(q):
            n, e = _ne(q.latitude_deg, q.longitude_deg)
            return math.hypot(n - cn, e - ce)

        await _first(telemetry.subscribe_position(), lambda q: abs(radius(q) - 4.0) < 0.3, 30)
        await asyncio.sleep(3.0)  # settle (9 s of simulated time)
        radii = []
        async for q in telemetry.subscribe_position():
            radii.append(radius(q))
            if len(radii) >= 20:
                break
        assert max(abs(r - 4.0) for r in radii) < 0.4
        await action.hold()
        await _first(telemetry.subscribe_flight_mode(), lambda m: m.name == "HOLD", 10)


async def _follow(port):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        system, telemetry, action = await _connect(sdk, port)
        follow, params = FollowMeAsync(system), ParamAsync(system)
        await follow.set_config(Config(follow_height_m=9.0, follow_distance_m=6.0, follow_angle_deg=90.0))
        assert await params.get_param_float("FLW_TGT_DST") == 6.0  # MAVSDK sets PX4's parameters
        assert await params.get_param_float("FLW_TGT_FA") == 90.0
        await follow.start()
        await _first(telemetry.subscribe_flight_mode(), lambda m: m.name == "FOLLOW_ME", 10)
        # The FollowMe plugin tracks the mode from HEARTBEAT apart from the telemetry; once, under load, it refused
        # the first target with NOT_ACTIVE just after the telemetry said FOLLOW_ME. A client waits until it is active.
        deadline = asyncio.get_running_loop().time() + 10.0
        while not await follow.is_active():
            assert asyncio.get_running_loop().time() < deadline, "MAVSDK's FollowMe never became active"
            await asyncio.sleep(0.05)
        north = 0.0
        for _ in range(40):  # the target walks north at 1 m/s of simulated time: 3 m/s wall at 3× speed
            await follow.set_target_location(
                TargetLocation(HOME[0] + north / M_PER_DEG, HOME[1], HOME[2], 1.0, 0.0, 0.0)
            )
            await asyncio.sleep(0.5)
            north += 1.5
        p = await _first(telemetry.subscribe_position(), lambda q: True, 5)
        n, e = _ne(p.latitude_deg, p.longitude_deg)
        assert abs(p.relative_altitude_m - 9.0) < 0.8  # FLW_TGT_HT as configured
        assert abs(math.hypot(n - north, e) - 6.0) < 1.5  # FLW_TGT_DST
        assert e > 4.0  # FLW_TGT_FA 90: on the target's right (east of a target going north)
        await follow.stop()
        await _first(telemetry.subscribe_flight_mode(), lambda m: m.name == "HOLD", 10)


def _stack(procs):
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "600", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    return up


def test_mavsdk_do_orbit(procs):
    asyncio.run(asyncio.wait_for(_orbit(_stack(procs)), 150))


def test_mavsdk_follow_me(procs):
    asyncio.run(asyncio.wait_for(_follow(_stack(procs)), 150))
