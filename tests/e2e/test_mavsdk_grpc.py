"""MAVSDK-Python's gRPC API (``mavsdk-grpc`` 4.0.5, ``import mavsdk_grpc as mavsdk``), the API most existing PX4
integration suites are written against, flying the vehicle the way MAVSDK-Python's examples do (takeoff_and_land.py,
telemetry.py, mission.py, offboard_position_ned.py, offboard_velocity_ned.py, offboard_velocity_body.py,
offboard_attitude.py, failure_injection.py): the example's calls, in its order, against one vehicle for the module.

Every test starts and ends on the ground, disarmed, in HOLD, so they share the vehicle (lockstep at 3x); each
asserts on what the vehicle did (positions reached, modes and landed states seen), not on the calls returning.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator, Callable, Iterator
from dataclasses import dataclass
from typing import Any

import pytest

mavsdk = pytest.importorskip("mavsdk_grpc")
from mavsdk_grpc import System  # noqa: E402
from mavsdk_grpc.action import ActionError  # noqa: E402
from mavsdk_grpc.failure import FailureError, FailureType, FailureUnit  # noqa: E402
from mavsdk_grpc.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk_grpc.offboard import Attitude, PositionNedYaw, VelocityBodyYawspeed, VelocityNedYaw  # noqa: E402
from mavsdk_grpc.param import ParamError  # noqa: E402
from mavsdk_grpc.telemetry import FlightMode, LandedState  # noqa: E402

from sim.stack import SitlStack  # noqa: E402
from tests.support.aio import first  # noqa: E402
from tests.support.mavsdk_grpc import MavsdkServer, close_grpc_channels, running_servers  # noqa: E402

SPEED = 3.0  # lockstep; MAVSDK's timeouts are wall-clock, so keep it at 5 or below
M_PER_DEG_LAT = 111194.9


@dataclass
class GrpcVehicle:
    stack: SitlStack
    grpc_port: int


@pytest.fixture(scope="module")
def grpc_vehicle(tmp_path_factory) -> Iterator[GrpcVehicle]:
    """One simulator + autopilot for the module and a ``mavsdk_server`` on its API link.

    Every process is reaped at the end, and one still running afterwards fails the module's last test."""
    log_dir = tmp_path_factory.mktemp("grpc")
    stack = SitlStack(speed=SPEED, duration=None, figure=False, log_dir=log_dir / "sitl")
    with stack:
        pids = stack.pids
        url = stack.vehicles[0].mavsdk_url
        server = MavsdkServer(url, log_dir / "mavsdk_server.log")
        try:
            yield GrpcVehicle(stack, server.wait_grpc_port(60))
        finally:
            server.stop()
    assert not running_servers(url), f"mavsdk_server left behind: {running_servers(url)}"
    alive = [pid for pid in pids if _running(pid)]
    assert not alive, f"SITL processes left behind: {alive}"


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def fly(vehicle: GrpcVehicle | int, body: Callable[[System], Any], timeout: float = 240) -> None:
    """Connect a System to the server (the module's, or the one on that gRPC port) as the examples do, make sure
    the vehicle is on the ground and disarmed (where every test leaves it; one that failed in the air is landed
    first), then run ``body``. A module vehicle whose processes have exited fails the test at once, with their
    last output, rather than after the timeout."""
    if isinstance(vehicle, GrpcVehicle):
        vehicle.stack.check_alive()
    grpc_port = vehicle.grpc_port if isinstance(vehicle, GrpcVehicle) else vehicle

    async def run() -> None:
        drone = System(mavsdk_server_address="127.0.0.1", port=grpc_port)
        await drone.connect()
        async for state in drone.core.connection_state():
            if state.is_connected:
                break
        if await first(drone.telemetry.armed(), lambda armed: True, 10):
            await land_and_disarm(drone)
        await first(drone.telemetry.landed_state(), lambda s: s == LandedState.ON_GROUND, 60)
        async for health in drone.telemetry.health():
            if health.is_global_position_ok and health.is_home_position_ok:
                break
        try:
            await body(drone)
        finally:
            del drone  # System.__del__ imports at interpreter exit otherwise, and fails noisily
            await close_grpc_channels()

    try:
        asyncio.run(asyncio.wait_for(run(), timeout))
    except Exception:
        if isinstance(vehicle, GrpcVehicle):
            vehicle.stack.check_alive()  # a process that died under the test is the failure worth reporting
        raise


class Seen:
    """Every distinct value a telemetry stream has shown since it was started, in order (a background task)."""

    def __init__(self, stream: AsyncIterator[Any]) -> None:
        self.values: list[Any] = []
        self._task = asyncio.ensure_future(self._run(stream))

    async def _run(self, stream: AsyncIterator[Any]) -> None:
        async for value in stream:
            if not self.values or self.values[-1] != value:
                self.values.append(value)

    async def until(self, pred: Callable[[Any], bool], timeout: float) -> Any:
        """The first value seen (before or after this call) that satisfies ``pred``."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while not any(pred(v) for v in self.values):
            if loop.time() > deadline:
                raise AssertionError(f"not seen within {timeout:g} s; seen: {self.values}")
            await asyncio.sleep(0.05)
        return next(v for v in self.values if pred(v))

    def stop(self) -> list[Any]:
        self._task.cancel()
        return self.values


def north_east(lat: float, lon: float, home: Any) -> tuple[float, float]:
    """Metres north and east of ``home`` (a telemetry Position)."""
    north = (lat - home.latitude_deg) * M_PER_DEG_LAT
    east = (lon - home.longitude_deg) * M_PER_DEG_LAT * math.cos(math.radians(home.latitude_deg))
    return north, east


async def land_and_disarm(drone: System) -> list[Any]:
    """action.land(), then the landed states seen until the vehicle is down and has disarmed itself."""
    landed = Seen(drone.telemetry.landed_state())
    await landed.until(lambda s: s == LandedState.IN_AIR, 10)  # subscribed before the descent begins
    await drone.action.land()
    await first(drone.telemetry.in_air(), lambda air: not air, 90)
    await first(drone.telemetry.armed(), lambda armed: not armed, 30)  # COM_DISARM_LAND
    return landed.stop()


def test_connection_health_and_telemetry_on_the_ground(grpc_vehicle):
    async def body(drone: System) -> None:
        health = await first(drone.telemetry.health(), lambda h: True, 10)
        assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok
        assert health.is_magnetometer_calibration_ok and health.is_local_position_ok
        assert health.is_global_position_ok and health.is_home_position_ok and health.is_armable
        assert await first(drone.telemetry.armed(), lambda a: True, 10) is False
        assert await first(drone.telemetry.in_air(), lambda a: True, 10) is False
        assert await first(drone.telemetry.landed_state(), lambda s: True, 10) == LandedState.ON_GROUND
        assert await first(drone.telemetry.flight_mode(), lambda m: True, 10) == FlightMode.HOLD
        home = await first(drone.telemetry.home(), lambda h: True, 10)
        position = await first(drone.telemetry.position(), lambda p: True, 10)
        assert max(map(abs, north_east(position.latitude_deg, position.longitude_deg, home))) < 0.5
        assert abs(position.relative_altitude_m) < 0.3
        assert abs(position.absolute_altitude_m - home.absolute_altitude_m) < 0.3
        attitude = await first(drone.telemetry.attitude_euler(), lambda a: True, 10)
        assert abs(attitude.roll_deg) < 2 and abs(attitude.pitch_deg) < 2
        battery = await first(drone.telemetry.battery(), lambda b: True, 10)
        assert battery.remaining_percent > 90 and 14.0 < battery.voltage_v < 17.0  # a full 4S pack
        gps = await first(drone.telemetry.gps_info(), lambda g: True, 10)
        assert gps.num_satellites >= 6 and gps.fix_type.name == "FIX_3D"
        # the streams are live: the attitude's timestamp (the vehicle's time_boot_ms) advances
        stamps: list[int] = []
        await first(drone.telemetry.attitude_euler(), lambda a: stamps.append(a.timestamp_us) or len(stamps) == 5, 10)
        assert stamps[0] > 0 and stamps[-1] > stamps[0], stamps

    fly(grpc_vehicle, body)


def _parameter_table() -> dict[str, str]:
    from autopilot.flight_controller import FlightController, FlightControllerConfig
    from autopilot.params import ParamStore

    return {p.name: p.kind for p in ParamStore(FlightController(FlightControllerConfig())).params}


def test_params_get_and_set_int_and_float_and_refusals(grpc_vehicle):
    async def body(drone: System) -> None:
        assert await drone.param.get_param_int("COM_LOW_BAT_ACT") == 3
        await drone.param.set_param_int("COM_LOW_BAT_ACT", 2)
        assert await drone.param.get_param_int("COM_LOW_BAT_ACT") == 2
        await drone.param.set_param_int("COM_LOW_BAT_ACT", 3)
        # MIS_TAKEOFF_ALT is what action's take-off altitude reads: the same parameter through both plugins
        assert abs(await drone.param.get_param_float("MIS_TAKEOFF_ALT") - 2.5) < 1e-6
        await drone.param.set_param_float("MIS_TAKEOFF_ALT", 3.5)
        assert abs(await drone.param.get_param_float("MIS_TAKEOFF_ALT") - 3.5) < 1e-6
        assert abs(await drone.action.get_takeoff_altitude() - 3.5) < 1e-6
        await drone.param.set_param_float("MIS_TAKEOFF_ALT", 2.5)
        # out of range: refused, and the stored value unchanged
        with pytest.raises(ParamError):
            await drone.param.set_param_float("MIS_TAKEOFF_ALT", 1000.0)
        assert abs(await drone.param.get_param_float("MIS_TAKEOFF_ALT") - 2.5) < 1e-6
        with pytest.raises(ParamError):
            await drone.param.get_param_int("NO_SUCH_PARAM")
        # the whole list, each parameter once and with the type of the vehicle's table
        everything = await drone.param.get_all_params()
        table = _parameter_table()
        assert sorted(p.name for p in everything.int_params) == sorted(n for n, k in table.items() if k == "INT32")
        assert sorted(p.name for p in everything.float_params) == sorted(n for n, k in table.items() if k == "REAL32")
        assert next(p.value for p in everything.float_params if p.name == "MIS_TAKEOFF_ALT") == 2.5

    fly(grpc_vehicle, body)


def test_takeoff_and_land_example(grpc_vehicle):
    """takeoff_and_land.py: arm, takeoff, 10 s, land; the vehicle climbs to MIS_TAKEOFF_ALT and holds there."""

    async def body(drone: System) -> None:
        modes = Seen(drone.telemetry.flight_mode())
        texts = Seen(drone.telemetry.status_text())
        await modes.until(lambda m: m == FlightMode.HOLD, 10)  # subscribed before the take-off
        # PX4's take-off climbs at 1.5 m/s: to 2.5 m that is over between two 1 Hz heartbeats at 3x, so the
        # flight-mode stream could never show TAKEOFF; 6 m lasts long enough
        await drone.param.set_param_float("MIS_TAKEOFF_ALT", 6.0)
        await drone.action.arm()
        assert await first(drone.telemetry.armed(), lambda a: True, 10) is True
        await drone.action.takeoff()
        await first(drone.telemetry.in_air(), lambda air: air, 20)
        await asyncio.sleep(10)
        position = await first(drone.telemetry.position(), lambda p: True, 10)
        assert abs(position.relative_altitude_m - 6.0) < 0.3  # MIS_TAKEOFF_ALT
        assert await first(drone.telemetry.landed_state(), lambda s: True, 10) == LandedState.IN_AIR
        attitude = await first(drone.telemetry.attitude_euler(), lambda a: True, 10)
        assert abs(attitude.roll_deg) < 3 and abs(attitude.pitch_deg) < 3  # hovering level
        landed = await land_and_disarm(drone)
        assert LandedState.LANDING in landed and landed[-1] == LandedState.ON_GROUND
        seen = modes.stop()
        order = iter(seen)  # TAKEOFF, then HOLD at the take-off altitude (PX4's loiter), then LAND, in that order
        assert all(mode in order for mode in (FlightMode.TAKEOFF, FlightMode.HOLD, FlightMode.LAND)), seen
        assert texts.stop(), "no STATUSTEXT reached status_text()"
        await drone.param.set_param_float("MIS_TAKEOFF_ALT", 2.5)  # the module's vehicle flies on

    fly(grpc_vehicle, body)


def _example_item(lat: float, lon: float) -> MissionItem:
    """mission.py's items: 25 m, 10 m/s, fly-through, everything else NaN/NONE."""
    nan = float("nan")
    return MissionItem(
        lat,
        lon,
        25,
        10,
        True,
        nan,
        nan,
        MissionItem.CameraAction.NONE,
        nan,
        nan,
        nan,
        nan,
        nan,
        MissionItem.VehicleAction.NONE,
    )


def test_mission_example_upload_fly_download_and_clear(grpc_vehicle):
    """mission.py: its three waypoints, return to launch after the mission; then download and clear."""
    plan = MissionPlan(
        [
            _example_item(47.398039859999997, 8.5455725400000002),
            _example_item(47.398036222362471, 8.5450146439425509),
            _example_item(47.397825620791885, 8.5450092830163271),
        ]
    )

    async def body(drone: System) -> None:
        home = await first(drone.telemetry.home(), lambda h: True, 10)
        await drone.mission.set_return_to_launch_after_mission(True)
        await drone.mission.upload_mission(plan)
        assert await drone.mission.get_return_to_launch_after_mission() is True
        down = await drone.mission.download_mission()
        assert len(down.mission_items) == 3
        for a, b in zip(plan.mission_items, down.mission_items):
            assert abs(a.latitude_deg - b.latitude_deg) < 1e-7 and abs(a.longitude_deg - b.longitude_deg) < 1e-7
            assert abs(a.relative_altitude_m - b.relative_altitude_m) < 1e-3 and b.is_fly_through
            assert abs(a.speed_m_s - b.speed_m_s) < 1e-3
        modes = Seen(drone.telemetry.flight_mode())
        progress = Seen(drone.mission.mission_progress())
        await drone.action.arm()
        await drone.mission.start_mission()
        # the vehicle passes each waypoint at 25 m: seen as the closest approach to each
        closest = [math.inf] * 3

        def track(p: Any) -> bool:
            for k, item in enumerate(plan.mission_items):
                n, e = north_east(p.latitude_deg, p.longitude_deg, item)
                d = math.hypot(n, e, p.relative_altitude_m - item.relative_altitude_m)
                closest[k] = min(closest[k], d)
            return all(d < 3.0 for d in closest)

        await first(drone.telemetry.position(), track, 120)
        # MAVSDK reports progress on change only: a subscription opened now would wait for the next change, so
        # read the one opened before the start, as mission.py's print_mission_progress task does
        await progress.until(lambda p: p.current == p.total == 3, 60)
        assert await drone.mission.is_mission_finished()
        # then RTL: it comes home and lands there, and disarms
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, 30)
        await first(drone.telemetry.in_air(), lambda air: not air, 150)
        await first(drone.telemetry.armed(), lambda armed: not armed, 30)
        position = await first(drone.telemetry.position(), lambda p: True, 10)
        assert math.hypot(*north_east(position.latitude_deg, position.longitude_deg, home)) < 1.5
        seen = modes.stop()
        assert FlightMode.MISSION in seen and seen.index(FlightMode.MISSION) < seen.index(FlightMode.RETURN_TO_LAUNCH)
        steps = [(p.current, p.total) for p in progress.stop()]  # (0, 3) may precede the subscription's start
        assert len(steps) >= 3 and steps == [(0, 3), (1, 3), (2, 3), (3, 3)][-len(steps) :], steps
        await drone.mission.clear_mission()
        assert (await drone.mission.download_mission()).mission_items == []

    fly(grpc_vehicle, body)


async def _heading(drone: System) -> float:
    return (await first(drone.telemetry.heading(), lambda h: True, 10)).heading_deg


async def _ned(drone: System) -> Any:
    return await first(drone.telemetry.position_velocity_ned(), lambda p: True, 10)


def _hspeed(p: Any, north: float = 0.0, east: float = 0.0) -> float:
    """Horizontal distance of a PositionVelocityNed's velocity from (north, east) m/s."""
    return math.hypot(p.velocity.north_m_s - north, p.velocity.east_m_s - east)


def _angle(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def test_offboard_position_velocity_body_and_attitude(grpc_vehicle):
    """offboard_position_ned.py started from the ground, then velocity NED, velocity body and attitude setpoints
    (offboard_velocity_ned.py, offboard_velocity_body.py, offboard_attitude.py), offboard.stop() into HOLD."""

    async def body(drone: System) -> None:
        await drone.action.arm()
        await drone.offboard.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))
        await drone.offboard.start()
        assert await drone.offboard.is_active()
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.OFFBOARD, 10)

        def at(n: float, e: float, d: float, tol: float = 0.3) -> Callable[[Any], bool]:
            return lambda p: math.dist((p.position.north_m, p.position.east_m, p.position.down_m), (n, e, d)) < tol

        await drone.offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
        await first(drone.telemetry.position_velocity_ned(), at(0, 0, -5), 40)
        await drone.offboard.set_position_ned(PositionNedYaw(5.0, 0.0, -5.0, 90.0))
        await first(drone.telemetry.position_velocity_ned(), at(5, 0, -5), 40)
        await first(drone.telemetry.heading(), lambda h: _angle(h.heading_deg, 90.0) < 3.0, 20)

        # velocity NED: 1 m/s east, facing east
        await drone.offboard.set_velocity_ned(VelocityNedYaw(0.0, 1.0, 0.0, 90.0))
        steady = await first(drone.telemetry.position_velocity_ned(), lambda p: _hspeed(p, 0.0, 1.0) < 0.1, 20)
        assert abs(steady.velocity.down_m_s) < 0.2

        # velocity body: forward 1 m/s while facing east is eastward in NED; then a yaw rate turns the heading
        await drone.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await first(drone.telemetry.position_velocity_ned(), lambda p: _hspeed(p) < 0.1, 20)
        heading = await _heading(drone)
        await drone.offboard.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0))
        forward = await first(drone.telemetry.position_velocity_ned(), lambda p: _hspeed(p) > 0.9, 20)
        course = math.degrees(math.atan2(forward.velocity.east_m_s, forward.velocity.north_m_s))
        assert _angle(course, heading) < 10.0, (course, heading)
        await drone.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 30.0))
        await first(drone.telemetry.heading(), lambda h: _angle(h.heading_deg, heading + 90.0) < 10.0, 30)

        # attitude: 10 deg of roll at about hover thrust, then level
        await drone.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        yaw = await _heading(drone)
        await drone.offboard.set_attitude(Attitude(10.0, 0.0, yaw, 0.53))
        await first(drone.telemetry.attitude_euler(), lambda a: abs(a.roll_deg - 10.0) < 1.0, 20)
        await drone.offboard.set_attitude(Attitude(0.0, 0.0, yaw, 0.53))
        await first(drone.telemetry.attitude_euler(), lambda a: abs(a.roll_deg) < 1.0, 20)

        await drone.offboard.stop()
        await first(drone.telemetry.flight_mode(), lambda m: m == FlightMode.HOLD, 10)
        assert not await drone.offboard.is_active()
        await land_and_disarm(drone)

    fly(grpc_vehicle, body)


def test_goto_and_return_to_launch(grpc_vehicle):
    """action.goto_location() 10 m north of home, then action.return_to_launch(): home, landed, disarmed."""

    async def body(drone: System) -> None:
        home = await first(drone.telemetry.home(), lambda h: True, 10)
        default_rtl_altitude = await drone.action.get_return_to_launch_altitude()
        await drone.action.set_return_to_launch_altitude(6.0)
        assert abs(await drone.action.get_return_to_launch_altitude() - 6.0) < 1e-6
        await drone.action.arm()
        await drone.action.takeoff()
        await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.2, 30)
        await drone.action.goto_location(
            home.latitude_deg + 10.0 / M_PER_DEG_LAT, home.longitude_deg, home.absolute_altitude_m + 4.0, 0.0
        )

        def near(p: Any) -> bool:
            n, e = north_east(p.latitude_deg, p.longitude_deg, home)
            return math.hypot(n - 10.0, e) < 0.5 and abs(p.relative_altitude_m - 4.0) < 0.3

        await first(drone.telemetry.position(), near, 40)
        modes = Seen(drone.telemetry.flight_mode())
        peak = [0.0]

        def home_and_down(p: Any) -> bool:
            peak[0] = max(peak[0], p.relative_altitude_m)
            return math.hypot(*north_east(p.latitude_deg, p.longitude_deg, home)) < 1.0 and p.relative_altitude_m < 0.3

        await drone.action.return_to_launch()
        await first(drone.telemetry.position(), home_and_down, 90)
        await first(drone.telemetry.armed(), lambda armed: not armed, 30)
        assert 5.5 < peak[0] < 6.8, peak[0]  # climbed to RTL_RETURN_ALT before flying home
        assert FlightMode.RETURN_TO_LAUNCH in modes.stop()
        await drone.action.set_return_to_launch_altitude(default_rtl_altitude)

    fly(grpc_vehicle, body)


def test_failure_injection_example_gps_off(grpc_vehicle):
    """failure_injection.py: SYS_FAILURE_EN 1, take off, climb with goto_location, inject a GPS failure; the vehicle
    loses its global position, lands (PX4's failsafe) and disarms; FailureType.OK brings the GPS back. With
    SYS_FAILURE_EN 0 the injection is refused."""

    async def body(drone: System) -> None:
        await drone.param.set_param_int("SYS_FAILURE_EN", 1)
        await drone.action.arm()
        await drone.action.takeoff()
        await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.2, 30)
        position = await first(drone.telemetry.position(), lambda p: bool(p.latitude_deg and p.longitude_deg), 10)
        await drone.action.goto_location(
            position.latitude_deg, position.longitude_deg, position.absolute_altitude_m + 3.0, 0
        )
        await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 5.0, 30)
        modes = Seen(drone.telemetry.flight_mode())
        await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, instance=0)
        await first(drone.telemetry.health(), lambda h: not h.is_global_position_ok, 30)
        await first(drone.telemetry.in_air(), lambda air: not air, 120)
        await first(drone.telemetry.armed(), lambda armed: not armed, 30)
        assert FlightMode.LAND in modes.stop()
        await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, instance=0)
        await first(drone.telemetry.health(), lambda h: h.is_global_position_ok and h.is_armable, 30)

        await drone.param.set_param_int("SYS_FAILURE_EN", 0)
        with pytest.raises(FailureError) as refused:
            await drone.failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, instance=0)
        assert refused.value._result.result.name == "DENIED"
        await drone.param.set_param_int("SYS_FAILURE_EN", 1)
        assert (await first(drone.telemetry.health(), lambda h: True, 10)).is_global_position_ok

    fly(grpc_vehicle, body)


def test_arming_refused_in_the_air_is_an_action_error(grpc_vehicle):
    """A refusal comes back as ActionError with the vehicle's result, and changes nothing: disarm in flight is
    DENIED (PX4 commander: no disarm while flying), the vehicle keeps hovering."""

    async def body(drone: System) -> None:
        await drone.action.arm()
        await drone.action.takeoff()
        await first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.2, 30)
        with pytest.raises(ActionError) as refused:
            await drone.action.disarm()
        assert refused.value._result.result.name == "COMMAND_DENIED"
        assert await first(drone.telemetry.armed(), lambda a: True, 10) is True
        assert (await first(drone.telemetry.position(), lambda p: True, 10)).relative_altitude_m > 2.0
        await land_and_disarm(drone)

    fly(grpc_vehicle, body)


def test_mavsdk_server_without_a_vehicle_times_out_and_is_reaped(tmp_path):
    """The server opens its gRPC port only once it has heard a system: without one the wait fails with the
    server's output, and stop() leaves nothing running."""
    from tests.support.procs import udp_port

    url = f"udpin://127.0.0.1:{udp_port()}"
    server = MavsdkServer(url, tmp_path / "mavsdk_server.log")
    try:
        with pytest.raises(TimeoutError, match="Waiting to discover system"):
            server.wait_grpc_port(3)
    finally:
        server.stop()
    assert server.popen.returncode is not None and not running_servers(url)


def test_a_test_of_its_own_with_the_procs_fixture(procs):
    """One vehicle and server for a single test through ``procs``, which stops the server and fails the test if
    one is left: a take-off altitude set with action is MIS_TAKEOFF_ALT for param, and the vehicle climbs to it."""
    from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", str(SPEED), "--duration", "300", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    server = procs.mavsdk_server(f"udpin://127.0.0.1:{up}")

    async def body(drone: System) -> None:
        await drone.action.set_takeoff_altitude(4.0)
        assert abs(await drone.param.get_param_float("MIS_TAKEOFF_ALT") - 4.0) < 1e-6
        await drone.action.arm()
        await drone.action.takeoff()
        await first(drone.telemetry.position(), lambda p: abs(p.relative_altitude_m - 4.0) < 0.2, 40)
        await land_and_disarm(drone)

    fly(server.wait_grpc_port(60), body)


def test_mavsdk_server_dies_with_the_process_that_started_it(tmp_path):
    """A test process killed outright (SIGKILL, no teardown) takes its mavsdk_server with it (PR_SET_PDEATHSIG)."""
    import subprocess
    import sys

    from tests.support.procs import ROOT, udp_port, wait_for

    url = f"udpin://127.0.0.1:{udp_port()}"
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path; "
            "from tests.support.mavsdk_grpc import MavsdkServer; "
            f"MavsdkServer({url!r}, Path({str(tmp_path / 'server.log')!r})); print('started', flush=True); "
            "time.sleep(60)",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert parent.stdout is not None and parent.stdout.readline().strip() == "started"
        assert wait_for(lambda: bool(running_servers(url)), 10)
    finally:
        parent.kill()
        parent.wait()
    assert wait_for(lambda: not running_servers(url), 10), running_servers(url)
