"""The ULog writer and logger, read back by pyulog (the oracle): every message kind, PX4's topics, and an
in-process flight whose logged values match the simulator's truth."""

from __future__ import annotations

import io
import math
import subprocess
import sys
from dataclasses import replace
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from autopilot import sdlog
from autopilot.common.rotations import dcm_from_quat, quat_conj, quat_mul, rotation_angle
from autopilot.common.ulog import (
    DEFAULT_SYSTEM,
    INFO,
    WARNING,
    Field,
    Format,
    ULogError,
    ULogWriter,
    fields,
)
from autopilot.flight_controller import FlightController
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.params import ParamStore
from autopilot.ulog.logger import Logger, defaults, param_rows
from autopilot.ulog.topics import TOPICS, LogInput
from sim import runner
from sim.simulation import Simulation
from tests.support.ulog_topics import FLIGHT_TOPICS

pyulog = pytest.importorskip("pyulog")

POINT = Format("point", fields("float x; float y"))
SAMPLE = Format(
    "sample",
    (
        Field("uint64_t", "timestamp"),
        Field("int16_t", "n"),
        Field("float", "v", 3),
        Field(POINT, "where"),
        Field("bool", "ok"),
    ),
)


def _parse(data: bytes) -> pyulog.ULog:
    return pyulog.ULog(io.BytesIO(data))


def test_every_message_kind_reads_back_through_pyulog() -> None:
    buf = io.BytesIO()
    w = ULogWriter(buf, 1000, default_parameters=True)
    w.add_format(SAMPLE)
    w.info("sys_name", "PX4")
    w.info("time_ref_utc", -3600)
    w.info_multi("boot_console_output", "line one\n")
    w.info_multi("boot_console_output", "line two\n", continued=True)
    w.parameter("MPC_XY_P", 0.95, integer=False)
    w.parameter("SDLOG_MODE", 0, integer=True)
    w.parameter_default("MPC_XY_P", 0.9, integer=False, types=DEFAULT_SYSTEM)
    a = w.add_logged(SAMPLE, 0)
    b = w.add_logged(SAMPLE, 1)
    w.data(a, SAMPLE, (2000, -3, 1.0, 2.0, 3.0, 4.5, 5.5, True))
    w.data(b, SAMPLE, (2500, 7, 0.0, 0.0, 0.0, 0.0, 0.0, False))
    w.data(a, SAMPLE, (3000, 4, 1.5, 2.5, 3.5, 6.0, 7.0, False))
    w.logged_string(WARNING, "low battery", 2100)
    w.logged_string(INFO, "tagged", 2200, tag=5)
    w.parameter("MPC_XY_P", 1.25, integer=False)
    w.dropout(120)
    w.sync()
    u = _parse(buf.getvalue())
    assert u.start_timestamp == 1000
    assert u.msg_info_dict["sys_name"] == "PX4" and u.msg_info_dict["time_ref_utc"] == -3600
    assert u.msg_info_multiple_dict["boot_console_output"] == [["line one\n", "line two\n"]]
    assert u.initial_parameters["MPC_XY_P"] == pytest.approx(0.95) and u.initial_parameters["SDLOG_MODE"] == 0
    assert u.get_default_parameters(0)["MPC_XY_P"] == pytest.approx(0.9)
    assert [(t, n, v) for t, n, v in u.changed_parameters if n == "MPC_XY_P"][-1][2] == pytest.approx(1.25)
    d0 = u.get_dataset("sample", 0).data
    assert list(d0["timestamp"]) == [2000, 3000] and list(d0["n"]) == [-3, 4]
    assert list(d0["v[2]"]) == pytest.approx([3.0, 3.5]) and list(d0["where.y"]) == pytest.approx([5.5, 7.0])
    assert list(d0["ok"]) == [1, 0]
    assert list(u.get_dataset("sample", 1).data["n"]) == [7]
    assert [(m.log_level_str(), m.message) for m in u.logged_messages] == [("WARNING", "low battery")]
    assert [m.message for m in u.logged_messages_tagged[5]] == ["tagged"]
    assert [d.duration for d in u.dropouts] == [120]
    assert not u.has_data_appended


def test_definitions_close_at_the_first_subscription() -> None:
    w = ULogWriter(io.BytesIO(), 0)
    w.add_logged(SAMPLE)
    with pytest.raises(ULogError, match="after the definitions"):
        w.add_format(Format("late", fields("uint64_t timestamp")))
    with pytest.raises(ULogError, match="starts with uint64_t timestamp"):
        w.add_logged(POINT)
    with pytest.raises(ULogError, match="subscribed twice"):
        w.add_logged(SAMPLE)


def test_px4_topics_have_px4_names_and_fit_a_message() -> None:
    names = {t.fmt.name for t in TOPICS}
    assert names >= FLIGHT_TOPICS | {"manual_control_setpoint"}
    for t in TOPICS:
        assert t.fmt.packer.size < 65535 - 2


# --- the logger on an in-process flight ----------------------------------------------------------------------


def _fly(
    tmp_path: Path, mode: int, seconds: float, profile: int = sdlog.PROFILE_DEFAULT, clock=lambda: None
) -> tuple[Logger, list[tuple[int, tuple, tuple]]]:
    """The paper scenario flown in-process with a logger; returns it and the truth (t_us, position, q) per step."""
    sc = replace(runner.load("paper"), duration=seconds)
    sim = Simulation(sc)
    cfg = runner.flight_controller_config(sc)
    cfg = replace(cfg, logger=replace(cfg.logger, mode=mode, profile=profile))
    fc = FlightController(cfg, runner.mission(sc), auto_start=True)
    store = ParamStore(fc)
    logger = Logger(tmp_path, lambda: fc.config.logger, param_rows(store, defaults(store)), 1, clock=clock)
    truth = []
    while not sim.done:
        msgs = sim.sensor_messages()
        sensor, gps, odom = runner.through_codec(msgs)
        st = sim.state
        truth.append((sensor.time_usec, st.position, st.q))
        act, state = fc.step(sensor, gps, odom)
        logger.step(LogInput.of(fc, sensor.time_usec, gps, state.values, 1))
        sim.apply(act, state)
    logger.close()
    return logger, truth


def test_a_flight_logs_px4_topics_that_match_the_truth(tmp_path: Path) -> None:
    logger, truth = _fly(tmp_path, sdlog.ARMED_UNTIL_DISARM, 12.0)
    (path,) = logger.logs()
    assert path == tmp_path / "log" / "sess001" / "log001.ulg"
    u = pyulog.ULog(str(path))
    assert {d.name for d in u.data_list} >= {t.fmt.name for t in TOPICS if t.fmt.name != "manual_control_setpoint"}
    assert u.msg_info_dict["sys_name"] == "PX4" and u.msg_info_dict["ver_hw"] == "PX4_SITL"
    assert len(u.msg_info_dict["sys_uuid"]) == 32
    assert u.initial_parameters["SDLOG_MODE"] == 0 and "MPC_XY_VEL_MAX" in u.initial_parameters
    by_t = {t: (p, q) for t, p, q in truth}
    att = u.get_dataset("vehicle_attitude").data
    ts = att["timestamp"]
    assert np.all(np.diff(ts) == 50_000)  # PX4's 50 ms default interval, 20 Hz
    assert ts[0] == u.start_timestamp and (ts[-1] - ts[0]) / 1e6 > 11.5
    worst = 0.0
    for k, t in enumerate(ts):
        q = tuple(float(att[f"q[{i}]"][k]) for i in range(4))
        err = rotation_angle(dcm_from_quat(quat_mul(quat_conj(by_t[int(t)][1]), q)))
        worst = max(worst, err)
    assert worst < 1e-5  # truth feedback: the attitude flown on is the plant's, to float32
    lpos = u.get_dataset("vehicle_local_position").data
    for k, t in enumerate(lpos["timestamp"]):
        p = by_t[int(t)][0]
        assert math.dist((lpos["x"][k], lpos["y"][k], lpos["z"][k]), p) < 1e-4
    assert float(np.min(lpos["z"])) < -0.8  # the flight climbed to its first waypoint (1 m)
    imu = u.get_dataset("sensor_combined").data
    assert np.all(np.diff(imu["timestamp"]) == 10_000)  # every step
    # at rest, the first steps before the take-off thrust builds up, the accelerometer reads -g along body z
    assert abs(float(np.mean(imu["accelerometer_m_s2[2]"][:5])) + 9.81) < 0.05
    asmc = u.get_dataset("asmc_status").data
    assert np.all(np.isfinite(asmc["ka[0]"])) and float(np.max(asmc["ka[0]"])) > 0
    status = u.get_dataset("vehicle_status").data
    assert set(status["arming_state"]) == {2}  # SDLOG_MODE 0: armed to disarmed, the file holds the armed part


def test_logging_stops_at_disarm_and_starts_again_at_the_next_arming(tmp_path: Path) -> None:
    sc = replace(runner.load("paper"), duration=1.0)
    sim = Simulation(sc)
    fc = FlightController(runner.flight_controller_config(sc), runner.mission(sc))
    store = ParamStore(fc)
    logger = Logger(
        tmp_path,
        lambda: fc.config.logger,
        param_rows(store, defaults(store)),
        1,
        clock=lambda: datetime(2026, 12, 24, 5, 30, 0),
    )
    while not sim.done:
        msgs = sim.sensor_messages()
        sensor, gps, odom = runner.through_codec(msgs)
        if sim.k in (10, 60):
            assert fc.arm()[0]
        if sim.k in (40, 90):
            assert fc.disarm(force=True)[0]
        act, state = fc.step(sensor, gps, odom)
        logger.step(
            LogInput(sensor.time_usec, telemetry_from(fc, state.values), gps, fc.last_setpoint, None, state.values, 1)
        )
        sim.apply(act, state)
    logger.close()
    day = tmp_path / "log" / "2026-12-24"
    assert logger.logs() == [day / "05_30_00.ulg", day / "05_30_00_1.ulg"]
    spans = []
    for p in logger.logs():
        ts = pyulog.ULog(str(p)).get_dataset("sensor_combined").data["timestamp"]
        spans.append((int(ts[0]), int(ts[-1])))
    assert spans == [(100_000, 390_000), (600_000, 890_000)]


@pytest.mark.parametrize(("mode", "files"), [(sdlog.DISABLED, 0), (sdlog.BOOT_UNTIL_SHUTDOWN, 1)])
def test_sdlog_mode_off_and_from_boot(tmp_path: Path, mode: int, files: int) -> None:
    logger, _ = _fly(tmp_path, mode, 1.0)
    assert len(logger.logs()) == files
    if files:
        ts = pyulog.ULog(str(logger.logs()[0])).get_dataset("sensor_combined").data["timestamp"]
        assert ts[0] == 0  # from boot, before the auto-start arming


def test_high_rate_profile_logs_attitude_every_step(tmp_path: Path) -> None:
    logger, _ = _fly(tmp_path, sdlog.ARMED_UNTIL_DISARM, 1.0, profile=sdlog.PROFILE_HIGH_RATE)
    ts = pyulog.ULog(str(logger.logs()[0])).get_dataset("vehicle_attitude").data["timestamp"]
    assert np.all(np.diff(ts) == 10_000)


def test_pyulog_command_line_tools_read_the_file(tmp_path: Path) -> None:
    logger, _ = _fly(tmp_path, sdlog.ARMED_UNTIL_DISARM, 2.0)
    (path,) = logger.logs()
    bin_dir = Path(sys.executable).parent
    outputs = {}
    for tool, extra in (("ulog_info", []), ("ulog_params", []), ("ulog2csv", ["-o", str(tmp_path)])):
        out = subprocess.run(
            [str(bin_dir / tool), str(path), *extra], capture_output=True, text=True, check=True, timeout=60
        )
        assert "Traceback" not in out.stderr
        outputs[tool] = out.stdout
    assert "sys_name: PX4" in outputs["ulog_info"] and "vehicle_attitude" in outputs["ulog_info"]
    assert "SDLOG_MODE" in outputs["ulog_params"]
    csv = tmp_path / f"{path.stem}_vehicle_attitude_0.csv"
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:6] == ["timestamp", "timestamp_sample", "q[0]", "q[1]", "q[2]", "q[3]"]


def test_gcs_plot_reads_the_log_on_the_vehicle_time_axis(tmp_path: Path) -> None:
    from gcs.plot import load_any

    logger, truth = _fly(tmp_path, sdlog.ARMED_UNTIL_DISARM, 3.0)
    arrays, note = load_any(logger.logs()[0])
    assert note == "(from the vehicle's log at ~20 Hz)"
    by_t = {t: p for t, p, _ in truth}
    for k in (0, len(arrays["t"]) // 2, len(arrays["t"]) - 1):
        t_us = round(arrays["t"][k] * 1e6)
        held = [t for t in by_t if t <= t_us and t % 100_000 == 0][-1]  # vehicle_local_position: 10 Hz
        assert math.dist(arrays["position"][k], by_t[held]) < 1e-4
    assert set(arrays) >= {"t", "q", "q_ref", "position", "velocity", "Ka", "torque", "s"}
