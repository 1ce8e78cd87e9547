"""The campaign journal (sim/campaign/journal.py): every flight appended as it arrives and read back to the bit,
a torn last line dropped and flown again, resume flying only what is missing, a changed plan refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

from autopilot.common.exitcodes import ExitCode
from sim.campaign import cli, journal, run
from sim.campaign.spec import CampaignError, CampaignSpec, expand_variations, parse_config
from sim.campaign.worker import FlightOutcome

SHORT = 2.5


def _spec(seeds=(1, 2), configs=("pure", "pd")) -> CampaignSpec:
    return CampaignSpec("paper", tuple(parse_config(c) for c in configs), expand_variations(["nominal"]),
                        tuple(seeds), SHORT)  # fmt: skip


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole")
    return run.run_campaign(_spec(), 2, out, figures=False, progress=False), out


def _copy_journal(src, dst, keep_lines: int | None = None, tear: bool = False):
    dst.mkdir()
    lines = journal.path(src).read_bytes().splitlines(keepends=True)
    data = b"".join(lines if keep_lines is None else lines[:keep_lines])
    if tear:
        data += lines[keep_lines][: len(lines[keep_lines]) // 2]  # half a line: a crash in the middle of a write
    journal.path(dst).write_bytes(data)


def test_the_journal_holds_every_flight_to_the_bit(whole):
    result, out = whole
    c = journal.read(journal.path(out))
    assert journal.fingerprint(c.spec.plan()[1]) == c.fingerprint == journal.fingerprint(_spec().plan()[1])
    assert sorted(c.outcomes) == [0, 1, 2, 3]
    doc = json.loads((out / "campaign.json").read_text())
    for f in doc["flights"]:
        o = c.outcomes[f["index"]]
        assert json.loads(json.dumps(o.metrics)) == f["metrics"] and o.error is None
    with np.load(out / "traces.npz") as t:
        for i, o in c.outcomes.items():
            np.testing.assert_array_equal(o.trace, t[f"flight{i}"])


def test_a_torn_last_line_is_dropped_and_its_flight_flown_again(whole, tmp_path):
    result, out = whole
    dst = tmp_path / "torn"
    _copy_journal(out, dst, keep_lines=3, tear=True)  # header + 2 flights + half of the third
    # the two whole flight lines: the first two flights to arrive, which in a pool of two need not be 0 and 1
    first_two = [json.loads(x)["index"] for x in journal.path(out).read_text().splitlines()[1:3]]
    assert sorted(journal.read(journal.path(dst)).outcomes) == sorted(first_two)
    flown: list[int] = []
    r = run.run_campaign(
        None, 2, dst, figures=False, progress=False, resume=True, on_outcome=lambda o: flown.append(o.index)
    )
    assert r.resumed == 2 and len(flown) == 2
    assert [f["metrics"] for f in r.doc["flights"]] == [f["metrics"] for f in result.doc["flights"]]
    lines = journal.path(dst).read_text().splitlines()
    assert len(lines) == 5 and all(json.loads(x) for x in lines)  # the torn half is gone, nothing twice


def test_a_finished_journal_resumes_without_flying(whole, tmp_path):
    result, out = whole
    dst = tmp_path / "done"
    _copy_journal(out, dst)
    flown: list[int] = []
    r = run.run_campaign(
        None, 1, dst, figures=False, progress=False, resume=True, on_outcome=lambda o: flown.append(o.index)
    )
    assert not flown and r.resumed == 4
    assert [f["metrics"] for f in r.doc["flights"]] == [f["metrics"] for f in result.doc["flights"]]


def test_an_unfinished_campaign_is_not_overwritten_and_a_changed_plan_is_refused(whole, tmp_path):
    _, out = whole
    dst = tmp_path / "half"
    _copy_journal(out, dst, keep_lines=2)
    with pytest.raises(CampaignError, match="unfinished campaign"):
        run.run_campaign(_spec(), 1, dst, figures=False, progress=False)
    with pytest.raises(CampaignError, match="differs"):
        run.run_campaign(_spec(seeds=(1, 3)), 1, dst, figures=False, progress=False, resume=True)
    head, *rest = journal.path(dst).read_text().splitlines(keepends=True)
    h = json.loads(head)
    h["fingerprint"] = "0" * 64
    journal.path(dst).write_text(json.dumps(h) + "\n" + "".join(rest))
    with pytest.raises(CampaignError, match="differs"):
        run.run_campaign(None, 1, dst, figures=False, progress=False, resume=True)
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / journal.NAME).write_text("{}\n")
    with pytest.raises(CampaignError, match="not a campaign journal"):
        journal.read(tmp_path / "empty" / journal.NAME)


def test_a_flight_that_raised_is_recorded_with_its_error(tmp_path):
    spec = _spec(seeds=(1,), configs=("pure",))
    flights = spec.plan()[1]
    j = journal.Journal.start(tmp_path, spec, flights)
    j.append(FlightOutcome(0, None, np.zeros((2, 0), np.float32), 0.5, "Traceback ...\nZeroDivisionError"))
    j.close()
    o = journal.read(journal.path(tmp_path)).outcomes[0]
    assert o.metrics is None and o.error.endswith("ZeroDivisionError") and o.trace.shape == (2, 0)


def test_resume_takes_its_plan_from_the_journal_only(tmp_path, capsys):
    assert cli.main(["--resume", str(tmp_path), "-c", "pure"]) == ExitCode.USAGE
    assert "cannot change it" in capsys.readouterr().err
    assert cli.main(["--resume", str(tmp_path / "none"), "--no-progress"]) == ExitCode.USAGE


def test_a_local_worker_killed_halfway_has_its_flights_flown_by_a_new_pool(whole, tmp_path):
    import os
    import signal

    psutil = pytest.importorskip("psutil")
    result, _ = whole
    seen: list[int] = []
    killed: list[int] = []

    def kill_a_worker(o) -> None:
        seen.append(o.index)
        if killed:
            return
        # the pool's workers are the fork server's children, grandchildren of this process
        for server in psutil.Process().children():
            for worker in server.children():
                os.kill(worker.pid, signal.SIGKILL)
                killed.append(worker.pid)
                return

    r = run.run_campaign(_spec(), 2, tmp_path / "out", figures=False, progress=False, on_outcome=kill_a_worker)
    assert killed, "no worker to kill"
    assert sorted(seen) == [0, 1, 2, 3]
    assert [f["metrics"] for f in r.doc["flights"]] == [f["metrics"] for f in result.doc["flights"]]


def test_a_campaign_being_flown_cannot_be_flown_or_resumed_by_another_process(whole, tmp_path):
    _, out = whole
    dst = tmp_path / "busy"
    _copy_journal(out, dst, keep_lines=2)
    spec = _spec()
    flights = spec.plan()[1]
    holder = journal.Journal.resume(dst, flights, journal.read(journal.path(dst)).whole)
    try:
        with pytest.raises(CampaignError, match="another process"):
            run.run_campaign(None, 1, dst, figures=False, progress=False, resume=True)
    finally:
        holder.close()
