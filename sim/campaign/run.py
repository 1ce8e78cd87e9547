"""The campaign's pool of worker processes, with fresh state for every flight and results in plan order.

Workers are forked from a server process that imported the simulator and the flight controller once
(``forkserver``; ``spawn`` where there is none). Every flight builds its own simulation, flight controller and
noise streams from its :class:`~sim.scenario.Scenario` (:func:`sim.runner.fly`), and neither package keeps
module-level state between flights, so a flight's metrics do not depend on the worker that flies it, on what that
worker flew before, or on the number of workers (tests/unit/sim/test_campaign.py checks one worker, two workers,
the test process itself and a process per flight against each other). ``process_per_flight`` goes further and
gives each flight a process of its own (``maxtasksperchild=1``), at the cost of a fork and a cold start (100 paper
flights on 2 cores: 27–47 s against 20–38 s).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from sim.campaign import output
from sim.campaign.spec import CampaignSpec, Flight
from sim.campaign.worker import FlightOutcome, fly

PRELOAD = ["sim.campaign.worker"]  # imported once by the fork server: sim.runner and the flight controller with it


def default_workers() -> int:
    """All cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _context() -> mp.context.BaseContext:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(PRELOAD)
        return ctx
    return mp.get_context("spawn")  # pragma: no cover - macOS/Windows fall back to spawn


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops the pool


def run_flights(
    flights: Sequence[Flight],
    workers: int,
    *,
    console: Console | None = None,
    progress: bool = True,
    on_outcome: Callable[[FlightOutcome], None] | None = None,
    process_per_flight: bool = False,
) -> list[FlightOutcome]:
    """Fly every flight on ``workers`` processes (at most one per flight; with ``process_per_flight`` a new one
    for each flight), showing progress on ``console`` unless ``progress`` is false (a bar on a terminal, a line
    every 5 % elsewhere); the outcomes come back in the flights' order."""
    if workers < 1:
        raise ValueError("workers must be at least 1")
    by_index = {f.index: i for i, f in enumerate(flights)}
    out: list[FlightOutcome | None] = [None] * len(flights)
    if not flights:
        return []
    console = console or Console(stderr=True)
    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]}"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        console=console,
        disable=not progress or not console.is_terminal,
        transient=False,
    )
    n_workers = min(workers, len(flights))
    failed = done = 0
    # not a terminal (a CI log, nohup): a plain line every 5 % instead of the bar
    lines = progress and not console.is_terminal
    every = max(1, len(flights) // 20)
    t0 = time.perf_counter()
    with bar:
        task = bar.add_task(f"{len(flights)} flights on {n_workers} workers", total=len(flights), failed="")
        per_flight = 1 if process_per_flight else None
        pool = _context().Pool(n_workers, initializer=_ignore_sigint, maxtasksperchild=per_flight)
        try:
            for outcome in pool.imap_unordered(fly, flights, chunksize=1):
                out[by_index[outcome.index]] = outcome
                done += 1
                if outcome.error is not None:
                    failed += 1
                bar.update(task, advance=1, failed=f"[red]{failed} raised" if failed else "")
                if lines and (done % every == 0 or done == len(flights)):
                    elapsed = time.perf_counter() - t0
                    eta = elapsed / done * (len(flights) - done)
                    note = f", {failed} raised" if failed else ""
                    console.print(f"{time.strftime('%H:%M:%S')} {done}/{len(flights)} flights, {elapsed:.0f} s, "
                                  f"eta {eta:.0f} s{note}", highlight=False)  # fmt: skip
                if on_outcome is not None:
                    on_outcome(outcome)
            pool.close()
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()
    assert all(o is not None for o in out)
    return [o for o in out if o is not None]


class CampaignResult(NamedTuple):
    doc: dict[str, Any]  # campaign.json's content
    written: list[Path]
    figures_skipped: str | None  # why, when they were
    raised: int  # flights that raised


def run_campaign(
    spec: CampaignSpec,
    workers: int | None = None,
    out: Path | None = None,
    *,
    figures: bool = True,
    console: Console | None = None,
    progress: bool = True,
    process_per_flight: bool = False,
) -> CampaignResult:
    """Plan (:class:`~sim.campaign.spec.CampaignError` before any flight for a bad campaign), fly every flight on
    ``workers`` processes (default: every core), and write the files into ``out`` (if given)."""
    base, flights, facts = spec.plan()
    n = workers or default_workers()
    t0 = time.perf_counter()
    outcomes = run_flights(flights, n, console=console, progress=progress, process_per_flight=process_per_flight)
    wall = time.perf_counter() - t0
    doc = output.document(spec, base, flights, facts, outcomes, workers=min(n, len(flights)), wall_seconds=wall)
    written: list[Path] = []
    skipped: str | None = None
    if out is not None:
        written, skipped = output.write(doc, facts, outcomes, out, figures=figures)
    return CampaignResult(doc, written, skipped, sum(1 for o in outcomes if o.error is not None))
