"""Geofence and rally points for the ground station: a QGC ``.plan``'s ``geoFence`` and ``rallyPoints``, and a
plain-text areas file (this project's format), both turned into the MAVLink items a PX4 vehicle stores (mission
types FENCE and RALLY) and back.

The areas file has one area or point per line (``#`` starts a comment; latitude and longitude in degrees, lengths
in metres, altitudes above home)::

    polygon inclusion 47.39820 8.54530  47.39820 8.54590  47.39730 8.54590   # 3 or more lat lon pairs
    polygon exclusion 47.39770 8.54555  47.39775 8.54565  47.39765 8.54565
    circle inclusion 47.397742 8.545594 120                                  # centre lat lon, radius
    return 47.397742 8.545594 10                                             # the fence return point
    rally 47.39800 8.54600 15                                                # a rally point, altitude

Every error names the file, the line (or the .plan key) and the reason; nothing reaches the vehicle before the whole
file is read. The vehicle checks the items again as PX4 does (autopilot/common/fence.py).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.common.fence import CIRCLE_COMMANDS, INCLUSION, POLYGON_COMMANDS
from autopilot.common.mavlink_dialect import mavutil
from autopilot.common.mission import MissionItem

m = mavutil.mavlink
FENCE_FRAME = m.MAV_FRAME_GLOBAL_INT  # as QGC's GeoFenceManager sends them (the altitude is not used)
RALLY_FRAME = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT  # as QGC's RallyPointManager sends them
KEYWORDS = ("polygon", "circle", "return", "rally")
MAX_ALTITUDE = 1.0e5  # m, as the mission files (gcs/missionfile.py)


class FenceFileError(ValueError):
    def __init__(self, path: str | os.PathLike, where: str, reason: str) -> None:
        super().__init__(f"{path}:{where}: {reason}")
        self.path, self.where, self.reason = str(path), where, reason


@dataclass
class FenceRally:
    """What a file says about the fence and the rally points; None: the file says nothing (leave the vehicle's)."""

    fence: list[MissionItem] | None = None
    rally: list[MissionItem] | None = None
    notes: list[str] = field(default_factory=list)


def _latlon_error(lat: float, lon: float) -> str | None:
    if not -90.0 <= lat <= 90.0:
        return f"latitude {lat:g} is not in [-90, 90] degrees"
    if not -180.0 <= lon <= 180.0:
        return f"longitude {lon:g} is not in [-180, 180] degrees"
    return None


def _item(seq: int, frame: int, command: int, p1: float, lat: float, lon: float, z: float, mtype: int) -> MissionItem:
    return MissionItem(seq, frame, command, 0, 1, p1, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), z, mtype)


class _Builder:
    def __init__(self, path: str | os.PathLike) -> None:
        self.path = path
        self.fence: list[MissionItem] = []
        self.rally: list[MissionItem] = []

    def _check(self, where: str, lat: float, lon: float, z: float = 0.0) -> None:
        why = _latlon_error(lat, lon)
        if why is None and not abs(z) <= MAX_ALTITUDE:
            why = f"altitude {z:g} m is not finite or beyond ±{MAX_ALTITUDE:g} m"
        if why is not None:
            raise FenceFileError(self.path, where, why)

    def polygon(self, where: str, inclusion: bool, vertices: list[tuple[float, float]]) -> None:
        if len(vertices) < 3:
            raise FenceFileError(self.path, where, f"a polygon needs 3 or more vertices, not {len(vertices)}")
        cmd = POLYGON_COMMANDS[0 if inclusion else 1]
        for lat, lon in vertices:
            self._check(where, lat, lon)
        for lat, lon in vertices:
            self.fence.append(_item(len(self.fence), FENCE_FRAME, cmd, float(len(vertices)), lat, lon, 0.0, 1))

    def circle(self, where: str, inclusion: bool, lat: float, lon: float, radius: float) -> None:
        self._check(where, lat, lon)
        if not (math.isfinite(radius) and radius > 0):
            raise FenceFileError(self.path, where, f"radius {radius:g} m is not a positive number")
        cmd = CIRCLE_COMMANDS[0 if inclusion else 1]
        self.fence.append(_item(len(self.fence), FENCE_FRAME, cmd, radius, lat, lon, 0.0, 1))

    def ret(self, where: str, lat: float, lon: float, alt: float) -> None:
        self._check(where, lat, lon, alt)
        self.fence.append(
            _item(
                len(self.fence),
                m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                m.MAV_CMD_NAV_FENCE_RETURN_POINT,
                0.0,
                lat,
                lon,
                alt,
                1,
            )
        )

    def rally_point(self, where: str, lat: float, lon: float, alt: float) -> None:
        self._check(where, lat, lon, alt)
        self.rally.append(_item(len(self.rally), RALLY_FRAME, m.MAV_CMD_NAV_RALLY_POINT, 0.0, lat, lon, alt, 2))


def is_areas_file(text: str) -> bool:
    for raw in text.splitlines():
        s = raw.split("#", 1)[0].strip()
        if s:
            return s.split()[0].lower() in KEYWORDS
    return False


def _numbers(path: str | os.PathLike, where: str, words: list[str]) -> list[float]:
    try:
        return [float(w) for w in words]
    except ValueError:
        raise FenceFileError(path, where, f"not a number in {' '.join(words)!r}") from None


def _kind(path: str | os.PathLike, where: str, word: str) -> bool:
    if word not in ("inclusion", "exclusion"):
        raise FenceFileError(path, where, f"expected inclusion or exclusion, not {word!r}")
    return word == "inclusion"


def load_areas(path: str | os.PathLike) -> FenceRally:
    """The fence and rally points of an areas file (module docstring); a kind the file never mentions is None."""
    b = _Builder(path)
    seen_fence = seen_rally = False
    for n, raw in enumerate(Path(path).read_text(errors="replace").splitlines(), 1):
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        where, key = str(n), words[0].lower()
        if key == "polygon":
            if len(words) < 2:
                raise FenceFileError(path, where, "polygon needs inclusion or exclusion, then lat lon pairs")
            inclusion = _kind(path, where, words[1].lower())
            v = _numbers(path, where, words[2:])
            if len(v) % 2:
                raise FenceFileError(path, where, f"{len(v)} numbers are not lat lon pairs")
            b.polygon(where, inclusion, list(zip(v[0::2], v[1::2])))
            seen_fence = True
        elif key == "circle":
            if len(words) != 5:
                raise FenceFileError(path, where, "circle needs inclusion or exclusion, lat lon radius")
            inclusion = _kind(path, where, words[1].lower())
            lat, lon, radius = _numbers(path, where, words[2:])
            b.circle(where, inclusion, lat, lon, radius)
            seen_fence = True
        elif key in ("return", "rally"):
            if len(words) != 4:
                raise FenceFileError(path, where, f"{key} needs lat lon altitude")
            lat, lon, alt = _numbers(path, where, words[1:])
            if key == "return":
                b.ret(where, lat, lon, alt)
                seen_fence = True
            else:
                b.rally_point(where, lat, lon, alt)
                seen_rally = True
        else:
            raise FenceFileError(path, where, f"unknown line {key!r} (one of {', '.join(KEYWORDS)})")
    return FenceRally(b.fence if seen_fence else None, b.rally if seen_rally else None)


def from_plan(path: str | os.PathLike, data: dict[str, Any]) -> FenceRally:
    """A .plan's ``geoFence`` and ``rallyPoints`` (QGC writes both, empty when unused: then they clear)."""
    b = _Builder(path)
    out = FenceRally()
    gf = data.get("geoFence")
    if gf is not None:
        if not isinstance(gf, dict):
            raise FenceFileError(path, "geoFence", "must be an object")
        where = "geoFence"
        try:
            for i, poly in enumerate(gf.get("polygons", [])):
                where = f"geoFence.polygons[{i}]"
                verts = [(float(p[0]), float(p[1])) for p in poly["polygon"]]
                b.polygon(where, bool(poly.get("inclusion", True)), verts)
            for i, c in enumerate(gf.get("circles", [])):
                where = f"geoFence.circles[{i}]"
                lat, lon = (float(v) for v in c["circle"]["center"])
                b.circle(where, bool(c.get("inclusion", True)), lat, lon, float(c["circle"]["radius"]))
            ret = gf.get("breachReturn")
            if ret is not None:
                where = "geoFence.breachReturn"
                b.ret(where, float(ret[0]), float(ret[1]), float(ret[2]))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, FenceFileError):
                raise
            raise FenceFileError(path, where, f"bad area: {exc}") from None
        out.fence = b.fence
    rp = data.get("rallyPoints")
    if rp is not None:
        if not isinstance(rp, dict):
            raise FenceFileError(path, "rallyPoints", "must be an object")
        for i, p in enumerate(rp.get("points", [])):
            where = f"rallyPoints.points[{i}]"
            try:
                lat, lon, alt = (float(v) for v in p)
            except (TypeError, ValueError):
                raise FenceFileError(path, where, "a point is [lat, lon, altitude]") from None
            b.rally_point(where, lat, lon, alt)
        out.rally = b.rally
    return out


def _latlon(it: MissionItem) -> tuple[float, float]:
    return it.x * 1e-7, it.y * 1e-7


def to_plan(fence: list[MissionItem], rally: list[MissionItem]) -> dict[str, Any]:
    """The ``geoFence`` and ``rallyPoints`` values of a .plan for downloaded items."""
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    gf: dict[str, Any] = {"version": 2, "circles": circles, "polygons": polygons}
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in POLYGON_COMMANDS:
            n = max(1, int(it.param1 + 0.5))
            verts = [list(_latlon(v)) for v in fence[i : i + n]]
            polygons.append({"inclusion": it.command in INCLUSION, "polygon": verts, "version": 1})
            i += n
            continue
        if it.command in CIRCLE_COMMANDS:
            circles.append(
                {
                    "circle": {"center": list(_latlon(it)), "radius": it.param1},
                    "inclusion": it.command in INCLUSION,
                    "version": 1,
                }
            )
        elif it.command == m.MAV_CMD_NAV_FENCE_RETURN_POINT:
            gf["breachReturn"] = [*_latlon(it), it.z]
        i += 1
    return {"geoFence": gf, "rallyPoints": {"version": 2, "points": [[*_latlon(r), r.z] for r in rally]}}


def save_areas(path: str | os.PathLike, fence: list[MissionItem], rally: list[MissionItem]) -> None:
    """Write downloaded items as an areas file (the module docstring's format)."""
    lines = ["# geofence and rally points (python -m gcs mission download --format areas)"]
    plan = to_plan(fence, rally)
    gf = plan["geoFence"]
    for poly in gf["polygons"]:
        pairs = "  ".join(f"{lat:.7f} {lon:.7f}" for lat, lon in poly["polygon"])
        lines.append(f"polygon {'inclusion' if poly['inclusion'] else 'exclusion'} {pairs}")
    for c in gf["circles"]:
        lat, lon = c["circle"]["center"]
        lines.append(
            f"circle {'inclusion' if c['inclusion'] else 'exclusion'} {lat:.7f} {lon:.7f} {c['circle']['radius']:g}"
        )
    if "breachReturn" in gf:
        lat, lon, alt = gf["breachReturn"]
        lines.append(f"return {lat:.7f} {lon:.7f} {alt:g}")
    for lat, lon, alt in plan["rallyPoints"]["points"]:
        lines.append(f"rally {lat:.7f} {lon:.7f} {alt:g}")
    Path(path).write_text("\n".join(lines) + "\n")
