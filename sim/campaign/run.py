"""The campaign's pool of worker processes, with fresh state for every flight and results in plan order.

Workers are forked from a server process that imported the simulator and the flight controller once
(``forkserver``; ``spawn`` where there is none). Every flight builds its own simulation, flight controller and
noise streams from its :class:`~sim.scenario.Scenario` (:func:`sim.runner.fly`), and neither package keeps
module-level state between flights, so a flight's metrics do not depend on the worker that flies it, on what that
worker flew before, or on the number of workers (tests/unit/sim/test_campaign.py checks one worker, two workers,
the test process itself and a process per flight against each other). ``process_per_flight`` goes further and
gives each flight a process of its own (``max_tasks_per_child=1``), at the cost of a fork and a cold start (100 paper
flights on 2 cores: 27–47 s against 20–38 s).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable, Generator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import closing
from pathlib import Path
from typing import Any, NamedTuple

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from sim.campaign import cluster, journal, output
from sim.campaign.spec import CampaignError, CampaignSpec, Flight
from sim.campaign.worker import FlightOutcome, fly

log = logging.getLogger(__name__)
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


MAX_POOL_RESTARTS = 3  # a pool whose workers keep dying without a flight coming back in between is given up


class PoolBrokenError(RuntimeError):
    """The local pool's workers died again and again with no flight coming back."""


def _stop(ex: ProcessPoolExecutor) -> None:
    """Stop the pool now: pending flights dropped, running ones killed (they are flown again on resume)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())  # the executor has no public terminate
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(5)


def _pool_outcomes(flights: Sequence[Flight], workers: int, process_per_flight: bool) -> Generator[FlightOutcome]:
    """The local pool's outcomes as they complete. A worker process that dies (killed, out of memory) breaks the
    pool: a new one flies every flight that had not come back (the same results, a flight depending only on its
    Flight). The pool is stopped when the consumer stops early (Ctrl-C, GeneratorExit)."""
    pending = {f.index: f for f in flights}
    restarts = 0
    while pending:
        ex = ProcessPoolExecutor(workers, mp_context=_context(), initializer=_ignore_sigint,
                                 max_tasks_per_child=1 if process_per_flight else None)  # fmt: skip
        broken = False
        try:
            futures = [ex.submit(fly, f) for f in pending.values()]
            for future in as_completed(futures):
                try:
                    outcome = future.result()
                except BrokenProcessPool:
                    broken = True
                    break
                del pending[outcome.index]
                restarts = 0
                yield outcome
        except BaseException:
            _stop(ex)
            raise
        if broken:
            _stop(ex)
            restarts += 1
            if restarts > MAX_POOL_RESTARTS:
                raise PoolBrokenError(f"the pool's workers died {restarts} times in a row; {len(pending)} flights "
                                      "not flown (--resume flies them)")  # fmt: skip
            log.warning("a worker process died: %d flights go to a new pool", len(pending))
        else:
            ex.shutdown()


def run_flights(
    flights: Sequence[Flight],
    workers: int,
    *,
    console: Console | None = None,
    progress: bool = True,
    on_outcome: Callable[[FlightOutcome], None] | None = None,
    process_per_flight: bool = False,
    client: Any = None,
    total: int | None = None,
) -> list[FlightOutcome]:
    """Fly every flight on ``workers`` local processes (at most one per flight; with ``process_per_flight`` a new
    one for each flight), or as tasks of the Dask cluster ``client`` (:mod:`sim.campaign.cluster`), showing progress
    on ``console`` unless ``progress`` is false (a bar on a terminal, a line every 5 % elsewhere; ``total`` flights
    in the campaign when these are what a resumed one still misses); ``on_outcome`` sees each outcome as it
    arrives. The outcomes come back in the flights' order."""
    if workers < 1:
        raise ValueError("workers must be at least 1")
    by_index = {f.index: i for i, f in enumerate(flights)}
    out: list[FlightOutcome | None] = [None] * len(flights)
    if not flights:
        return []
    console = console or Console(stderr=True)
    total = total or len(flights)
    before = total - len(flights)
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
    n_workers = workers if client is not None else min(workers, len(flights))
    where = f"{n_workers} cluster workers" if client is not None else f"{n_workers} workers"
    failed = done = 0
    # not a terminal (a CI log, nohup): a plain line every 5 % instead of the bar
    lines = progress and not console.is_terminal
    every = max(1, len(flights) // 20)
    t0 = time.perf_counter()
    if client is not None:
        source = cluster.outcomes(client, flights)
    else:
        source = _pool_outcomes(flights, n_workers, process_per_flight)
    with bar, closing(source):
        task = bar.add_task(f"{total} flights on {where}", total=total, completed=before, failed="")
        for outcome in source:
            out[by_index[outcome.index]] = outcome
            done += 1
            if outcome.error is not None:
                failed += 1
            bar.update(task, advance=1, failed=f"[red]{failed} raised" if failed else "")
            if lines and (done % every == 0 or done == len(flights)):
                elapsed = time.perf_counter() - t0
                eta = elapsed / done * (len(flights) - done)
                note = f", {failed} raised" if failed else ""
                console.print(f"{time.strftime('%H:%M:%S')} {before + done}/{total} flights, {elapsed:.0f} s, "
                              f"eta {eta:.0f} s{note}", highlight=False)  # fmt: skip
            if on_outcome is not None:
                on_outcome(outcome)
    assert all(o is not None for o in out)
    return [o for o in out if o is not None]


class CampaignResult(NamedTuple):
    doc: dict[str, Any]  # campaign.json's content
    written: list[Path]
    figures_skipped: str | None  # why, when they were
    raised: int  # flights that raised
    resumed: int = 0  # flights read back from the journal instead of flown


def run_campaign(
    spec: CampaignSpec | None,
    workers: int | None = None,
    out: Path | None = None,
    *,
    figures: bool = True,
    console: Console | None = None,
    progress: bool = True,
    process_per_flight: bool = False,
    scheduler: str | None = None,
    resume: bool = False,
    on_outcome: Callable[[FlightOutcome], None] | None = None,
) -> CampaignResult:
    """Plan (:class:`~sim.campaign.spec.CampaignError` before any flight for a bad campaign), fly every flight on
    ``workers`` processes (default: every core) or on the Dask cluster at ``scheduler``, and write the files into
    ``out`` (if given), the journal (:mod:`sim.campaign.journal`) as the flights arrive.

    ``resume``: the campaign is the one whose journal is in ``out`` (``spec`` None or the same plan); only the
    flights it does not hold are flown. A plan that differs from the journal's is refused."""
    done: dict[int, FlightOutcome] = {}
    whole = 0
    if resume:
        if out is None:
            raise CampaignError("resume needs the campaign's directory")
        contents = journal.read(journal.path(out))
        spec = spec or contents.spec
        done, whole = contents.outcomes, contents.whole
    elif out is not None and journal.path(out).exists() and not (out / "campaign.json").exists():
        try:
            n = len(journal.read(journal.path(out)).outcomes)
        except CampaignError:
            n = 0
        raise CampaignError(f"{out} holds an unfinished campaign ({n} flights in {journal.NAME}): --resume {out} "
                            "flies the rest, or choose another --out")  # fmt: skip
    assert spec is not None
    base, flights, facts = spec.plan()
    if resume and journal.fingerprint(flights) != contents.fingerprint:
        raise CampaignError(f"{out}: the campaign planned now differs from the one its journal holds (a scenario "
                            "file or the simulator changed?)")  # fmt: skip
    unknown = sorted(set(done) - {f.index for f in flights})
    if unknown:
        raise CampaignError(f"{out}: its journal holds flights the plan does not have: {unknown[:5]}")
    todo = [f for f in flights if f.index not in done]
    client = None
    if scheduler is not None:
        client = cluster.connect(scheduler)
    log: journal.Journal | None = None
    try:
        n = cluster.worker_threads(client) if client is not None else (workers or default_workers())
        if out is not None:
            log = journal.Journal.resume(out, flights, whole) if resume else journal.Journal.start(out, spec, flights)

        def arrived(o: FlightOutcome) -> None:
            if log is not None:
                log.append(o)
            if on_outcome is not None:
                on_outcome(o)

        t0 = time.perf_counter()
        flown = run_flights(todo, max(1, n), console=console, progress=progress, process_per_flight=process_per_flight,
                            client=client, total=len(flights), on_outcome=arrived)  # fmt: skip
        wall = time.perf_counter() - t0
    finally:
        if log is not None:
            log.close()
        if client is not None:
            client.close()
    by_index = {**done, **{o.index: o for o in flown}}
    outcomes = [by_index[f.index] for f in flights]
    used = n if client is not None else min(n, max(1, len(todo)))
    doc = output.document(spec, base, flights, facts, outcomes, workers=used, wall_seconds=wall,
                          executor=f"dask {scheduler}" if scheduler else "local pool", resumed=len(done))  # fmt: skip
    written: list[Path] = []
    skipped: str | None = None
    if out is not None:
        written, skipped = output.write(doc, facts, outcomes, out, figures=figures)
        written.insert(0, journal.path(out))
    return CampaignResult(doc, written, skipped, sum(1 for o in outcomes if o.error is not None), len(done))
