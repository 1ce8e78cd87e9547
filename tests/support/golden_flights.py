"""Golden flights: every variation of the paper scenario under five controller configurations, their campaign
metrics and a digest of every logged array, recorded once and compared exactly (tests/unit/sim/test_golden.py).

A change that only makes the loop faster must leave every one of these numbers bit for bit where it was:

    python -m tests.support.golden_flights --write    # record tests/unit/sim/data/golden_flights.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from sim import runner
from sim.campaign.jsonable import jsonable
from sim.campaign.spec import ALL_VARIATIONS, CampaignSpec, Flight, expand_variations, parse_config
from sim.campaign.worker import flight_metrics

PATH = Path(__file__).resolve().parents[1] / "unit" / "sim" / "data" / "golden_flights.json"
CONFIGS = ("pure", "bl:0.015", "g1=pure,Gamma=1", "flight_stack", "pd")
SEED = 3


def flights() -> tuple[Flight, ...]:
    spec = CampaignSpec("paper", tuple(parse_config(c) for c in CONFIGS), expand_variations(ALL_VARIATIONS),
                        (SEED,))  # fmt: skip
    return spec.plan()[1]


def digest(log: dict[str, np.ndarray]) -> dict[str, str]:
    """sha256 of every logged array's bytes (float64 / int64, C order): equal digests, equal bits."""
    return {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()[:24] for k, v in sorted(log.items())}


def record(f: Flight) -> dict[str, Any]:
    r = runner.fly(f.scenario)
    metrics, _ = flight_metrics(r.summary, r.log, f)
    return {"index": f.index, "config": f.config, "variation": f.variation, "seed": f.seed,
            "metrics": json.loads(json.dumps(jsonable(metrics))), "log": digest(r.log)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"record {PATH}")
    a = ap.parse_args()
    rows = [record(f) for f in flights()]
    if a.write:
        PATH.write_text(json.dumps({"configs": CONFIGS, "seed": SEED, "flights": rows}, indent=1) + "\n")
        print(f"wrote {PATH} ({len(rows)} flights)")
    else:
        print(json.dumps(rows[:2], indent=1))


if __name__ == "__main__":
    main()
