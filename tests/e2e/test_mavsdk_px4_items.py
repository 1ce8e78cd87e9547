"""MAVSDK-Python 4.1.0 against the real processes: a mission-plugin plan with loiter_time_s (NAV_DELAY) and a camera
action uploads and flies (docs/px4-compatibility.md §2.5); offboard velocity body + yawspeed turns and moves the
vehicle along its nose (§3.2)."""

import asyncio
import math

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.offboard import VelocityBodyYawspeed  # noqa: E402

from tests.support.aio import first as _first  # noqa: E402
from tests.support.mavsdk_missions import waypoint as _item  # noqa: E402
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port  # noqa: E402


async def _system(sdk, port):
    await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = await sdk.first_autopilot(timeout_s=30.0)
    assert system is not None
    telemetry = TelemetryAsync(system)
    await _first(
        telemetry.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 30
    )
    return system, telemetry


async def _mission(port):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        system, telemetry = await _system(sdk, port)
        action, mission = ActionAsync(system), MissionAsync(system)
        photo = MissionItem.CameraAction.TAKE_PHOTO
        plan = MissionPlan(
            [_item(0, 0, 2.0), _item(3, 0, 2.0, loiter_time_s=2.0, camera_action=photo), _item(3, 3, 2.0)]
        )
        await mission.upload_mission(plan)  # failed with MAV_MISSION_UNSUPPORTED before NAV_DELAY was taken
        down = await mission.download_mission()
        assert len(down.mission_items) == 3
        assert down.mission_items[1].loiter_time_s == pytest.approx(2.0)
        assert down.mission_items[1].camera_action == photo
        await action.arm()
        await mission.start_mission()
        await _first(mission.subscribe_mission_progress(), lambda p: p.current == p.total and p.total == 3, 90)
        assert await mission.is_mission_finished()
        await action.land()
        await _first(telemetry.subscribe_armed(), lambda armed: not armed, 60)


def test_mavsdk_mission_with_loiter_time_and_a_camera_action_uploads_and_flies(procs):
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "400", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    asyncio.run(asyncio.wait_for(_mission(up), 200))


async def _offboard(port):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        system, telemetry = await _system(sdk, port)
        action, offboard = ActionAsync(system), OffboardAsync(system)
        await action.set_takeoff_altitude(3.0)
        await action.arm()
        await action.takeoff()
        await _first(telemetry.subscribe_position(), lambda p: p.relative_altitude_m > 2.7, 40)
        await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await offboard.start()
        # turn at 30 °/s (BODY_NED velocity 0, yaw rate used): about 90° in 3 s of vehicle time
        await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 30.0))
        start = (await _first(telemetry.subscribe_attitude_euler(), lambda a: True, 5)).yaw_deg
        turned = await _first(
            telemetry.subscribe_attitude_euler(), lambda a: abs(math.remainder(a.yaw_deg - start, 360.0)) > 80.0, 30
        )
        await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(1.0)
        heading = math.radians((await _first(telemetry.subscribe_attitude_euler(), lambda a: True, 5)).yaw_deg)
        p0 = await _first(telemetry.subscribe_position_velocity_ned(), lambda p: True, 5)
        await offboard.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(2.0)  # wall time; the simulation runs at 2×
        p1 = await _first(telemetry.subscribe_position_velocity_ned(), lambda p: True, 5)
        dn = p1.position.north_m - p0.position.north_m
        de = p1.position.east_m - p0.position.east_m
        assert turned is not None and math.hypot(dn, de) > 1.5
        assert abs(math.remainder(math.atan2(de, dn) - heading, 2 * math.pi)) < math.radians(15)
        await offboard.stop()
        await action.land()
        await _first(telemetry.subscribe_armed(), lambda armed: not armed, 60)


def test_mavsdk_offboard_velocity_body_and_yawspeed(procs):
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "2", "--duration", "400", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    asyncio.run(asyncio.wait_for(_offboard(up), 200))
