"""A campaign's files: campaign.json (every flight's exact scenario and metrics, and the statistics), campaign.md
(the tables), traces.npz (each flight's attitude-error trace) and the figures (boxplots.png, tradeoff.png,
traces.png, overview.png) when matplotlib is there."""

from __future__ import annotations

import json
import os
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign import stats, tables
from sim.campaign.jsonable import jsonable
from sim.campaign.spec import CampaignError, CampaignSpec, Config, ControllerFacts, Flight
from sim.campaign.worker import SETTLE_S, FlightOutcome
from sim.scenario import Scenario

FORMAT = "asmc-sitl campaign 1"
RAISED_KEYS = ("index", "config", "variation", "seed", "error")


def build() -> str:
    """Which build flies: "compiled (mypyc)" when the control step's modules are C extensions
    (``ASMC_SITL_MYPYC=1 pip install .``), else "Python"."""
    from sim import plant

    return "Python" if (plant.__file__ or "").endswith(".py") else "compiled (mypyc)"


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = f", load {os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else ""
    system = f"{platform.system()} {platform.machine()}"
    return f"{system}, {cpu}, {os.cpu_count()} CPUs{load}, Python {platform.python_version()}"


def document(
    spec: CampaignSpec,
    base: Scenario,
    flights: Sequence[Flight],
    facts: Mapping[str, ControllerFacts],
    outcomes: Sequence[FlightOutcome],
    *,
    workers: int,
    wall_seconds: float,
    executor: str = "local pool",
    resumed: int = 0,
) -> dict[str, Any]:
    """Everything campaign.json holds, statistics included (``wall_seconds``: this run's, ``resumed`` flights
    having been read back from the journal)."""
    records = []
    for f, o in zip(flights, outcomes):
        assert f.index == o.index
        records.append(
            {
                "index": f.index,
                "config": f.config,
                "variation": f.variation,
                "seed": f.seed,
                "metrics": o.metrics,
                "wall_s": o.wall_s,
                "error": o.error,
                "scenario": jsonable(f.scenario),
            }
        )
    groups = stats.group(records)
    variations = [v.label for v in spec.variations]
    campaign = {
        "scenario": spec.scenario,
        "scenario_name": base.name,
        "duration_s": base.duration,
        "settle_s": SETTLE_S,
        "seeds": list(spec.seeds),
        "configs": [_config(c, facts[c.label]) for c in spec.configs],
        "variations": [{**jsonable(v), "description": v.description} for v in spec.variations],
        "flights": len(records),
        "workers": workers,
        "executor": executor,
        "resumed_flights": resumed,
        "wall_seconds": wall_seconds,
        "flight_seconds": sum(o.wall_s for o in outcomes),
        "machine": machine(),
        "build": build(),
        "command": " ".join(sys.argv),
    }
    doc: dict[str, Any] = {
        "format": FORMAT,
        "campaign": campaign,
        "aggregates": stats.aggregate(groups),
        "epsilon_tradeoff": stats.epsilon_tradeoff(groups, facts, variations),
        "asmc_vs_pd": stats.asmc_vs_pd(groups, facts, variations),
        "raised": [{k: r[k] for k in RAISED_KEYS} for r in records if r["error"] is not None],
        "flights": records,
    }
    return jsonable(doc)


def _config(c: Config, f: ControllerFacts) -> dict[str, Any]:
    return {
        "label": c.label,
        "spec": c.spec,
        "description": c.description,
        "controller": f.controller,
        "tables": jsonable(c.tables),
        "resolved": f.resolved,
    }


def write(
    doc: Mapping[str, Any],
    facts: Mapping[str, ControllerFacts],
    outcomes: Sequence[FlightOutcome],
    out: Path,
    *,
    figures: bool = True,
) -> tuple[list[Path], str | None]:
    """The files in ``out``; and why the figures were skipped, if they were."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    (out / "campaign.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    written.append(out / "campaign.json")
    (out / "campaign.md").write_text(tables.markdown(doc) + "\n")
    written.append(out / "campaign.md")
    traces = {o.index: o.trace for o in outcomes}
    savez: Any = np.savez_compressed  # numpy's stubs type **arrays against its keyword options
    savez(out / "traces.npz", **{f"flight{i}": tr for i, tr in traces.items()})
    written.append(out / "traces.npz")
    if not figures:
        return written, "figures not asked for (--no-figures)"
    from sim.campaign import plots

    why = plots.available()
    if why is not None:
        return written, why
    written += plots.write_figures(doc, stats.group(doc["flights"]), facts, traces, out)
    return written, None


def facts_from_doc(doc: Mapping[str, Any]) -> dict[str, ControllerFacts]:
    """Each configuration's controller facts as campaign.json recorded them (for :func:`replot`)."""
    out = {}
    for c in doc["campaign"]["configs"]:
        r = c["resolved"]
        a = r.get("asmc") or {}
        bl = r["controller"] == "asmc" and a.get("switching") == "boundary_layer"
        out[c["label"]] = ControllerFacts(
            r["controller"],
            a.get("switching"),
            a.get("adaptation"),
            float(a["boundary_layer"]) if bl else None,
            tuple(a["K0"]) if a.get("K0") else None,
            r,
        )
    return out


def replot(out: Path, *, figures: bool = True) -> tuple[list[Path], str | None]:
    """campaign.md and the figures again from ``out``'s campaign.json and traces.npz, without flying."""
    try:
        doc = json.loads((out / "campaign.json").read_text())
        with np.load(out / "traces.npz") as z:
            traces = {int(k.removeprefix("flight")): z[k] for k in z.files}
    except (OSError, ValueError, KeyError) as exc:
        raise CampaignError(f"{out}: not a campaign directory ({exc})") from None
    if doc.get("format") != FORMAT:
        raise CampaignError(f"{out}/campaign.json: format {doc.get('format')!r}, expected {FORMAT!r}")
    facts = facts_from_doc(doc)
    (out / "campaign.md").write_text(tables.markdown(doc) + "\n")
    written = [out / "campaign.md"]
    if not figures:
        return written, "figures not asked for (--no-figures)"
    from sim.campaign import plots

    why = plots.available()
    if why is not None:
        return written, why
    return written + plots.write_figures(doc, stats.group(doc["flights"]), facts, traces, out), None
