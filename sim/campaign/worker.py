"""One campaign flight, as a worker process runs it: :func:`sim.runner.fly`, then its metrics and its trace.

The metrics are the summary's (:mod:`sim.summary`) plus what a campaign needs from the log arrays: the final
distance to the last waypoint, the attitude error after the variation's event, and the sliding variable (its
median, rms and largest ‖s‖∞ after 2 s while armed and airborne, and the share of that time it spends within
:data:`SURFACE_BAND` of the surface). Nothing
here depends on the process or on the wall clock except ``wall_s``, so a flight's metrics are the same in any
worker.
"""

from __future__ import annotations

import gc
import math
import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np

from autopilot.common.simlink.messages import FLAG_AIRBORNE, FLAG_ARMED
from sim import runner
from sim.campaign.spec import Flight
from sim.summary import quat_angle

SETTLE_S = 2.0  # s: the summary's window for the attitude error starts here (the take-off)
# ‖s‖∞ below this counts as on the sliding surface: 5 K0 Ts, five times the band a sampled sign law with the
# paper's K0 = 0.1 holds at Ts = 0.01 s (ṡ = −Ka sign(s) moves s by Ka Ts a step)
SURFACE_BAND = 0.005
TRACE_POINTS = 3000  # at most this many samples of a flight's attitude-error trace (window maxima beyond)


@dataclass(frozen=True)
class FlightOutcome:
    index: int
    metrics: dict[str, Any] | None  # None when the flight raised
    trace: np.ndarray  # (2, n) float32: t (s) and attitude error against the shaped command (deg)
    wall_s: float
    error: str | None  # the traceback of a flight that raised


_imports_frozen = False


def fly(flight: Flight) -> FlightOutcome:
    global _imports_frozen
    if not _imports_frozen:
        # A worker's first flight: what the process imported goes out of the collector's way (a full collection
        # then walks only the flights' own objects; 4 % of a compiled flight's time here). Nothing it holds changes.
        gc.freeze()
        _imports_frozen = True
    t0 = time.perf_counter()
    try:
        result = runner.fly(flight.scenario)
        metrics, trace = flight_metrics(result.summary, result.log, flight)
    except Exception:  # a flight that raises is reported, the campaign goes on
        return FlightOutcome(
            flight.index, None, np.zeros((2, 0), np.float32), time.perf_counter() - t0, traceback.format_exc()
        )
    return FlightOutcome(flight.index, metrics, trace, time.perf_counter() - t0, None)


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def flight_metrics(summary: dict[str, Any], log: dict[str, np.ndarray], flight: Flight) -> tuple[dict, np.ndarray]:
    sc = flight.scenario
    t = log["t"]
    q_ref = log["q_ref"]
    valid = np.isfinite(q_ref).all(axis=1) & np.isfinite(log["q"]).all(axis=1)
    err = np.full(t.shape, np.nan)
    err[valid] = np.degrees(quat_angle(log["q"][valid], q_ref[valid]))
    last = np.asarray(sc.waypoints[-1][:3]) if sc.waypoints else np.zeros(3)
    final = np.asarray(summary["final_position"], dtype=float)
    att = summary["attitude_error_deg"]
    waypoints = [w["reached_at_s"] for w in summary["waypoints"]]
    ka = summary.get("ka_final")
    completed = bool(summary["all_waypoints_reached"] and summary["rotor_commands_valid"])
    m: dict[str, Any] = {
        "completed": completed,
        "attitude_error_rms_deg": _finite_or_none(att["rms"]),
        "attitude_error_max_deg": _finite_or_none(att["max"]),
        "waypoint_times_s": waypoints,
        "mission_time_s": waypoints[-1] if waypoints else None,  # when the last waypoint was accepted
        "final_error_m": _finite_or_none(float(np.linalg.norm(final - last))),
        "final_altitude_m": _finite_or_none(float(final[2])),
        "torque_total_variation": _finite_or_none(summary["torque_total_variation"]),
        "ka_final": ka,
        "ka_end": max(ka) if ka else None,
        "ka_monotone": summary.get("ka_monotone"),
        "saturated_share": summary["saturated_fraction"],
        "max_tilt_deg": _finite_or_none(summary["max_tilt_deg"]),
        "rotor_commands_valid": summary["rotor_commands_valid"],
    }
    if flight.event_time is not None:
        after = (t >= flight.event_time) & valid
        e = err[after]
        m["attitude_error_after_event_rms_deg"] = _finite_or_none(float(np.sqrt(np.mean(e**2)))) if e.size else None
        m["attitude_error_after_event_max_deg"] = _finite_or_none(float(np.max(e))) if e.size else None
    s = log["s"]
    flying = (log["flags"] & (FLAG_ARMED | FLAG_AIRBORNE)) == (FLAG_ARMED | FLAG_AIRBORNE)
    window = (t >= SETTLE_S) & flying & np.isfinite(s).all(axis=1)  # armed and in the air: not on the ground
    if sc.controller == "pd":  # no sliding variable, no gains (the log's zeros after a failsafe mean nothing)
        m["ka_final"] = m["ka_end"] = m["ka_monotone"] = None
        window[:] = False
    if window.any():
        s_inf = np.max(np.abs(s[window]), axis=1)
        m["sliding_median"] = float(np.median(s_inf))
        m["sliding_rms"] = float(np.sqrt(np.mean(s_inf**2)))
        m["sliding_max"] = float(np.max(s_inf))
        m["surface_share"] = float(np.mean(s_inf < SURFACE_BAND))
    else:
        m["sliding_median"] = m["sliding_rms"] = m["sliding_max"] = m["surface_share"] = None
    return m, _trace(t, err)


def _trace(t: np.ndarray, err: np.ndarray) -> np.ndarray:
    """t and error, at most :data:`TRACE_POINTS` samples: window maxima of the error (peaks stay visible)."""
    n = t.size
    step = max(1, math.ceil(n / TRACE_POINTS))
    if step == 1:
        return np.vstack([t, err]).astype(np.float32)
    rows = n // step
    e = err[: rows * step].reshape(rows, step)
    with np.errstate(all="ignore"):
        peak = np.where(np.isnan(e).all(axis=1), np.nan, np.nanmax(np.where(np.isnan(e), -np.inf, e), axis=1))
    return np.vstack([t[: rows * step : step], peak]).astype(np.float32)
