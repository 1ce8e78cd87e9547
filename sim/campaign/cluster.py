"""Flights on a Dask cluster (the optional ``cluster`` extra: ``pip install 'asmc-sitl[cluster]'``).

Every flight is one task carrying its exact :class:`~sim.campaign.spec.Flight` (scenario and seed) and calling
:func:`sim.campaign.worker.fly`, the function the local pool calls, so a flight's outcome is the same on any
worker of any machine; the workers need only this package installed (``dask worker tcp://HOST:8786 --nthreads 1``:
a flight is pure Python, one thread per process is what a core can run). A worker that dies with a flight on it
has the flight re-run on another by the scheduler (up to ``distributed.scheduler.allowed-failures`` times; a
flight that kills every worker it lands on comes back as a raised flight, its error recorded). A scheduler that
goes away ends the campaign with :class:`ClusterLostError`; the journal keeps what had arrived.
"""

from __future__ import annotations

import traceback
import uuid
from collections.abc import Generator, Sequence
from concurrent.futures import CancelledError
from typing import Any

import numpy as np

from sim.campaign.spec import CampaignError, Flight
from sim.campaign.worker import FlightOutcome, fly

CONNECT_TIMEOUT_S = 30.0


class ClusterLostError(RuntimeError):
    """The scheduler went away (or cancelled the campaign's tasks) before every flight came back."""


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise CampaignError("--scheduler needs Dask distributed: pip install 'asmc-sitl[cluster]'") from None
    return distributed


def connect(address: str) -> Any:
    """A client of the scheduler at ``address`` (tcp://HOST:PORT); :class:`CampaignError` if there is none."""
    distributed = _distributed()
    try:
        return distributed.Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise CampaignError(f"no Dask scheduler at {address}: {exc}") from None


def worker_threads(client: Any) -> int:
    """The cluster's task slots: every worker's threads."""
    return sum(w.get("nthreads", 1) for w in client.scheduler_info(n_workers=-1)["workers"].values())


def _lost(client: Any, exc: BaseException) -> bool:
    """Whether a future failed because the link to the scheduler did (a closed comm, a time-out, a client that is
    no longer running), rather than because its task raised."""
    from distributed.comm.core import CommClosedError

    return isinstance(exc, CommClosedError | OSError | TimeoutError) or client.status != "running"


def outcomes(client: Any, flights: Sequence[Flight]) -> Generator[FlightOutcome]:
    """Submit every flight and yield the outcomes as they complete (any order)."""
    distributed = _distributed()
    run = uuid.uuid4().hex[:12]
    by_key = {f"flight-{run}-{f.index}": f for f in flights}
    futures = client.map(fly, list(by_key.values()), key=list(by_key), pure=False)
    try:
        for future in distributed.as_completed(futures, loop=client.loop):
            f = by_key[future.key]
            try:
                yield future.result()
            except (CancelledError, distributed.client.FutureCancelledError) as exc:
                raise ClusterLostError(f"flight {f.index}: {exc}") from None
            except Exception as exc:
                if _lost(client, exc):  # no answer because the scheduler went away: not the flight's fault
                    raise ClusterLostError(f"flight {f.index}: {exc!r}") from None
                # the task itself failed (e.g. KilledWorker): recorded, the campaign goes on
                yield FlightOutcome(f.index, None, np.zeros((2, 0), np.float32), 0.0, traceback.format_exc())
    finally:
        client.cancel(futures)
