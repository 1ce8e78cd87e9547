"""A session of any length keeps flat memory: the flight log stays on disk but for one block, the summary is
computed block by block, per-step statistics keep a fixed window, and the report is what it was for a short flight."""

from __future__ import annotations

import itertools
import json
import math
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest

from autopilot.common.simlink.messages import FLAG_ARMED, FLAG_FINISHED, STATE_SIZE, Slots
from autopilot.common.simlink.runtime import LoopStats, SampleWindow, percentiles_ms
from sim import flightlog, report, runner, scenario
from sim.flightlog import FlightLog
from sim.plant import PlantState
from sim.summary import quat_angle, summarize, summarize_blocks


def _reference_summary(log, n_waypoints: int, settle_time: float = 2.0) -> dict:
    """The summary metrics by the whole-flight array formulas (sim/summary.py at 19b1c8b): the reference the
    block-wise summary must match."""
    t = log["t"]
    sim_seconds = round(float(t[-1] + (t[1] - t[0])), 9)
    mask = (t >= settle_time) & np.isfinite(log["q_ref"]).all(axis=1)
    Ka, torque, flags = log["Ka"], log["torque"], log["flags"]
    finite_ka = np.isfinite(Ka).all(axis=1)
    flown = finite_ka & ((flags & FLAG_ARMED) != 0)
    sel = flown if flown.any() else finite_ka

    def rms_max(angle):
        deg = np.degrees(angle)
        return {"rms": float(np.sqrt(np.mean(deg**2))), "max": float(np.max(deg))}

    events = []
    for i in range(n_waypoints):
        idx = np.nonzero(log["waypoint"] > i)[0]
        events.append({"index": i, "reached_at_s": float(t[idx[0]]) if idx.size else None})
    q = log["q"]
    tilt = np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0))
    cmd = log["motor_cmd"]
    p = log["position"][-1]
    return {
        "sim_seconds": sim_seconds,
        "waypoints": events,
        "all_waypoints_reached": bool(n_waypoints == 0 or np.any(flags & FLAG_FINISHED)),
        "final_position": [p[1], p[0], -p[2]],
        "attitude_error_deg": rms_max(quat_angle(q[mask], log["q_ref"][mask])),
        "attitude_error_vs_raw_command_deg": rms_max(quat_angle(q[mask], log["q_cmd"][mask])),
        "attitude_error_window_s": [settle_time, sim_seconds],
        "ka_final": Ka[flown][-1].tolist() if flown.any() else (Ka[-1].tolist() if finite_ka[-1] else None),
        "ka_monotone": bool(np.all(np.diff(Ka[sel], axis=0) >= 0.0)) if finite_ka.any() else None,
        "torque_total_variation": float(np.nansum(np.abs(np.diff(torque, axis=0))) / sim_seconds),
        "max_tilt_deg": float(np.degrees(np.max(tilt))),
        "rotor_commands_valid": bool(np.all(np.isfinite(cmd)) and np.all((cmd >= 0) & (cmd <= 1))),
        "saturated_fraction": float(np.mean((flags & 4) != 0)),
    }


def _assert_metrics_match(summary: dict, reference: dict, exact: bool) -> None:
    for key, want in reference.items():
        got = summary[key]
        if exact:
            assert got == want, key
        else:
            assert json.dumps(got) == json.dumps(want) or got == pytest.approx(want, rel=1e-12, abs=1e-15), key


def _short_flight(monkeypatch, chunk: int, duration: float = 20.0):
    """The paper mission (cut to ``duration``), its log spilled to disk every ``chunk`` rows."""
    monkeypatch.setattr(flightlog, "_CHUNK", chunk)
    return runner.fly(replace(scenario.paper(), duration=duration))


# --- the log in memory and on disk ---------------------------------------------------------------------------------


def _state(k: int) -> tuple[PlantState, tuple[float, ...], tuple[float, ...]]:
    x = k * 1e-3
    st = PlantState((x, -x, 1.0), (0.1, 0.2, 0.3), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, x), (500.0,) * 4, False)
    return st, (0.5, 0.5, 0.5, 0.5), tuple(float(i) + x for i in range(STATE_SIZE))


def test_the_log_in_memory_stays_bounded_while_the_file_grows():
    log = FlightLog()
    tracemalloc.start()
    try:
        traced, on_disk = [], []
        for k in range(40_000):
            st, cmd, state = _state(k)
            log.append(k * 0.01, st, cmd, None)
            log.set_last_state(state)
            assert log.rows_in_memory <= flightlog._CHUNK + 1
            if k in (10_000, 40_000 - 1):
                traced.append(tracemalloc.get_traced_memory()[0])
                on_disk.append(log.bytes_on_disk)
    finally:
        tracemalloc.stop()
    assert len(log) == 40_000
    # 30 000 more rows: 15 MB more on disk (496 bytes a row), nothing more in memory than one block of tuples
    assert on_disk[1] - on_disk[0] > 30_000 * flightlog.WIDTH * 8 * 0.95
    assert on_disk[1] == (len(log) - log.rows_in_memory) * flightlog.WIDTH * 8
    assert traced[1] - traced[0] < 200_000, traced
    # and every row is still there
    a = log.arrays()
    assert a["t"].shape == (40_000,) and a["t"][-1] == pytest.approx(399.99)
    assert a["position"][12_345, 0] == pytest.approx(12.345) and a["thrust"][39_999] == pytest.approx(26 + 39.999)
    log.close()
    assert len(log) == 0


def test_save_writes_what_savez_of_the_arrays_writes(monkeypatch, tmp_path):
    monkeypatch.setattr(flightlog, "_CHUNK", 7)
    log = FlightLog()
    for k in range(61):
        st, cmd, state = _state(k)
        log.append(k * 0.01, st, cmd, state if k % 4 else None)  # some steps without a controller state (NaN)
    arrays = log.arrays()
    extra = np.arange(8.0).reshape(2, 4)
    flightlog.save(tmp_path / "reference.npz", arrays, waypoints_enu=extra)
    log.save(tmp_path / "log.npz", waypoints_enu=extra)
    with np.load(tmp_path / "reference.npz") as ref, np.load(tmp_path / "log.npz") as got:
        assert got.files == ref.files == [*flightlog.SCHEMA, "waypoints_enu"]
        for key in ref.files:
            assert got[key].dtype == ref[key].dtype and got[key].shape == ref[key].shape, key
            assert np.array_equal(got[key], ref[key], equal_nan=True), key
    blocks = list(log.blocks())
    assert [len(b["t"]) for b in blocks] == [7] * 8 + [5]
    for key in arrays:
        assert np.array_equal(np.concatenate([b[key] for b in blocks]), arrays[key], equal_nan=True), key
        assert np.array_equal(log.arrays(step=3)[key], arrays[key][::3], equal_nan=True), key


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_a_step_without_a_controller_state_logs_no_waypoint_and_no_flags(monkeypatch, tmp_path):
    monkeypatch.setattr(flightlog, "_CHUNK", 7)
    log = FlightLog()
    for k in range(20):
        st, cmd, state = _state(k)
        log.append(k * 0.01, st, cmd, None if k % 3 == 0 else state)
    log.save(tmp_path / "log.npz")
    missing = np.arange(20) % 3 == 0
    with np.load(tmp_path / "log.npz") as saved:
        blocks = {k: np.concatenate([b[k] for b in log.blocks()]) for k in ("waypoint", "flags")}
        for arrays in (log.arrays(), saved, blocks):
            wp, flags = arrays["waypoint"], arrays["flags"]
            assert wp.dtype == flags.dtype == int
            assert (wp[missing] == -1).all() and (flags[missing] == 0).all()
            # _state puts slot index + k·1e-3 in every slot: the logged int is the slot index
            assert (wp[~missing] == Slots.waypoint).all() and (flags[~missing] == Slots.flags).all()


def test_an_empty_log_saves_every_key(tmp_path):
    FlightLog().save(tmp_path / "log.npz")
    with np.load(tmp_path / "log.npz") as f:
        assert f.files == list(flightlog.SCHEMA) and f["position"].shape == (0, 3) and f["flags"].dtype == int


# --- the summary over blocks -----------------------------------------------------------------------------------------


def test_one_block_gives_exactly_the_array_formulas():
    result = _flight_in_memory()
    s = summarize(result.log, scenario="paper", controller="asmc", n_waypoints=3, wall_seconds=1.0)
    _assert_metrics_match(s, _reference_summary(result.log, 3), exact=True)


def _flight_in_memory():
    """The 30 s paper flight with its whole log in one block."""
    from tests.support.helpers import paper_flight

    return paper_flight()


@pytest.mark.parametrize("chunk", [1, 333, 1024])
def test_the_summary_over_blocks_is_the_summary_of_the_whole_flight(monkeypatch, chunk):
    result = _short_flight(monkeypatch, chunk, duration=8.0 if chunk == 1 else 30.0)
    arrays = result.flight_log.arrays()
    assert len(list(result.flight_log.blocks())) > 1
    _assert_metrics_match(result.summary, _reference_summary(arrays, 3), exact=False)
    again = summarize_blocks(
        result.flight_log.blocks(), scenario="paper", controller="asmc", n_waypoints=3, wall_seconds=1.0
    )
    assert again["attitude_error_deg"] == result.summary["attitude_error_deg"]


def test_summary_edge_cases_across_blocks():
    """Gains that go NaN when disarmed, a decrease that straddles a block boundary, NaN torques at a boundary."""
    n = 12
    base = {k: np.zeros((n,) if c == 1 else (n, c)) for k, (c, _) in flightlog.SCHEMA.items()}
    base["t"] = np.arange(n) * 0.5
    base["q"][:, 0] = base["q_ref"][:, 0] = base["q_cmd"][:, 0] = 1.0
    base["Ka"] = np.repeat(np.arange(n, dtype=float)[:, None], 3, axis=1)
    base["Ka"][6] -= 1.5  # decreases from row 5 to row 6
    base["Ka"][10:] = np.nan
    base["torque"] = np.sin(np.outer(base["t"], [1.0, 2.0, 3.0]))
    base["torque"][3:5] = np.nan
    base["flags"] = np.where(np.arange(n) < 9, FLAG_ARMED, 0).astype(int)
    base["waypoint"] = np.array([0] * 4 + [1] * 5 + [2] * 3)
    base["motor_cmd"][:] = 0.5
    whole = summarize(base, scenario="x", controller="asmc", n_waypoints=3, wall_seconds=1.0)
    _assert_metrics_match(whole, _reference_summary(base, 3), exact=True)
    assert whole["ka_monotone"] is False and whole["ka_final"] == [8.0, 8.0, 8.0]
    for cut in ([6], [5], [4], [3, 9], list(range(1, n))):
        edges = [0, *cut, n]
        blocks = [{k: v[a:b] for k, v in base.items()} for a, b in itertools.pairwise(edges)]
        s = summarize_blocks(blocks, scenario="x", controller="asmc", n_waypoints=3, wall_seconds=1.0)
        _assert_metrics_match(s, _reference_summary(base, 3), exact=False)


# --- the report -----------------------------------------------------------------------------------------------------


def test_the_report_of_a_short_flight_is_unchanged(monkeypatch, tmp_path):
    pytest.importorskip("matplotlib")
    result = _short_flight(monkeypatch, 500, duration=30.0)
    assert result.summary["log"] == {"rows": 3000, "span_s": [0.0, 30.0], "figure_every_nth_row": 1}
    written = report.write_report(result, tmp_path)
    assert [p.name for p in written] == ["summary.json", "log.npz", "figure.png"]
    assert (tmp_path / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    reference = result.log  # the arrays, built from the same log
    with np.load(tmp_path / "log.npz") as f:
        assert f.files == [*flightlog.SCHEMA, "waypoints_enu"]
        for key in flightlog.SCHEMA:
            assert f[key].dtype == reference[key].dtype and np.array_equal(f[key], reference[key], equal_nan=True)
        assert np.array_equal(f["waypoints_enu"], np.asarray(scenario.paper().waypoints))
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["all_waypoints_reached"] and summary["sim_seconds"] == 30.0
    _assert_metrics_match(summary, json.loads(json.dumps(_reference_summary(reference, 3))), exact=False)


def test_a_long_flights_figure_is_decimated_and_says_so(monkeypatch, tmp_path):
    pytest.importorskip("matplotlib")
    import sim.figure

    drawn = {}
    real = sim.figure.write_figure

    def spy(arrays, path, title=""):
        drawn.update(rows=len(arrays["t"]), title=title, t=arrays["t"])
        return real(arrays, path, title=title)

    monkeypatch.setattr(sim.figure, "write_figure", spy)
    monkeypatch.setattr(report, "FIGURE_ROWS", 400)
    result = _short_flight(monkeypatch, 256, duration=20.0)
    assert result.summary["log"]["figure_every_nth_row"] == 5
    report.write_report(result, tmp_path)
    assert drawn["rows"] == 400 and drawn["title"].endswith("(1 sample in 5)")
    assert np.allclose(np.diff(drawn["t"]), 0.05)
    with np.load(tmp_path / "log.npz") as f:
        assert f["t"].shape == (2000,)  # the file keeps every step


# --- per-step statistics ----------------------------------------------------------------------------------------------


def test_a_sample_window_keeps_the_newest_samples_and_counts_all():
    w = SampleWindow(5)
    assert len(w) == 0 and percentiles_ms(w) is None
    for x in [9.0, 1.0, 2.0]:
        w.append(x)
    assert w.values().tolist() == [9.0, 1.0, 2.0] and percentiles_ms(w)["n"] == 3
    for x in range(3, 10):
        w.append(float(x) / 10)
    assert len(w) == 5 and w.count == 10 and w.values().tolist() == [0.5, 0.6, 0.7, 0.8, 0.9]
    p = percentiles_ms(w)
    assert p["n"] == 5 and p["n_total"] == 10 and p["max"] == 9000.0 and p["p50"] == pytest.approx(700.0)
    assert list(w) == [0.5, 0.6, 0.7, 0.8, 0.9]


def test_a_sample_window_allocates_once():
    w = SampleWindow(100_000)
    tracemalloc.start()
    try:
        w.append(1.0)
        first = tracemalloc.get_traced_memory()[0]
        for _ in range(250_000):
            w.append(0.5)
        assert tracemalloc.get_traced_memory()[0] - first < 10_000
    finally:
        tracemalloc.stop()
    assert math.isclose(w.max, 1.0) and w.count == 250_001


def test_loop_stats_summary_from_windows():
    stats = LoopStats(0.01)
    for i in range(1000):
        stats.periods.append(0.01 + (0.001 if i % 100 == 0 else 0.0))
        stats.latencies.append(0.002)
    s = stats.summary()
    assert s["period_ms"]["n"] == 1000 and s["period_error_ms"]["max"] == pytest.approx(1.0)
    assert s["sensor_to_actuator_latency_ms"]["p50"] == pytest.approx(2.0)


def test_a_window_gives_its_newest_samples_in_order_before_and_after_it_wraps():
    w = SampleWindow(5)
    for x in range(3):
        w.append(float(x))
    assert w.values(2).tolist() == [1.0, 2.0] and w.values(9).tolist() == [0.0, 1.0, 2.0]
    for x in range(3, 8):
        w.append(float(x))
    assert w.values().tolist() == [3.0, 4.0, 5.0, 6.0, 7.0]
    assert [w.values(n).tolist() for n in (0, 1, 3, 5)] == [[], [7.0], [5.0, 6.0, 7.0], [3.0, 4.0, 5.0, 6.0, 7.0]]


def test_loop_stats_summary_of_the_newest_samples_only():
    stats = LoopStats(0.01)
    for i in range(1000):
        stats.periods.append(0.02 if i < 500 else 0.01)  # late at first, on time for the newest 500
    recent, whole = stats.summary(500), stats.summary()
    assert recent["period_error_ms"]["max"] == pytest.approx(0.0) and recent["period_ms"]["n"] == 500
    assert recent["period_ms"]["n_total"] == 1000 and recent["period_ms"]["max"] == pytest.approx(20.0)
    assert whole["period_error_ms"]["p50"] == pytest.approx(5.0)
