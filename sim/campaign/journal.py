"""The campaign's journal, ``journal.jsonl`` next to campaign.json: the plan, then every flight's outcome as it
arrives, so a campaign cut off (Ctrl-C, a dead scheduler, a lost machine) loses nothing it has flown.

One JSON object a line. The first line is the header: the format, the plan (scenario, configurations,
variations, seeds, duration: enough to plan the campaign again) and the plan's fingerprint (a digest of every
flight's exact :class:`~sim.scenario.Scenario`). Every other line is one flight: its index, what it is, its
metrics, wall time, error (the traceback of a flight that raised) and its trace (float32, zlib, base64).

Each line is written whole with one ``write`` on a file opened for appending and then ``fsync``-ed, so after a
crash the file holds whole lines and at most one torn last line; :func:`read` drops a torn last line (and
:class:`Journal` cuts it off before appending), so the flight it held is flown again. Floats are written with
``repr`` (NaN and infinities as JSON's ``NaN`` / ``Infinity`` extension), so a metric read back is the same bits.
"""

from __future__ import annotations

import base64
import dataclasses
import fcntl
import hashlib
import json
import os
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sim.campaign.jsonable import jsonable
from sim.campaign.spec import CampaignError, CampaignSpec, Config, Flight, Variation
from sim.campaign.worker import FlightOutcome

FORMAT = "asmc-sitl campaign journal 1"
NAME = "journal.jsonl"


def path(out: Path) -> Path:
    return out / NAME


def fingerprint(flights: Sequence[Flight]) -> str:
    """A digest of every flight's index, labels, seed and exact scenario: equal plans, equal fingerprints."""
    h = hashlib.sha256()
    for f in flights:
        h.update(json.dumps([f.index, f.config, f.variation, f.seed, jsonable(f.scenario)]).encode())
    return h.hexdigest()


def _plain(value: Any) -> Any:
    """JSON-ready, keeping non-finite floats as floats (the ``NaN`` / ``Infinity`` extension reads them back)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def spec_record(spec: CampaignSpec) -> dict[str, Any]:
    return {"scenario": spec.scenario, "configs": [_plain(dataclasses.asdict(c)) for c in spec.configs],
            "variations": [_plain(dataclasses.asdict(v)) for v in spec.variations], "seeds": list(spec.seeds),
            "duration": spec.duration}  # fmt: skip


def spec_from_record(r: Mapping[str, Any]) -> CampaignSpec:
    configs = tuple(Config(c["label"], c["spec"], c["controller"], c["tables"]) for c in r["configs"])
    variations = tuple(Variation(**v) for v in r["variations"])
    return CampaignSpec(r["scenario"], configs, variations, tuple(r["seeds"]), r["duration"])


def _trace_text(trace: np.ndarray) -> str:
    return base64.b64encode(zlib.compress(np.ascontiguousarray(trace, np.float32).tobytes(), 1)).decode()


def _trace(text: str) -> np.ndarray:
    return np.frombuffer(zlib.decompress(base64.b64decode(text)), np.float32).reshape(2, -1).copy()


def outcome_line(f: Flight, o: FlightOutcome) -> str:
    return json.dumps({"index": o.index, "config": f.config, "variation": f.variation, "seed": f.seed,
                       "metrics": _plain(o.metrics), "wall_s": o.wall_s, "error": o.error,
                       "trace": _trace_text(o.trace)}, allow_nan=True) + "\n"  # fmt: skip


class Contents(NamedTuple):
    spec: CampaignSpec
    fingerprint: str
    outcomes: dict[int, FlightOutcome]  # by flight index
    whole: int  # bytes of whole lines (a torn last line starts here)


def read(p: Path) -> Contents:
    """The journal's plan and the outcomes it holds (a torn last line dropped); :class:`CampaignError` when it is
    no journal."""
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise CampaignError(f"{p}: {exc.strerror or exc}") from None
    whole = data.rfind(b"\n") + 1  # a last line without its newline was torn by a crash
    lines = data[:whole].splitlines()
    try:
        head = json.loads(lines[0]) if lines else {}
    except ValueError:
        head = {}
    if head.get("format") != FORMAT:
        raise CampaignError(f"{p}: not a campaign journal ({FORMAT!r} expected on its first line)")
    spec = spec_from_record(head["plan"])
    outcomes: dict[int, FlightOutcome] = {}
    for n, line in enumerate(lines[1:], start=2):
        try:
            r = json.loads(line)
            outcomes[int(r["index"])] = FlightOutcome(int(r["index"]), r["metrics"], _trace(r["trace"]),
                                                      float(r["wall_s"]), r["error"])  # fmt: skip
        except (ValueError, KeyError, TypeError, zlib.error) as exc:
            raise CampaignError(f"{p}:{n}: not a flight record ({exc})") from None
    return Contents(spec, head["fingerprint"], outcomes, whole)


class Journal:
    """Appends one line per flight outcome to ``journal.jsonl`` in ``out``: a new journal (``start``) or an
    existing one continued (``resume``)."""

    def __init__(self, file: Path, flights: Sequence[Flight], fd: int) -> None:
        self.file = file
        self._flights = {f.index: f for f in flights}
        self._fd = fd
        try:  # one writer: a second process flying the same campaign would fly every flight twice
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise CampaignError(f"{file}: another process is flying this campaign") from None

    @classmethod
    def start(cls, out: Path, spec: CampaignSpec, flights: Sequence[Flight]) -> Journal:
        out.mkdir(parents=True, exist_ok=True)
        p = path(out)
        if p.exists():
            cls(p, flights, os.open(p, os.O_WRONLY | os.O_APPEND)).close()  # refused while another flies it
        tmp = p.with_suffix(".tmp")
        head = {"format": FORMAT, "plan": spec_record(spec), "fingerprint": fingerprint(flights),
                "flights": len(flights)}  # fmt: skip
        tmp.write_text(json.dumps(head, allow_nan=True) + "\n")
        _fsync_path(tmp)
        os.replace(tmp, p)  # a journal is either the old one or the new one with its header, never half a header
        _fsync_path(out)
        return cls(p, flights, os.open(p, os.O_WRONLY | os.O_APPEND))

    @classmethod
    def resume(cls, out: Path, flights: Sequence[Flight], whole: int) -> Journal:
        p = path(out)
        j = cls(p, flights, os.open(p, os.O_WRONLY | os.O_APPEND))
        if os.fstat(j._fd).st_size > whole:
            os.ftruncate(j._fd, whole)  # the torn last line: its flight is flown again
            os.fsync(j._fd)
        return j

    def append(self, o: FlightOutcome) -> None:
        data = outcome_line(self._flights[o.index], o).encode()
        written = os.write(self._fd, data)
        while written < len(data):  # a regular file takes it in one write; a full disk may not
            written += os.write(self._fd, data[written:])
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def _fsync_path(p: Path) -> None:
    fd = os.open(p, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
