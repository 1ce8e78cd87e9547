"""Flight metrics for ``summary.json``, computed from a flight log."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from autopilot.common.simlink.messages import FLAG_ARMED, FLAG_FINISHED


def quat_angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between two attitude series (rad): the angle of D̃ = D̄ Dᵀ."""
    d = np.abs(np.sum(q1 * q2, axis=1)) / (np.linalg.norm(q1, axis=1) * np.linalg.norm(q2, axis=1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def _rms_max_deg(angle: np.ndarray) -> dict[str, float]:
    if angle.size == 0:
        return {"rms": math.nan, "max": math.nan}
    deg = np.degrees(angle)
    return {"rms": float(np.sqrt(np.mean(deg**2))), "max": float(np.max(deg))}


def waypoint_events(log: Mapping[str, np.ndarray], n_waypoints: int) -> list[dict[str, Any]]:
    """When each waypoint was accepted: the first sample at which the active index passed it."""
    wp, t = log["waypoint"], log["t"]
    out = []
    for i in range(n_waypoints):
        idx = np.nonzero(wp > i)[0]
        out.append({"index": i, "reached_at_s": float(t[idx[0]]) if idx.size else None})
    return out


def summarize(
    log: Mapping[str, np.ndarray],
    *,
    scenario: str,
    controller: str,
    n_waypoints: int,
    wall_seconds: float,
    settle_time: float = 2.0,
) -> dict[str, Any]:
    t = log["t"]
    sim_seconds = round(float(t[-1] + (t[1] - t[0])), 9) if t.size > 1 else 0.0
    after = t >= settle_time
    armed = np.isfinite(log["q_ref"]).all(axis=1)
    mask = after & armed
    Ka = log["Ka"]
    torque = log["torque"]
    finite_ka = np.isfinite(Ka).all(axis=1)
    # the last gains flown while armed: a GCS-flown mission ends disarmed, where the gains are reset
    flown = finite_ka & ((log["flags"] & FLAG_ARMED) != 0)
    ka_final = Ka[flown][-1].tolist() if flown.any() else (Ka[-1].tolist() if finite_ka[-1] else None)
    ka_monotone = bool(np.all(np.diff(Ka[flown if flown.any() else finite_ka], axis=0) >= 0.0)) if (
        finite_ka.any()) else None  # fmt: skip
    tv = float(np.nansum(np.abs(np.diff(torque, axis=0))) / sim_seconds) if sim_seconds > 0 else math.nan
    cmd = log["motor_cmd"]
    rotors_ok = bool(np.all(np.isfinite(cmd)) and np.all((cmd >= 0) & (cmd <= 1)))
    events = waypoint_events(log, n_waypoints)
    return {
        "scenario": scenario,
        "controller": controller,
        "sim_seconds": sim_seconds,
        "wall_seconds": wall_seconds,
        "real_time_factor": sim_seconds / wall_seconds if wall_seconds > 0 else None,
        "waypoints": events,
        "all_waypoints_reached": bool(n_waypoints == 0 or np.any(log["flags"] & FLAG_FINISHED)),
        "final_position": _enu(log["position"][-1]).tolist(),
        "final_position_frame": "ENU",
        "attitude_error_deg": _rms_max_deg(quat_angle(log["q"][mask], log["q_ref"][mask])),
        "attitude_error_vs_raw_command_deg": _rms_max_deg(quat_angle(log["q"][mask], log["q_cmd"][mask])),
        "attitude_error_window_s": [settle_time, sim_seconds],
        "ka_final": ka_final,
        "ka_monotone": ka_monotone,
        "torque_total_variation": tv,
        "max_tilt_deg": float(np.degrees(np.max(_tilt(log["q"])))) if t.size else math.nan,
        "rotor_commands_valid": rotors_ok,
        "saturated_fraction": float(np.mean((log["flags"] & 4) != 0)) if t.size else 0.0,
    }


def _enu(ned: np.ndarray) -> np.ndarray:
    return np.array([ned[1], ned[0], -ned[2]])


def _tilt(q: np.ndarray) -> np.ndarray:
    # Angle between body z and world z: D33 = 1 − 2 (x² + y²).
    return np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0))
