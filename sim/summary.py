"""Flight metrics for ``summary.json``, computed from a flight log."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from autopilot.common.simlink.messages import FLAG_ARMED, FLAG_FINISHED


def quat_angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between two attitude series (rad): the angle of D̃ = D̄ Dᵀ."""
    d = np.abs(np.sum(q1 * q2, axis=1)) / (np.linalg.norm(q1, axis=1) * np.linalg.norm(q2, axis=1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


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
    """The metrics of a whole flight log held as arrays."""
    return summarize_blocks(
        [log],
        scenario=scenario,
        controller=controller,
        n_waypoints=n_waypoints,
        wall_seconds=wall_seconds,
        settle_time=settle_time,
    )


def summarize_blocks(
    blocks: Iterable[Mapping[str, np.ndarray]],
    *,
    scenario: str,
    controller: str,
    n_waypoints: int,
    wall_seconds: float,
    settle_time: float = 2.0,
) -> dict[str, Any]:
    """The metrics of a flight log given as consecutive blocks of rows (``FlightLog.blocks()``): the whole flight,
    with one block in memory at a time. One block gives exactly what the array formulas give; several differ
    from it only by the order of floating-point sums."""
    metrics = FlightMetrics(n_waypoints, settle_time)
    for block in blocks:
        metrics.update(block)
    return metrics.result(scenario=scenario, controller=controller, wall_seconds=wall_seconds)


class FlightMetrics:
    """Running aggregates of the summary metrics, fed with consecutive blocks of a flight log (at least one row
    in all). Whatever needs a neighbour across a block boundary (differences, monotonicity) keeps the last row."""

    def __init__(self, n_waypoints: int, settle_time: float = 2.0) -> None:
        self.n_waypoints = n_waypoints
        self.settle_time = settle_time
        self.rows = 0
        self._t: list[float] = []  # the first two sample times (the period)
        self._t_last = math.nan
        self._reached: list[float | None] = [None] * n_waypoints
        self._finished = False
        self._err = [0.0, 0, -math.inf]  # Σ deg², n, max: attitude error against the shaped command
        self._err_raw = [0.0, 0, -math.inf]  # the same against the raw command
        self._ka_flown: np.ndarray | None = None  # the last gains flown while armed
        self._ka_last: np.ndarray | None = None  # the last row's gains
        self._mono_flown, self._prev_flown = True, _NO_ROW  # monotone over the armed rows with finite gains
        self._mono_finite, self._prev_finite = True, _NO_ROW  # monotone over all rows with finite gains
        self._any_finite_ka = False
        self._tv = 0.0  # Σ |Δ torque|
        self._torque_last: np.ndarray | None = None
        self._rotors_ok = True
        self._max_tilt = -math.inf
        self._saturated = 0
        self._final_position: np.ndarray | None = None

    def update(self, log: Mapping[str, np.ndarray]) -> None:
        t = log["t"]
        n = t.size
        if n == 0:
            return
        self.rows += n
        self._t.extend(float(x) for x in t[: 2 - len(self._t)])
        self._t_last = float(t[-1])
        flags, wp = log["flags"], log["waypoint"]
        for i in range(self.n_waypoints):
            if self._reached[i] is None:
                idx = np.nonzero(wp > i)[0]
                self._reached[i] = float(t[idx[0]]) if idx.size else None
        self._finished = self._finished or bool(np.any(flags & FLAG_FINISHED))
        q, q_ref = log["q"], log["q_ref"]
        mask = (t >= self.settle_time) & np.isfinite(q_ref).all(axis=1)
        _accumulate(self._err, np.degrees(quat_angle(q[mask], q_ref[mask])))
        _accumulate(self._err_raw, np.degrees(quat_angle(q[mask], log["q_cmd"][mask])))
        Ka = log["Ka"]
        finite_ka = np.isfinite(Ka).all(axis=1)
        flown = finite_ka & ((flags & FLAG_ARMED) != 0)
        self._ka_last = Ka[-1].copy() if finite_ka[-1] else None
        self._any_finite_ka = self._any_finite_ka or bool(finite_ka.any())
        if flown.any():
            self._ka_flown = Ka[flown][-1].copy()
        self._mono_flown, self._prev_flown = _monotone(self._mono_flown, self._prev_flown, Ka[flown])
        self._mono_finite, self._prev_finite = _monotone(self._mono_finite, self._prev_finite, Ka[finite_ka])
        torque = log["torque"]
        if self._torque_last is not None:
            torque = np.concatenate([self._torque_last[None, :], torque])
        self._tv += float(np.nansum(np.abs(np.diff(torque, axis=0))))
        self._torque_last = torque[-1].copy()
        cmd = log["motor_cmd"]
        self._rotors_ok = self._rotors_ok and bool(np.all(np.isfinite(cmd)) and np.all((cmd >= 0) & (cmd <= 1)))
        self._max_tilt = float(np.maximum(self._max_tilt, np.max(_tilt(log["q"]))))  # NaN stays NaN, as np.max
        self._saturated += int(np.count_nonzero(flags & 4))
        self._final_position = log["position"][-1].copy()

    def result(self, *, scenario: str, controller: str, wall_seconds: float) -> dict[str, Any]:
        t = self._t
        sim_seconds = round(self._t_last + (t[1] - t[0]), 9) if len(t) > 1 else 0.0
        flown = self._ka_flown is not None
        ka_final = self._ka_flown if flown else self._ka_last
        ka_monotone = (self._mono_flown if flown else self._mono_finite) if self._any_finite_ka else None
        assert self._final_position is not None, "a summary needs at least one row"
        return {
            "scenario": scenario,
            "controller": controller,
            "sim_seconds": sim_seconds,
            "wall_seconds": wall_seconds,
            "real_time_factor": sim_seconds / wall_seconds if wall_seconds > 0 else None,
            "waypoints": [{"index": i, "reached_at_s": at} for i, at in enumerate(self._reached)],
            "all_waypoints_reached": bool(self.n_waypoints == 0 or self._finished),
            "final_position": _enu(self._final_position).tolist(),
            "final_position_frame": "ENU",
            "attitude_error_deg": _rms_max(self._err),
            "attitude_error_vs_raw_command_deg": _rms_max(self._err_raw),
            "attitude_error_window_s": [self.settle_time, sim_seconds],
            "ka_final": ka_final.tolist() if ka_final is not None else None,
            "ka_monotone": ka_monotone,
            "torque_total_variation": self._tv / sim_seconds if sim_seconds > 0 else math.nan,
            "max_tilt_deg": float(np.degrees(self._max_tilt)),
            "rotor_commands_valid": self._rotors_ok,
            "saturated_fraction": self._saturated / self.rows,
        }


def _accumulate(acc: list, deg: np.ndarray) -> None:
    if deg.size:
        acc[0] += float(np.sum(deg**2))
        acc[1] += int(deg.size)
        acc[2] = float(np.maximum(acc[2], np.max(deg)))


def _rms_max(acc: list) -> dict[str, float]:
    total, n, peak = acc
    return {"rms": math.sqrt(total / n), "max": peak} if n else {"rms": math.nan, "max": math.nan}


_NO_ROW = np.zeros((0, 3))


def _monotone(ok: bool, prev: np.ndarray, rows: np.ndarray) -> tuple[bool, np.ndarray]:
    """Whether the rows (after ``prev``, no row or the newest one seen before) never decrease, and the newest."""
    if rows.shape[0] == 0:
        return ok, prev
    rows = np.concatenate([prev.reshape(-1, rows.shape[1]), rows])
    return ok and bool(np.all(np.diff(rows, axis=0) >= 0.0)), rows[-1].copy()


def _enu(ned: np.ndarray) -> np.ndarray:
    return np.array([ned[1], ned[0], -ned[2]])


def _tilt(q: np.ndarray) -> np.ndarray:
    # Angle between body z and world z: D33 = 1 − 2 (x² + y²).
    return np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0))
