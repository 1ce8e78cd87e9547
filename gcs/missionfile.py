"""Mission files for the ground station: QGC WPL 110 text, QGC ``.plan`` JSON, and local ``x, y, z, heading``
rows (ENU, the paper's format; converted to GLOBAL_RELATIVE_ALT_INT with the vehicle's home). A .plan's
``geoFence`` and ``rallyPoints``, and the plain-text areas file for them, are read in gcs/fencefile.py
(:func:`load_fence_rally`).

WPL files are read and written with pymavlink's ``mavwp`` (the format MAVProxy and Mission Planner use): row 0
is the home row, dropped on upload and written from HOME_POSITION on download. Every error names the file, the
line (or item) and the reason.

Items whose command flies to a position (:data:`POSITION_COMMANDS`) must carry one: a NaN, infinite or
out-of-range latitude (|lat| > 90°), longitude (|lon| > 180°), local x/y or altitude is refused, since the
MAVLink integers would silently turn it into 0 (the equator, or "here"). As on the vehicle
(autopilot/common/mission.py ``validate``, autopilot/mission.py): 0/0 in a global frame means "here" and is
accepted; a LAND item may have a NaN altitude and a NaN latitude *and* longitude (land where it is; sent as
0/0). The home row of a WPL file is not checked (it is dropped on upload).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

from autopilot.common.geo import GeoPoint, ned_to_geodetic
from autopilot.common.mavlink_dialect import mavutil, mavwp
from autopilot.common.mission import GLOBAL_FRAMES, MissionItem
from autopilot.common.rotations import wrap_pi
from autopilot.common.scenario_file import ConfigError, parse_rows
from gcs import fencefile

m = mavutil.mavlink
# Commands whose param5/6/7 (x, y, z) are a position (MAVLink common.xml).
POSITION_COMMANDS = (
    m.MAV_CMD_NAV_WAYPOINT,
    m.MAV_CMD_NAV_LOITER_UNLIM,
    m.MAV_CMD_NAV_LOITER_TURNS,
    m.MAV_CMD_NAV_LOITER_TIME,
    m.MAV_CMD_NAV_LAND,
    m.MAV_CMD_NAV_TAKEOFF,
    m.MAV_CMD_NAV_LOITER_TO_ALT,
    m.MAV_CMD_NAV_SPLINE_WAYPOINT,
    m.MAV_CMD_NAV_VTOL_TAKEOFF,
    m.MAV_CMD_NAV_VTOL_LAND,
    m.MAV_CMD_NAV_PAYLOAD_PLACE,
    m.MAV_CMD_DO_SET_ROI_LOCATION,
)
MAX_ALTITUDE = 1.0e5  # m, |z| beyond is absurd in any frame (the estimator's plausibility limit for GPS altitude)
MAX_LOCAL = 1.0e5  # m, |x|, |y| beyond is absurd in a local frame (and overflows x 1e4 in MISSION_ITEM_INT)


class MissionFileError(ValueError):
    def __init__(self, path: str | os.PathLike, where: str, reason: str) -> None:
        super().__init__(f"{path}:{where}: {reason}")
        self.path, self.where, self.reason = str(path), where, reason


def resolve(path: str | os.PathLike) -> Path:
    """``path`` itself, or a mission shipped with the package when ``path`` is its name (``paper``, ``box-land``)."""
    p = Path(path)
    builtin = MISSIONS / f"{path}.txt"
    if not p.exists() and os.sep not in str(path) and builtin.exists():
        return builtin
    return p


def builtin_names() -> list[str]:
    return sorted(f.stem for f in MISSIONS.glob("*.txt"))


def detect_name(path: str | os.PathLike) -> str:
    """Like :func:`detect`, also for the names of the built-in missions."""
    return detect(resolve(path))


def detect(path: str | os.PathLike) -> str:
    """'wpl', 'plan', 'areas' (fence and rally, gcs/fencefile.py) or 'rows', from the content (not the name)."""
    try:
        text = Path(path).read_text(errors="replace")
    except OSError as exc:
        raise MissionFileError(path, "0", f"cannot read: {exc.strerror}") from None
    head = text.lstrip()[:200]
    if head.startswith("QGC WPL"):
        return "wpl"
    if head.startswith("{"):
        return "plan"
    if fencefile.is_areas_file(text):
        return "areas"
    return "rows"


def position_error(frame: int, command: int, x: float, y: float, z: float) -> str | None:
    """Why the position of one item is unusable (see the module docstring), or None."""
    if command not in POSITION_COMMANDS:
        return None
    land = command == m.MAV_CMD_NAV_LAND
    if not (land and math.isnan(x) and math.isnan(y)):  # LAND at NaN/NaN: where it is
        if frame in GLOBAL_FRAMES:
            if not -90.0 <= x <= 90.0:
                return f"latitude {x:g} is not in [-90, 90] degrees"
            if not -180.0 <= y <= 180.0:
                return f"longitude {y:g} is not in [-180, 180] degrees"
        else:
            for name, v in (("x", x), ("y", y)):
                if not abs(v) <= MAX_LOCAL:
                    return f"{name} {v:g} m is not finite or beyond ±{MAX_LOCAL:g} m"
    if not (land and math.isnan(z)) and not abs(z) <= MAX_ALTITUDE:  # LAND at NaN altitude: where it is
        return f"altitude {z:g} m is not finite or beyond ±{MAX_ALTITUDE:g} m"
    return None


def _item(seq, frame, command, p1, p2, p3, p4, x, y, z, autocontinue=1) -> MissionItem:
    scale = 1e7 if frame in GLOBAL_FRAMES else 1e4
    xi = round(x * scale) if math.isfinite(x) else 0
    yi = round(y * scale) if math.isfinite(y) else 0
    return MissionItem(seq, frame, command, int(seq == 0), autocontinue, p1, p2, p3, p4, xi, yi, z)


MISSIONS = Path(__file__).parent / "missions"  # the missions shipped with the package, by name


def load(path: str | os.PathLike, home: GeoPoint | None = None) -> list[MissionItem]:
    """Mission items (seq from 0) from any supported file, or a built-in one by name; local rows need ``home``."""
    path = resolve(path)
    kind = detect(path)
    if kind == "wpl":
        return load_wpl(path)
    if kind == "plan":
        return load_plan(path)
    if kind == "areas":
        return []  # fence and rally only: load_fence_rally
    if home is None:
        raise MissionFileError(path, "0", "a local x, y, z, heading file needs the vehicle's home position")
    return load_rows(path, home)


def load_fence_rally(path: str | os.PathLike) -> fencefile.FenceRally:
    """The fence and rally points a file carries: a .plan's ``geoFence`` / ``rallyPoints``, an areas file's lines;
    None for a kind the file does not carry (WPL and local rows carry neither)."""
    path = resolve(path)
    kind = detect(path)
    try:
        if kind == "areas":
            return fencefile.load_areas(path)
        if kind == "plan":
            return fencefile.from_plan(path, _read_plan(path))
    except fencefile.FenceFileError as exc:
        raise MissionFileError(exc.path, exc.where, exc.reason) from None
    return fencefile.FenceRally()


def _read_plan(path: str | os.PathLike) -> dict:
    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise MissionFileError(path, str(exc.lineno), f"not valid JSON: {exc.msg}") from None
    if not isinstance(data, dict) or data.get("fileType") != "Plan":
        raise MissionFileError(path, "1", 'not a QGC plan (fileType must be "Plan")')
    return data


def load_wpl(path: str | os.PathLike) -> list[MissionItem]:
    text = Path(path).read_text(errors="replace").splitlines()
    # pymavlink's reader reports no line numbers: check the rows first so the user is told which line is wrong.
    home_row = True
    for n, line in enumerate(text[1:], 2):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = s.split()
        if len(fields) != 12:
            raise MissionFileError(path, str(n), f"expected 12 values, got {len(fields)}")
        try:
            ints = [int(fields[i]) for i in (0, 1, 2, 3, 11)]
            floats = [float(fields[i]) for i in range(4, 11)]
        except ValueError:
            raise MissionFileError(path, str(n), f"not a number in {s!r}") from None
        why = None if home_row else position_error(ints[2], ints[3], *floats[4:7])
        if why is not None:
            raise MissionFileError(path, str(n), why)
        home_row = False
    loader = mavwp.MAVWPLoader()
    try:
        loader.load(str(path))
    except (mavwp.MAVWPError, ValueError) as exc:
        raise MissionFileError(path, "1", str(exc)) from None
    wps = [loader.wp(i) for i in range(loader.count())]
    wps = wps[1:]  # row 0 is the home row (ArduPilot/MAVProxy convention); PX4-style vehicles do not store it
    return [
        _item(i, w.frame, w.command, w.param1, w.param2, w.param3, w.param4, w.x, w.y, w.z, w.autocontinue)
        for i, w in enumerate(wps)
    ]


def save_wpl(path: str | os.PathLike, items: list[MissionItem], home: GeoPoint) -> None:
    loader = mavwp.MAVWPLoader()
    loader.add(
        m.MAVLink_mission_item_message(
            1, 1, 0, m.MAV_FRAME_GLOBAL, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, home.lat, home.lon, home.alt
        )
    )
    for it in items:
        scale = 1e-7 if it.frame in GLOBAL_FRAMES else 1e-4
        loader.add(
            m.MAVLink_mission_item_message(
                1,
                1,
                it.seq + 1,
                it.frame,
                it.command,
                0,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x * scale,
                it.y * scale,
                it.z,
            )
        )
    loader.save(str(path))


def load_plan(path: str | os.PathLike) -> list[MissionItem]:
    data = _read_plan(path)
    items = data.get("mission", {}).get("items", [])
    out: list[MissionItem] = []
    for i, it in enumerate(items):
        where = f"mission.items[{i}]"
        if it.get("type") != "SimpleItem":
            raise MissionFileError(path, where, f"unsupported item type {it.get('type')!r} (only SimpleItem)")
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(path, where, "params must be a list of 7 numbers")
        try:
            p = [math.nan if v is None else float(v) for v in params]
            why = position_error(int(it["frame"]), int(it["command"]), p[4], p[5], p[6])
            if why is not None:
                raise MissionFileError(path, where, why)
            out.append(
                _item(
                    len(out),
                    int(it["frame"]),
                    int(it["command"]),
                    p[0],
                    p[1],
                    p[2],
                    p[3],
                    p[4],
                    p[5],
                    p[6],
                    autocontinue=int(bool(it.get("autoContinue", True))),
                )
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MissionFileError(path, where, f"bad item: {exc}") from None
    return out


def save_plan(
    path: str | os.PathLike,
    items: list[MissionItem],
    home: GeoPoint,
    fence: Sequence[MissionItem] = (),
    rally: Sequence[MissionItem] = (),
) -> None:
    def p(v: float):
        return None if math.isnan(v) else v

    plan_items = []
    for it in items:
        scale = 1e-7 if it.frame in GLOBAL_FRAMES else 1e-4
        plan_items.append(
            {
                "type": "SimpleItem",
                "autoContinue": bool(it.autocontinue),
                "command": it.command,
                "doJumpId": it.seq + 1,
                "frame": it.frame,
                "params": [p(it.param1), p(it.param2), p(it.param3), p(it.param4), it.x * scale, it.y * scale, p(it.z)],
            }
        )
    doc = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "asmc-sitl gcs",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "cruiseSpeed": 5,
            "hoverSpeed": 5,
            "items": plan_items,
            "plannedHomePosition": [home.lat, home.lon, home.alt],
        },
        **fencefile.to_plan(list(fence), list(rally)),
    }
    Path(path).write_text(json.dumps(doc, indent=2) + "\n")


def load_rows(path: str | os.PathLike, home: GeoPoint) -> list[MissionItem]:
    """Paper-style ENU rows → NAV_WAYPOINT items in GLOBAL_RELATIVE_ALT_INT (yaw as NED degrees)."""
    text = Path(path).read_text(errors="replace")
    try:
        rows = parse_rows(text, str(path))
    except ConfigError as exc:
        where, _, reason = str(exc).partition(": ")
        line = where.rsplit(":", 1)[-1] if ":" in where else "0"
        raise MissionFileError(path, line, reason or str(exc)) from None
    # The line of each row, counted as parse_rows counts them (comments and blank lines skipped).
    lines = [n for n, raw in enumerate(text.splitlines(), 1) if raw.split("#", 1)[0].strip()]
    out = []
    for i, (x, y, z, heading) in enumerate(rows):
        why = position_error(m.MAV_FRAME_LOCAL_ENU, m.MAV_CMD_NAV_WAYPOINT, x, y, z)
        g = ned_to_geodetic(home, y, x, -z)
        why = why or position_error(m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, g.lat, g.lon, z)
        if why is not None:
            raise MissionFileError(path, str(lines[i]), why)
        yaw = math.degrees(wrap_pi(math.pi / 2.0 - heading))
        out.append(
            _item(i, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_WAYPOINT, 0.0, 0.5, 0.0, yaw, g.lat, g.lon, z)
        )
    return out
