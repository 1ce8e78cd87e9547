"""Campaigns on a real Dask cluster on loopback (``dask scheduler`` and two ``dask worker`` processes): the same
flights as the local pool, flight by flight; a worker killed halfway; a campaign stopped by SIGINT and resumed.
Flights are a few seconds of simulated time, so the whole file takes seconds."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("distributed")

from sim.campaign import journal, run
from sim.campaign.spec import CampaignSpec, expand_variations, parse_config
from tests.support.dask_cluster import ROOT, LoopbackCluster, wait_until


def _spec(seeds=(1, 2), duration=2.5, configs=("pure", "pd"), variations=("nominal", "step3@1")) -> CampaignSpec:
    return CampaignSpec(
        "paper", tuple(parse_config(c) for c in configs), expand_variations(variations), tuple(seeds), duration
    )


def _same_flights(a: run.CampaignResult, b: run.CampaignResult) -> None:
    fa, fb = a.doc["flights"], b.doc["flights"]
    assert [(f["index"], f["config"], f["variation"], f["seed"]) for f in fa] == [
        (f["index"], f["config"], f["variation"], f["seed"]) for f in fb
    ]
    for x, y in zip(fa, fb):
        assert x["error"] is None and y["error"] is None, (x["error"], y["error"])
        assert x["metrics"] == y["metrics"], x["index"]
    assert a.doc["aggregates"] == b.doc["aggregates"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with LoopbackCluster(tmp_path_factory.mktemp("dask")) as c:
        yield c


def _start(cwd, *args: str) -> subprocess.Popen:
    """The campaign CLI running with ``args``, its output (stdout and stderr) in one text pipe."""
    return subprocess.Popen(
        _cli(*args), env=_env(), cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def _resume(out, cwd) -> subprocess.CompletedProcess:
    """The CLI resuming the campaign in ``out`` on the local pool: the plan comes from the journal."""
    return subprocess.run(
        _cli("--resume", str(out), "-j", "2", "--no-figures", "--no-progress"),
        env=_env(),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_the_cluster_flies_what_the_local_pool_flies_flight_by_flight(cluster, tmp_path):
    spec = _spec()
    on_cluster = run.run_campaign(
        spec, None, tmp_path / "cluster", figures=False, progress=False, scheduler=cluster.address
    )
    pool = run.run_campaign(spec, 2, tmp_path / "pool", figures=False, progress=False)
    _same_flights(on_cluster, pool)
    c = on_cluster.doc["campaign"]
    assert c["workers"] == 2 and c["executor"] == f"dask {cluster.address}"
    with np.load(tmp_path / "cluster" / "traces.npz") as t1, np.load(tmp_path / "pool" / "traces.npz") as t2:
        assert sorted(t1.files) == sorted(t2.files)
        for k in t1.files:
            np.testing.assert_array_equal(t1[k], t2[k])


def test_a_worker_killed_halfway_has_its_flights_flown_elsewhere_with_the_same_results(tmp_path):
    spec = _spec(seeds=(1, 2, 3, 4), duration=8.0)
    n = 16
    killed: dict[str, object] = {}
    with LoopbackCluster(tmp_path / "dask") as c, c.client() as watch:

        def kill_one_busy_worker(outcome) -> None:
            if killed or len(seen) < n // 4:
                return
            busy = {addr: keys for addr, keys in watch.processing().items() if keys}
            addr, keys = next(iter(busy.items()))
            name = watch.scheduler_info()["workers"][addr]["name"]
            c.by_name[name].kill()  # SIGKILL: no goodbye to the scheduler
            killed.update(addr=addr, keys=list(keys))

        seen: list[int] = []
        result = run.run_campaign(
            spec,
            None,
            tmp_path / "out",
            figures=False,
            progress=False,
            scheduler=c.address,
            on_outcome=lambda o: (seen.append(o.index), kill_one_busy_worker(o)),
        )
        assert killed and killed["keys"], "no worker was killed while flying"
        assert sum(1 for w in c.workers if w.poll() is not None) == 1
    assert len(seen) == n and sorted(seen) == list(range(n))  # every flight once, the killed ones included
    pool = run.run_campaign(spec, 2, None, figures=False, progress=False)
    _same_flights(result, pool)


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "sim", "compare", *args]


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}


def _flight_lines(out) -> list[dict]:
    p = journal.path(out)
    if not p.exists():
        return []
    return [json.loads(x) for x in p.read_text().splitlines()[1:] if x.endswith("}")]


def test_a_campaign_stopped_by_sigint_resumes_flying_only_what_is_missing(cluster, tmp_path):
    out = tmp_path / "campaign"
    plan = ["-c", "pure", "bl:0.05", "pd", "-V", "nominal", "step3@1", "-n", "6", "--duration", "5"]
    n = 3 * 2 * 6
    p = _start(tmp_path, *plan, "--scheduler", cluster.address, "--out", str(out), "--no-figures", "--no-progress")
    try:
        wait_until(lambda: len(_flight_lines(out)) >= 4 or p.poll() is not None, timeout=120, every=0.01)
        p.send_signal(signal.SIGINT)
        text = p.communicate(timeout=60)[0]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, text
    assert "--resume" in text and not (out / "campaign.json").exists()
    before = _flight_lines(out)
    assert 4 <= len(before) < n
    # resumed on the local pool: the plan comes from the journal, only the missing flights fly
    r = _resume(out, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    said = " ".join(r.stdout.split())  # rich wraps lines at the terminal width
    assert f"{n - len(before)} flights in" in said and f"{len(before)} read back from the journal" in said
    after = _flight_lines(out)
    assert after[: len(before)] == before  # what was there stays as it was
    assert sorted(f["index"] for f in after) == list(range(n))  # nothing flown twice
    doc = json.loads((out / "campaign.json").read_text())
    assert doc["campaign"]["resumed_flights"] == len(before)
    whole = run.run_campaign(
        _spec(seeds=range(1, 7), duration=5.0, configs=("pure", "bl:0.05", "pd")),
        2,
        None,
        figures=False,
        progress=False,
    )
    assert [f["metrics"] for f in doc["flights"]] == [f["metrics"] for f in whole.doc["flights"]]


def test_a_lost_scheduler_ends_the_campaign_with_status_3_and_its_journal_kept(tmp_path):
    out = tmp_path / "campaign"
    with LoopbackCluster(tmp_path / "dask") as c:
        plan = ["-c", "pure", "pd", "-n", "10", "--duration", "8"]
        p = _start(tmp_path, *plan, "--scheduler", c.address, "--out", str(out), "--no-figures", "--no-progress")
        try:
            wait_until(lambda: len(_flight_lines(out)) >= 2 or p.poll() is not None, timeout=120, every=0.01)
            c.scheduler.kill()
            text = p.communicate(timeout=120)[0]
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert p.returncode == 3, text
    assert "scheduler lost" in text and "--resume" in text
    before = _flight_lines(out)
    assert 2 <= len(before) < 20
    r = _resume(out, tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert sorted(f["index"] for f in _flight_lines(out)) == list(range(20))
