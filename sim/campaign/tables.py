"""campaign.md: the campaign's tables in markdown (and the same numbers as plain lines for the terminal)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from sim.campaign.stats import BY_KEY, RMS_RATIO_LIMIT, TV_CUT_TARGET

MAIN_COLUMNS = (
    "attitude_error_rms_deg",
    "attitude_error_max_deg",
    "mission_time_s",
    "final_error_m",
    "torque_total_variation",
    "ka_end",
    "saturated_share",
    "surface_share",
)
EVENT_COLUMNS = ("attitude_error_after_event_rms_deg",)


def num(x: float | None) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    a = abs(x)
    if a >= 100:
        return f"{x:.0f}"
    if a >= 10:
        return f"{x:.1f}"
    if a >= 1:
        return f"{x:.2f}"
    if a == 0:
        return "0"
    return f"{x:.3g}"


def triple(d: Mapping[str, Any] | None, scale: float = 1.0) -> str:
    """median / p95 / worst."""
    if d is None:
        return "—"
    return " / ".join(num(d[k] * scale if math.isfinite(d[k]) else d[k]) for k in ("median", "p95", "worst"))


def with_spread(d: Mapping[str, Any] | None) -> str:
    """median [p5–p95]."""
    if d is None:
        return "—"
    return f"{num(d['median'])} [{num(d['p5'])}–{num(d['p95'])}]"


def _header(m: str) -> str:
    metric = BY_KEY[m]
    return f"{metric.label} ({metric.unit})" if metric.unit else metric.label


def variation_table(variation: str, aggregates: Mapping[str, Any], configs: Sequence[str], event: bool) -> list[str]:
    cols = [*MAIN_COLUMNS, *(EVENT_COLUMNS if event else ())]
    head = ["configuration", "completed", "waypoints at, median (s)", *(_header(c) for c in cols)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label in configs:
        a = aggregates.get(variation, {}).get(label)
        if a is None:
            continue
        done = f"{a['completed']}/{a['flights']}" + (f" ({a['raised']} raised)" if a["raised"] else "")
        wps = ", ".join(num(w["median"]) if w else "—" for w in a["waypoint_times_s"])
        cells = [f"`{label}`", done, wps or "—"]
        for c in cols:
            cells.append(triple(a.get(c), BY_KEY[c].scale))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def tradeoff_lines(tradeoff: Mapping[str, Any], variation: str) -> list[str]:
    entry = tradeoff.get("variations", {}).get(variation)
    if not entry:
        return []
    ref = tradeoff["reference"]
    lines = [
        f"Boundary layer against the pure law (`{ref}`), seed by seed: torque total variation cut "
        f"(pure / ε, target ≥ {TV_CUT_TARGET:g}×) and attitude error rms ratio (ε / pure, limit "
        f"≤ {RMS_RATIO_LIMIT:g}×), median [p5–p95].",
        "",
        "| ε | TV cut | rms ratio | both targets (median) | both targets (every seed) |",
        "|---|---|---|---|---|",
    ]
    for r in entry["rows"]:
        lines.append(
            f"| {r['epsilon']:g} | {with_spread(r['tv_cut'])} | {with_spread(r['rms_ratio'])} | "
            f"{'yes' if r['meets'] else 'no'} | {'yes' if r['meets_every_seed'] else 'no'} |"
        )
    lines += ["", verdict(tradeoff, variation)]
    return lines


def verdict(tradeoff: Mapping[str, Any], variation: str) -> str:
    entry = tradeoff.get("variations", {}).get(variation)
    if not entry:
        return ""
    if entry["best"] is not None:
        meeting = ", ".join(f"{e:g}" for e in entry["meeting"])
        row = next(r for r in entry["rows"] if r["epsilon"] == entry["best"])
        return (
            f"**ε = {entry['best']:g}** meets both targets on the median (cut {num(row['tv_cut']['median'])}×, "
            f"rms {num(row['rms_ratio']['median'])}×; ε meeting them: {meeting})."
        )
    a, b = entry.get("largest_cut_within_rms_limit"), entry.get("smallest_rms_ratio_with_cut")
    parts = ["**No ε tried meets both targets.**"]
    rows = {r["epsilon"]: r for r in entry["rows"]}
    if a is not None:
        parts.append(
            f"Within {RMS_RATIO_LIMIT:g}× the pure law's rms the largest cut is "
            f"{num(rows[a]['tv_cut']['median'])}× (ε = {a:g})."
        )
    else:
        parts.append(f"Every ε tried costs more than {RMS_RATIO_LIMIT:g}× the pure law's rms.")
    if b is not None:
        parts.append(
            f"A {TV_CUT_TARGET:g}× cut costs at least {num(rows[b]['rms_ratio']['median'])}× the rms (ε = {b:g})."
        )
    else:
        parts.append(f"No ε tried cuts the total variation {TV_CUT_TARGET:g}×.")
    return " ".join(parts)


def ratio_table(vs: Mapping[str, Any], variations: Sequence[str]) -> list[str]:
    if not vs.get("variations"):
        return []
    configs: list[str] = []
    for v in variations:
        for c in vs["variations"].get(v, {}).get("configs", {}):
            if c not in configs:
                configs.append(c)
    head = ["variation", *(f"`{c}`" for c in configs), f"`{vs['pd']}` completed"]
    lines = [
        f"Attitude error rms of each ASMC configuration divided by `{vs['pd']}`'s on the same seed (< 1: the "
        "ASMC tracks better), median [p5–p95].",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for v in variations:
        e = vs["variations"].get(v)
        if not e:
            continue
        cells = [
            f"`{v}`",
            *(with_spread(e["configs"].get(c, {}).get("ratio")) for c in configs),
            f"{e['pd_completed']}/{e['pd_flights']}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def markdown(doc: Mapping[str, Any]) -> str:
    c = doc["campaign"]
    variations = [v["label"] for v in c["variations"]]
    configs = [x["label"] for x in c["configs"]]
    lines = [
        f"# Campaign: {c['scenario']}, {len(configs)} configurations × {len(variations)} variations × "
        f"{len(c['seeds'])} seeds",
        "",
        f"{c['flights']} flights of {c['duration_s']:g} s on {c['workers']} workers in {c['wall_seconds']:.1f} s "
        f"({c['machine']}). Seeds {_seeds(c['seeds'])}. Cells are median / p95 / worst over the seeds, p95 and "
        "worst on the bad side (the largest values; the smallest for the share on the sliding surface); ∞ = never "
        f"reached or not finite. Attitude error is against the shaped command, after {c['settle_s']:g} s.",
        "",
        "Configurations: " + "; ".join(f"`{x['label']}` = {x['description']}" for x in c["configs"]) + ".",
        "",
    ]
    events = {v["label"]: v.get("at") is not None for v in c["variations"]}
    for v in c["variations"]:
        lines += [f"## {v['label']}: {v['description']}", ""]
        lines += variation_table(v["label"], doc["aggregates"], configs, events[v["label"]])
        lines.append("")
        t = tradeoff_lines(doc["epsilon_tradeoff"], v["label"])
        if t:
            lines += [*t, ""]
    r = ratio_table(doc["asmc_vs_pd"], variations)
    if r:
        lines += ["## ASMC against PD", "", *r, ""]
    if doc.get("raised"):
        lines += ["## Flights that raised", ""]
        lines += [
            f"- #{f['index']} `{f['config']}` / `{f['variation']}` / seed {f['seed']}: "
            f"{f['error'].strip().splitlines()[-1]}"
            for f in doc["raised"]
        ]
        lines.append("")
    return "\n".join(lines)


def _seeds(seeds: Sequence[int]) -> str:
    if len(seeds) > 2 and list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)
