"""The seed paper's Fig. 2 from a flight record: a MAVLink telemetry log (``.tlog``), a PX4 flight log (``.ulg``,
the vehicle's own, read with pyulog: :func:`ulog_arrays`), a simulator run log (``log.npz``) or a report directory
holding one of them.

:func:`tlog_arrays` turns a tlog into the arrays :func:`sim.figure.write_figure` draws (keys of
:data:`sim.flightlog.SCHEMA`), on one time axis taken from the vehicle's own time stamps (``time_boot_ms`` /
``time_usec``, seconds since its boot), not from the tlog's wall-clock stamps:

=================  ==========================================================================
``t``              ATTITUDE_QUATERNION times (ATTITUDE when the vehicle sends no quaternion)
``q``              ATTITUDE_QUATERNION q1..q4 (scalar first), else ATTITUDE roll/pitch/yaw (ZYX)
``q_ref``          ATTITUDE_TARGET.q
``position``       LOCAL_POSITION_NED x, y, z (``velocity``: vx, vy, vz)
``Ka``             DEBUG_VECT ``ASMC_KA`` x, y, z
``torque``         DEBUG_VECT ``ASMC_TQ``
``s``              DEBUG_VECT ``ASMC_S``
``waypoints_enu``  the mission (MISSION_ITEM_INT in global frames) about HOME_POSITION, as ENU rows
=================  ==========================================================================

Every series but ``t``/``q`` is sampled onto ``t`` by zero-order hold (the newest message at or before each
attitude sample; NaN before the first one) and is left out when the tlog holds none of its messages.
"""

from __future__ import annotations

import importlib.util
import math
import os
import struct
import zipfile
from pathlib import Path

import numpy as np

from autopilot.common import asmc_debug, fields
from autopilot.common.geo import GeoPoint, geodetic_to_ned
from autopilot.common.mavlink_dialect import mavutil
from autopilot.common.mission import GLOBAL_FRAMES, RELATIVE_FRAMES
from autopilot.common.vehicle_status import autopilot_heartbeat
from gcs.missionfile import POSITION_COMMANDS
from sim.figure import write_figure

m = mavutil.mavlink

# What a ground station asks for (SET_MESSAGE_INTERVAL, Hz) when it records for this figure: the defaults of a
# GCS link (ATTITUDE_TARGET at 2 Hz, LOCAL_POSITION_NED at 1 Hz) make the reference look late and the climb a
# staircase.
PLOT_STREAMS = {
    m.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    m.MAVLINK_MSG_ID_ATTITUDE_TARGET: 50.0,
    m.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 25.0,
    m.MAVLINK_MSG_ID_DEBUG_VECT: 50.0,
}
_TYPES = [
    "HEARTBEAT",
    "ATTITUDE_QUATERNION",
    "ATTITUDE",
    "ATTITUDE_TARGET",
    "LOCAL_POSITION_NED",
    "DEBUG_VECT",
    "HOME_POSITION",
    "MISSION_COUNT",
    "MISSION_ITEM_INT",
]
_S, _KA, _, _TQ = asmc_debug.NAMES  # the vehicle's DEBUG_VECT names (the Gibbs vector is not drawn)
_DEBUG_KEYS = {_KA: "Ka", _TQ: "torque", _S: "s"}
_YAW_COMMANDS = (m.MAV_CMD_NAV_WAYPOINT, m.MAV_CMD_NAV_LAND)  # param4 is the yaw (deg, NED)


class PlotError(ValueError):
    """A flight record that cannot be plotted; the message names the file and the reason."""


def _euler_to_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """ZYX (MAVLink) Euler angles → scalar-first quaternions (N, 4)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )


def _series(rows: list[tuple]) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) sorted by time (stable, so equal stamps keep their arrival order)."""
    ts = np.array([r[0] for r in rows], dtype=float)
    vals = np.array([r[1:] for r in rows], dtype=float).reshape(len(rows), -1)
    order = np.argsort(ts, kind="stable")
    return ts[order], vals[order]


def _hold(t: np.ndarray, ts: np.ndarray, vals: np.ndarray) -> np.ndarray:
    """Zero-order hold of (ts, vals) onto ``t``: the newest sample at or before each time, NaN before the first."""
    idx = np.searchsorted(ts, t, side="right") - 1
    out = np.full((t.shape[0], vals.shape[1]), np.nan)
    ok = idx >= 0
    out[ok] = vals[idx[ok]]
    return out


def _read(path: Path) -> list:
    try:
        conn = mavutil.mavlogfile(str(path), robust_parsing=True)
    except OSError as exc:
        raise PlotError(f"{path}: cannot open: {exc.strerror or exc}") from None
    msgs = []
    try:
        while True:
            msg = conn.recv_match(type=_TYPES, blocking=False)
            if msg is None:
                break
            msgs.append(msg)
    except (OSError, ValueError, struct.error, m.MAVError) as exc:
        raise PlotError(f"{path}: not a readable MAVLink telemetry log: {exc}") from None
    finally:
        conn.close()
    return msgs


def _mission(msgs: list, sysid: int) -> list | None:
    """The last complete mission transfer (download from, or upload to, ``sysid``), or None."""
    best = None
    current: dict[int, object] | None = None
    expected: int | None = None
    for msg in msgs:
        kind = msg.get_type()
        if kind not in ("MISSION_COUNT", "MISSION_ITEM_INT") or getattr(msg, "mission_type", 0) != 0:
            continue
        if msg.get_srcSystem() != sysid and msg.target_system != sysid:
            continue
        if kind == "MISSION_COUNT":
            current, expected = {}, msg.count
            if expected == 0:
                best = []
            continue
        if current is None:
            current, expected = {}, None
        current[msg.seq] = msg
        if expected is not None and all(i in current for i in range(expected)):
            best = [current[i] for i in range(expected)]
    if best is None and current and all(i in current for i in range(len(current))):
        best = [current[i] for i in range(len(current))]  # a transfer without its MISSION_COUNT in the log
    return best


def _waypoints_enu(items: list, home: GeoPoint) -> np.ndarray | None:
    rows: list[tuple[float, float, float, float]] = []
    east, north = 0.0, 0.0  # a 0/0 position means "here": the previous point, home at first
    for it in items:
        if it.command not in POSITION_COMMANDS or it.frame not in GLOBAL_FRAMES:
            continue
        if not (it.x == 0 and it.y == 0):
            north, east, _ = geodetic_to_ned(home, GeoPoint(it.x * 1e-7, it.y * 1e-7, home.alt))
        if math.isfinite(it.z):
            up = it.z if it.frame in RELATIVE_FRAMES else it.z - home.alt
        elif it.command == m.MAV_CMD_NAV_LAND:
            up = 0.0
        else:
            continue
        heading = math.nan
        if it.command in _YAW_COMMANDS and math.isfinite(it.param4):
            h = math.pi / 2.0 - math.radians(it.param4)
            heading = math.atan2(math.sin(h), math.cos(h))
        rows.append((east, north, up, heading))
    return np.array(rows, dtype=float).reshape(-1, 4) if rows else None


def tlog_arrays(path: str | os.PathLike, sysid: int | None = None) -> dict[str, np.ndarray]:
    """Fig. 2 arrays from a MAVLink tlog, for vehicle ``sysid`` (default: the first autopilot's HEARTBEAT)."""
    path = Path(path)
    if not path.is_file():
        raise PlotError(f"{path}: no such file")
    msgs = _read(path)
    if sysid is None:
        for msg in msgs:
            if autopilot_heartbeat(msg) is not None:
                sysid = msg.get_srcSystem()
                break
        if sysid is None:
            raise PlotError(f"{path}: no vehicle messages (no HEARTBEAT from an autopilot)")
    own = [msg for msg in msgs if msg.get_srcSystem() == sysid]
    if not own:
        raise PlotError(f"{path}: no vehicle messages from system {sysid}")

    rows: dict[str, list[tuple]] = {
        k: [] for k in ("quat", "euler", "q_ref", "position", "velocity", *_DEBUG_KEYS.values())
    }
    home = None
    for msg in own:
        kind = msg.get_type()
        if kind == "ATTITUDE_QUATERNION":
            rows["quat"].append((msg.time_boot_ms * 1e-3, msg.q1, msg.q2, msg.q3, msg.q4))
        elif kind == "ATTITUDE":
            rows["euler"].append((msg.time_boot_ms * 1e-3, msg.roll, msg.pitch, msg.yaw))
        elif kind == "ATTITUDE_TARGET":
            rows["q_ref"].append((msg.time_boot_ms * 1e-3, *msg.q))
        elif kind == "LOCAL_POSITION_NED":
            rows["position"].append((msg.time_boot_ms * 1e-3, msg.x, msg.y, msg.z))
            rows["velocity"].append((msg.time_boot_ms * 1e-3, msg.vx, msg.vy, msg.vz))
        elif kind == "DEBUG_VECT":
            key = _DEBUG_KEYS.get(fields.text(msg.name))
            if key is not None:
                rows[key].append((msg.time_usec * 1e-6, msg.x, msg.y, msg.z))
        elif kind == "HOME_POSITION":
            home = GeoPoint(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)

    if rows["quat"]:
        t, q = _series(rows["quat"])
    elif rows["euler"]:
        t, e = _series(rows["euler"])
        q = _euler_to_quat(e[:, 0], e[:, 1], e[:, 2])
    else:
        raise PlotError(f"{path}: no attitude messages (ATTITUDE_QUATERNION or ATTITUDE) from system {sysid}")
    out: dict[str, np.ndarray] = {"t": t, "q": q}
    for key in ("q_ref", "position", "velocity", *_DEBUG_KEYS.values()):
        if rows[key]:
            out[key] = _hold(t, *_series(rows[key]))
    items = _mission(msgs, sysid)
    if items and home is not None:
        wps = _waypoints_enu(items, home)
        if wps is not None:
            out["waypoints_enu"] = wps
    return out


def _rate_note(t: np.ndarray) -> str:
    dt = np.diff(np.unique(np.asarray(t, dtype=float)))
    dt = dt[np.isfinite(dt) & (dt > 0)]
    if not dt.size:
        return "(from telemetry)"
    return f"(from telemetry at ~{round(1.0 / float(np.median(dt)))} Hz)"


def _npz_arrays(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise PlotError(f"{path}: not a readable run log: {exc}") from None
    if "t" not in arrays:
        raise PlotError(f"{path}: not a run log (no 't' array)")
    return arrays


# .ulg topic fields → the figure's arrays: vehicle_attitude is the time axis, the rest is held onto it
_ULOG_SERIES = {
    "q_ref": ("vehicle_attitude_setpoint", [f"q_d[{i}]" for i in range(4)]),
    "position": ("vehicle_local_position", ["x", "y", "z"]),
    "velocity": ("vehicle_local_position", ["vx", "vy", "vz"]),
    "Ka": ("asmc_status", [f"ka[{i}]" for i in range(3)]),
    "torque": ("asmc_status", [f"torque[{i}]" for i in range(3)]),
    "s": ("asmc_status", [f"s[{i}]" for i in range(3)]),
}


def ulog_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The figure's arrays from a ULog (autopilot/ulog/: PX4's topics and asmc_status), times in s since boot."""
    try:
        import pyulog
    except ImportError:
        raise PlotError(f"{path}: reading a .ulg needs pyulog (install the 'plots' extra)") from None
    try:
        u = pyulog.ULog(str(path))
    except Exception as exc:  # pyulog raises plain exceptions of every kind on a damaged file
        raise PlotError(f"{path}: not a readable ULog: {exc}") from None
    topics = {d.name: d.data for d in u.data_list if d.multi_id == 0}
    att = topics.get("vehicle_attitude")
    if att is None or not len(att["timestamp"]):
        raise PlotError(f"{path}: no vehicle_attitude in the log")
    t = att["timestamp"] / 1e6
    out = {"t": t, "q": np.stack([att[f"q[{i}]"] for i in range(4)], axis=1).astype(float)}
    for key, (topic, columns) in _ULOG_SERIES.items():
        data = topics.get(topic)
        if data is None or not all(c in data for c in columns):
            continue
        vals = np.stack([data[c] for c in columns], axis=1).astype(float)
        out[key] = _hold(t, data["timestamp"] / 1e6, vals)
    return out


def load_any(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], str | None]:
    """Arrays and a telemetry-rate note (None for a run log) from a .tlog, a .ulg, a log.npz or a report
    directory."""
    path = Path(path)
    if not path.exists():
        raise PlotError(f"{path}: no such file or directory")
    if path.is_dir():
        if (path / "log.npz").is_file():
            return _npz_arrays(path / "log.npz"), None
        tlogs = sorted(p for p in path.glob("*.tlog") if p.is_file())
        if not tlogs:
            raise PlotError(f"{path}: no log.npz or *.tlog in the directory")
        path = tlogs[0]
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return _npz_arrays(path), None
    if suffix == ".tlog":
        arrays = tlog_arrays(path)
        return arrays, _rate_note(arrays["t"])
    if suffix == ".ulg":
        arrays = ulog_arrays(path)
        return arrays, _rate_note(arrays["t"]).replace("telemetry", "the vehicle's log")
    raise PlotError(f"{path}: not a .tlog, a .ulg, a log.npz or a report directory")


def plot(path: str | os.PathLike, out_png: str | os.PathLike, title: str | None = None) -> list[str]:
    """Fig. 2 of the flight record at ``path`` into ``out_png``; returns the panel titles drawn."""
    if importlib.util.find_spec("matplotlib") is None:
        raise PlotError(f"{path}: plotting needs matplotlib (install the 'plots' extra)")
    log, note = load_any(path)
    if title is None:
        title = Path(path).stem
    return write_figure(log, out_png, title=title, telemetry_rate_note=note)


__all__ = ["PlotError", "load_any", "plot", "tlog_arrays", "ulog_arrays"]
