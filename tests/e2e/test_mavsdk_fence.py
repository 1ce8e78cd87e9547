"""MAVSDK-Python 4.1.0 with fence and rally points, unmodified: its geofence plugin (upload, download, clear) and
mission_raw's import of a QGroundControl .plan with a geofence and rally points beside its mission, each part
uploaded with its own call and read back."""

import asyncio
import json

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.geofence.geofence import GeofenceAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon  # noqa: E402

from autopilot.common.mavlink_dialect import common as m  # noqa: E402
from tests.support.aio import first as _first  # noqa: E402
from tests.support.geo import HOME  # noqa: E402
from tests.support.geo import near_home as _ll  # noqa: E402
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port  # noqa: E402


def _plan():
    """A .plan as QGC writes it: a two-item mission, an inclusion polygon and an exclusion circle, two rally
    points."""
    square = [list(_ll(n, e)) for n, e in ((40, 40), (40, -40), (-40, -40), (-40, 40))]
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "cruiseSpeed": 5,
            "hoverSpeed": 3,
            "plannedHomePosition": [HOME[0], HOME[1], 488],
            "items": [
                {
                    "type": "SimpleItem",
                    "autoContinue": True,
                    "command": 22,
                    "doJumpId": 1,
                    "frame": 3,
                    "params": [0, 0, 0, None, *_ll(0, 0), 5],
                },
                {
                    "type": "SimpleItem",
                    "autoContinue": True,
                    "command": 16,
                    "doJumpId": 2,
                    "frame": 3,
                    "params": [0, 0, 0, None, *_ll(10, 0), 5],
                },
            ],
        },
        "geoFence": {
            "version": 2,
            "circles": [{"circle": {"center": list(_ll(-20, 0)), "radius": 5.0}, "inclusion": False, "version": 1}],
            "polygons": [{"inclusion": True, "polygon": square, "version": 1}],
        },
        "rallyPoints": {"version": 2, "points": [[*_ll(10, 5), 15.0], [*_ll(-10, 0), 12.0]]},
    }


async def _session(port, plan_path):
    async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=30.0)
        assert system is not None
        telemetry, geofence, raw = TelemetryAsync(system), GeofenceAsync(system), MissionRawAsync(system)
        await _first(telemetry.subscribe_health(), lambda h: h.is_global_position_ok, 30)
        # the geofence plugin: a polygon and a circle
        lat, lon = _ll(30, 0)
        poly = Polygon(
            [Point(*_ll(a, b)) for a, b in ((50, 50), (50, -50), (-50, -50), (-50, 50))], FenceType.INCLUSION
        )
        await geofence.upload_geofence(GeofenceData([poly], [Circle(Point(lat, lon), 8.0, FenceType.EXCLUSION)]))
        down = await geofence.download_geofence()
        assert len(down.polygons) == 1 and len(down.circles) == 1
        assert down.polygons[0].fence_type == FenceType.INCLUSION and len(down.polygons[0].points) == 4
        for a, b in zip(poly.points, down.polygons[0].points):
            assert abs(a.latitude_deg - b.latitude_deg) < 1e-7 and abs(a.longitude_deg - b.longitude_deg) < 1e-7
        c = down.circles[0]
        assert c.fence_type == FenceType.EXCLUSION and abs(c.radius - 8.0) < 1e-4
        assert abs(c.point.latitude_deg - lat) < 1e-7
        await geofence.clear_geofence()
        down = await geofence.download_geofence()
        assert down.polygons == [] and down.circles == []
        # mission_raw: import the .plan, upload each part with its own call, read each back
        data = await raw.import_qgroundcontrol_mission(str(plan_path))
        assert len(data.mission_items) >= 2 and len(data.geofence_items) == 5 and len(data.rally_items) == 2
        await raw.upload_mission(data.mission_items)
        await raw.upload_geofence(data.geofence_items)
        await raw.upload_rally_points(data.rally_items)
        fence_down = await raw.download_geofence()
        assert [(i.command, i.x, i.y) for i in fence_down] == [(i.command, i.x, i.y) for i in data.geofence_items]
        assert [i.command for i in fence_down].count(m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION) == 4
        rally_down = await raw.download_rallypoints()
        assert [(i.command, i.x, i.y, round(i.z, 3)) for i in rally_down] == [
            (i.command, i.x, i.y, round(i.z, 3)) for i in data.rally_items
        ]
        assert len(await raw.download_mission()) == len(data.mission_items)  # the mission is its own type
        down = await geofence.download_geofence()
        assert len(down.polygons) == 1 and len(down.circles) == 1 and down.circles[0].fence_type == 1


def test_mavsdk_geofence_plugin_and_a_qgc_plan_with_fence_and_rally(procs, tmp_path):
    plan = tmp_path / "fenced.plan"
    plan.write_text(json.dumps(_plan()))
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "2", "--duration", "300", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    asyncio.run(asyncio.wait_for(_session(up, plan), 120))
