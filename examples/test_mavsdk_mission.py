"""Example: test your ground software against the SITL vehicle with the ``sitl`` pytest fixture.

Install the package (``pip install asmc-sitl[test]``: the plugin registers itself with pytest), then run
``pytest examples/test_mavsdk_mission.py``. The fixture starts simulator + autopilot on free loopback ports
(lockstep, here paced at 3× real time), waits until the vehicle is armable, hands you its URLs, and stops
everything afterwards. MAVSDK connects to the API link, exactly as it would to PX4 SITL's 14540.
"""

import asyncio
import math

import pytest

pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action.action import ActionAsync
from mavsdk.asyncio.plugins.mission.mission import MissionAsync
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync
from mavsdk.plugins.mission import MissionItem, MissionPlan


async def first(stream, predicate, timeout: float):
    """The first value of a MAVSDK stream that satisfies ``predicate``."""

    async def run():
        async for value in stream:
            if predicate(value):
                return value

    return await asyncio.wait_for(run(), timeout)


def waypoint(home, north: float, east: float, alt: float) -> MissionItem:
    lat = home.latitude_deg + north / 111194.9
    lon = home.longitude_deg + east / (111194.9 * math.cos(math.radians(home.latitude_deg)))
    return MissionItem(
        latitude_deg=lat,
        longitude_deg=lon,
        relative_altitude_m=alt,
        speed_m_s=2.0,
        is_fly_through=True,
        acceptance_radius_m=0.5,
    )


async def fly_square(url: str) -> None:
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(url)
        system = await sdk.first_autopilot(timeout_s=30.0)
        telemetry, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        await first(telemetry.subscribe_health(), lambda h: h.is_armable and h.is_home_position_ok, 30)
        home = await first(telemetry.subscribe_home(), lambda h: True, 10)
        plan = MissionPlan([waypoint(home, 0, 0, 2), waypoint(home, 3, 0, 2), waypoint(home, 3, 3, 2)])
        await mission.upload_mission(plan)
        await action.arm()
        await mission.start_mission()
        await first(mission.subscribe_mission_progress(), lambda p: p.current == p.total == 3, 90)
        await action.land()
        await first(telemetry.subscribe_in_air(), lambda in_air: not in_air, 60)
        await first(telemetry.subscribe_armed(), lambda armed: not armed, 30)  # PX4-style disarm after landing


@pytest.mark.sitl(vehicles=1, speed=3)
def test_mavsdk_flies_a_mission(sitl):
    asyncio.run(asyncio.wait_for(fly_square(sitl.vehicles[0].mavsdk_url), 180))
