"""What a campaign says: median / p95 / worst of every metric per variation and configuration, the boundary-layer
trade-off (which ε cuts the torque's total variation tenfold against the pure law while the attitude error stays
within 1.5×), and ASMC against PD, seed by seed.

A metric a flight could not give (a waypoint never reached, an error that is NaN because the flight blew up) counts
as the worst possible value (+∞, or −∞ where higher is better) and is counted in ``missing``; a metric no flight
of the group has (Ka of PD) gives no statistics at all.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.campaign.spec import ControllerFacts


@dataclass(frozen=True)
class Metric:
    key: str
    label: str
    unit: str
    scale: float = 1.0  # shown × scale (a share as %)
    digits: int = 3
    higher_is_better: bool = False  # then p95 and worst are on the low side (the 5th percentile, the minimum)


METRICS = (
    Metric("attitude_error_rms_deg", "attitude error rms", "°"),
    Metric("attitude_error_max_deg", "attitude error max", "°"),
    Metric("mission_time_s", "last waypoint at", "s", digits=2),
    Metric("final_error_m", "final error", "m"),
    Metric("torque_total_variation", "torque total variation", "N m/s"),
    Metric("ka_end", "Ka at the end (max axis)", ""),
    Metric("saturated_share", "saturated", "%", scale=100.0, digits=1),
    Metric("attitude_error_after_event_rms_deg", "attitude error rms after the event", "°"),
    Metric("sliding_median", "median ‖s‖∞ after 2 s", ""),
    Metric("sliding_max", "max ‖s‖∞ after 2 s", ""),
    Metric("surface_share", "on the surface, ‖s‖∞ < 0.005", "%", scale=100.0, digits=1, higher_is_better=True),
)
BY_KEY = {m.key: m for m in METRICS}

TV_CUT_TARGET = 10.0  # the boundary layer must cut the torque's total variation at least this many times …
RMS_RATIO_LIMIT = 1.5  # … while the attitude error rms stays within this factor of the pure law's


def quantile(sorted_values: Sequence[float], q: float) -> float:
    """Linear-interpolation quantile of ascending values that may end in +∞ (then so may the quantile)."""
    n = len(sorted_values)
    if n == 0:
        return math.nan
    h = (n - 1) * q
    lo, hi = math.floor(h), math.ceil(h)
    a, b = sorted_values[lo], sorted_values[hi]
    if math.isinf(b):
        return b if h > lo or math.isinf(a) else a
    return a + (h - lo) * (b - a)


def describe(values: Iterable[Any], higher_is_better: bool = False) -> dict[str, Any] | None:
    """median, p95, worst, best, n and missing of one metric over a group of flights. p95 and worst are on the bad
    side: the 95th percentile and the maximum, or for a metric where higher is better the 5th percentile and the
    minimum (a missing value then counts as −∞)."""
    vals = list(values)
    if all(v is None for v in vals):
        return None
    sign = -1.0 if higher_is_better else 1.0  # sorted from best to worst either way
    xs = sorted(math.inf if v is None or not math.isfinite(float(v)) else sign * float(v) for v in vals)
    back = {"median": quantile(xs, 0.5), "p95": quantile(xs, 0.95), "worst": xs[-1], "best": xs[0]}
    out: dict[str, Any] = {"n": len(xs), "missing": sum(1 for x in xs if math.isinf(x))}
    out.update({k: sign * x + 0.0 for k, x in back.items()})  # + 0.0: no −0 in the tables
    return out


def spread(values: Iterable[float]) -> dict[str, Any] | None:
    """median, p5, p95, min, max of finite values (a ratio per seed)."""
    xs = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if xs.size == 0:
        return None
    p5, med, p95 = np.percentile(xs, [5.0, 50.0, 95.0])
    return {
        "n": int(xs.size),
        "median": float(med),
        "p5": float(p5),
        "p95": float(p95),
        "min": float(xs.min()),
        "max": float(xs.max()),
    }


Groups = dict[tuple[str, str], list[dict[str, Any]]]  # (variation, config) → flight records in seed order


def group(flights: Iterable[Mapping[str, Any]]) -> Groups:
    out: Groups = {}
    for f in flights:
        out.setdefault((f["variation"], f["config"]), []).append(dict(f))
    for recs in out.values():
        recs.sort(key=lambda r: r["seed"])
    return out


def aggregate(groups: Groups) -> dict[str, dict[str, Any]]:
    """Per variation, per configuration: every metric's :func:`describe`, flights completed and flights raised."""
    out: dict[str, dict[str, Any]] = {}
    for (variation, config), recs in groups.items():
        ok = [r["metrics"] for r in recs if r.get("metrics") is not None]
        entry: dict[str, Any] = {
            "flights": len(recs),
            "raised": len(recs) - len(ok),
            "completed": sum(1 for m in ok if m["completed"]),
        }
        for m in METRICS:
            if any(m.key in x for x in ok):
                entry[m.key] = describe((x.get(m.key) for x in ok), m.higher_is_better)
        n_wp = max((len(x["waypoint_times_s"]) for x in ok), default=0)
        entry["waypoint_times_s"] = [
            describe(x["waypoint_times_s"][i] if i < len(x["waypoint_times_s"]) else None for x in ok)
            for i in range(n_wp)
        ]
        out.setdefault(variation, {})[config] = entry
    return out


def _by_seed(recs: Sequence[Mapping[str, Any]], key: str) -> dict[int, float]:
    out = {}
    for r in recs:
        m = r.get("metrics")
        v = m.get(key) if m else None
        out[r["seed"]] = math.inf if v is None or not math.isfinite(v) else float(v)
    return out


def _ratios(num: dict[int, float], den: dict[int, float]) -> list[float]:
    out = []
    for seed in sorted(set(num) & set(den)):
        a, b = num[seed], den[seed]
        if math.isfinite(a) and math.isfinite(b) and b > 0:
            out.append(a / b)
    return out


def pure_config(facts: Mapping[str, ControllerFacts]) -> str | None:
    """The first configuration flying the pure law (sign switching, pure adaptation)."""
    return next(
        (k for k, f in facts.items() if f.controller == "asmc" and f.switching == "sign" and f.adaptation == "pure"),
        None,
    )


def pd_config(facts: Mapping[str, ControllerFacts]) -> str | None:
    return next((k for k, f in facts.items() if f.controller == "pd"), None)


def boundary_layers(facts: Mapping[str, ControllerFacts]) -> list[tuple[float, str]]:
    """(ε, label) of every boundary-layer configuration with pure adaptation, by ε."""
    return sorted((f.epsilon, k) for k, f in facts.items() if f.epsilon is not None and f.adaptation == "pure")


def epsilon_tradeoff(groups: Groups, facts: Mapping[str, ControllerFacts], variations: Sequence[str]) -> dict:
    """Per variation, each boundary layer against the pure law on the same seeds: the total-variation cut
    (pure / ε) and the attitude-error-rms ratio (ε / pure), median and spread over seeds; which ε meet both
    targets on the median and on every seed; the chosen one (meets the targets on the median with the smallest
    error ratio), or the closest misses when none does."""
    ref = pure_config(facts)
    layers = boundary_layers(facts)
    out: dict[str, Any] = {
        "reference": ref,
        "tv_cut_target": TV_CUT_TARGET,
        "rms_ratio_limit": RMS_RATIO_LIMIT,
        "variations": {},
    }
    if ref is None or not layers:
        out["note"] = "needs a pure-law configuration and at least one boundary layer (bl:ε)"
        return out
    for v in variations:
        if (v, ref) not in groups:
            continue
        tv_ref = _by_seed(groups[(v, ref)], "torque_total_variation")
        rms_ref = _by_seed(groups[(v, ref)], "attitude_error_rms_deg")
        rows: list[dict[str, Any]] = []
        for eps, label in layers:
            recs = groups.get((v, label), [])
            cut = spread(_ratios(tv_ref, _by_seed(recs, "torque_total_variation")))
            ratio = spread(_ratios(_by_seed(recs, "attitude_error_rms_deg"), rms_ref))
            meets = bool(cut and ratio and cut["median"] >= TV_CUT_TARGET and ratio["median"] <= RMS_RATIO_LIMIT)
            every = bool(cut and ratio and cut["min"] >= TV_CUT_TARGET and ratio["max"] <= RMS_RATIO_LIMIT)
            rows.append(
                {
                    "epsilon": eps,
                    "config": label,
                    "tv_cut": cut,
                    "rms_ratio": ratio,
                    "meets": meets,
                    "meets_every_seed": every,
                }
            )
        ok = [r for r in rows if r["meets"]]
        best = min(ok, key=lambda r: (r["rms_ratio"]["median"], -r["tv_cut"]["median"])) if ok else None
        entry: dict[str, Any] = {
            "rows": rows,
            "best": best["epsilon"] if best else None,
            "meeting": [r["epsilon"] for r in ok],
        }
        if best is None:
            within = [r for r in rows if r["rms_ratio"] and r["rms_ratio"]["median"] <= RMS_RATIO_LIMIT and r["tv_cut"]]
            cutting = [r for r in rows if r["tv_cut"] and r["tv_cut"]["median"] >= TV_CUT_TARGET and r["rms_ratio"]]
            entry["largest_cut_within_rms_limit"] = (
                max(within, key=lambda r: r["tv_cut"]["median"])["epsilon"] if within else None
            )
            entry["smallest_rms_ratio_with_cut"] = (
                min(cutting, key=lambda r: r["rms_ratio"]["median"])["epsilon"] if cutting else None
            )
        out["variations"][v] = entry
    return out


def asmc_vs_pd(groups: Groups, facts: Mapping[str, ControllerFacts], variations: Sequence[str]) -> dict:
    """Per variation and ASMC configuration: attitude error rms of ASMC / PD on the same seed (< 1: ASMC better),
    median, p5–p95 and min–max over seeds, and how many seeds each completed the mission."""
    pd = pd_config(facts)
    out: dict[str, Any] = {"pd": pd, "variations": {}}
    if pd is None:
        out["note"] = "needs a pd configuration"
        return out
    for v in variations:
        if (v, pd) not in groups:
            continue
        pd_rms = _by_seed(groups[(v, pd)], "attitude_error_rms_deg")
        rows = {}
        for label, f in facts.items():
            if f.controller != "asmc" or (v, label) not in groups:
                continue
            recs = groups[(v, label)]
            rows[label] = {
                "ratio": spread(_ratios(_by_seed(recs, "attitude_error_rms_deg"), pd_rms)),
                "completed": sum(1 for r in recs if r.get("metrics") and r["metrics"]["completed"]),
                "flights": len(recs),
            }
        pd_done = sum(1 for r in groups[(v, pd)] if r.get("metrics") and r["metrics"]["completed"])
        out["variations"][v] = {"configs": rows, "pd_completed": pd_done, "pd_flights": len(groups[(v, pd)])}
    return out
