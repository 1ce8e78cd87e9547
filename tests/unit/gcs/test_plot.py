"""gcs.plot: Fig. 2 from a MAVLink tlog (written here with pymavlink's own encoder), a run log or a report dir."""

from __future__ import annotations

import math
import struct
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("matplotlib")


from scipy.spatial.transform import Rotation

from autopilot.common.geo import GeoPoint, ned_to_geodetic
from autopilot.common.mavlink_dialect import mavutil
from gcs.plot import PlotError, load_any, plot, tlog_arrays
from sim.figure import PANEL_TITLES

m = mavutil.mavlink
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
HOME = GeoPoint(47.397742, 8.545594, 488.0)
WAYPOINTS = [(0.0, 0.0, 1.0, 0.5236), (5.0, 0.0, 1.0, 0.5236), (5.0, 5.0, 1.0, 0.0)]  # ENU x, y, z, heading
BOOT_MS = 10_000  # vehicle time of the first attitude sample
WALL_US = 1_700_000_000_000_000  # tlog (wall clock) time of the first frame, unrelated to vehicle time
N_ATT = 150  # 3 s at 50 Hz


def yaw_ramp(t: np.ndarray) -> np.ndarray:
    """A yaw ramp through ±π (NED, rad)."""
    return np.arctan2(np.sin(2.5 + 0.8 * t), np.cos(2.5 + 0.8 * t))


def quat_wxyz(roll, pitch, yaw) -> np.ndarray:
    xyzw = Rotation.from_euler("ZYX", np.column_stack([yaw, pitch, roll])).as_quat()
    return np.asarray(xyzw)[..., [3, 0, 1, 2]]


def ka_value(k: int) -> tuple[float, float, float]:
    return (0.5 + 0.25 * k, 1.0 + 0.5 * k, 2.0 + k)


class TlogWriter:
    """Frames as a tlog holds them: 8-byte big-endian wall-clock µs, then the MAVLink packet."""

    def __init__(self, path) -> None:
        self.f = open(path, "wb")
        self.mavs: dict[int, object] = {}

    def __call__(self, wall_us: int, sysid: int, msg) -> None:
        if sysid not in self.mavs:
            mav = m.MAVLink(self.f, srcSystem=sysid, srcComponent=1 if sysid < 255 else 190)
            mav.robust_parsing = True
            self.mavs[sysid] = mav
        self.f.write(struct.pack(">Q", wall_us) + msg.pack(self.mavs[sysid]))

    def close(self) -> None:
        self.f.close()


def heartbeat(autopilot: int = m.MAV_AUTOPILOT_PX4):
    kind = m.MAV_TYPE_GCS if autopilot == m.MAV_AUTOPILOT_INVALID else m.MAV_TYPE_QUADROTOR
    return m.MAVLink_heartbeat_message(kind, autopilot, 0, 0, m.MAV_STATE_ACTIVE, 3)


def write_flight(path, mission: bool = True, second_system: bool = True) -> None:
    """A GCS heartbeat, vehicle 1 (PX4 quadrotor) with attitude at 50 Hz, target/position/ASMC debug at 10 Hz,
    a downloaded mission and home; optionally vehicle 2 with constant yaw 1 rad at 25 Hz."""
    w = TlogWriter(path)
    w(WALL_US, 255, heartbeat(m.MAV_AUTOPILOT_INVALID))
    w(WALL_US + 1, 1, heartbeat())
    if second_system:
        w(WALL_US + 2, 2, heartbeat())
    if mission:
        w(
            WALL_US + 3,
            1,
            m.MAVLink_home_position_message(
                round(HOME.lat * 1e7),
                round(HOME.lon * 1e7),
                round(HOME.alt * 1000),
                0,
                0,
                0,
                [1, 0, 0, 0],
                0,
                0,
                0,
                BOOT_MS * 1000,
            ),
        )
        w(WALL_US + 4, 1, m.MAVLink_mission_count_message(255, 190, len(WAYPOINTS), 0))
        for seq, (x, y, z, heading) in enumerate(WAYPOINTS):
            g = ned_to_geodetic(HOME, y, x, -z)
            yaw = math.degrees(math.atan2(math.sin(math.pi / 2 - heading), math.cos(math.pi / 2 - heading)))
            w(
                WALL_US + 5 + seq,
                1,
                m.MAVLink_mission_item_int_message(
                    255,
                    190,
                    seq,
                    m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                    m.MAV_CMD_NAV_WAYPOINT,
                    int(seq == 0),
                    1,
                    0.0,
                    0.5,
                    0.0,
                    yaw,
                    round(g.lat * 1e7),
                    round(g.lon * 1e7),
                    z,
                    0,
                ),
            )
    for k in range(N_ATT):
        ms = BOOT_MS + 20 * k
        t = ms * 1e-3
        wall = WALL_US + 1_000_000 + 37_000 * k  # a wall clock running at another pace
        q = quat_wxyz(0.02, -0.01, yaw_ramp(np.array([t]))[0])[0]
        w(wall, 1, m.MAVLink_attitude_quaternion_message(ms, *q, 0.0, 0.0, 0.0, [0.0, 0.0, 0.0, 0.0]))
        if k % 5 == 0:
            j = k // 5
            qr = quat_wxyz(0.0, 0.0, yaw_ramp(np.array([t]))[0])[0]
            w(wall + 1, 1, m.MAVLink_attitude_target_message(ms, 0, list(qr), 0.0, 0.0, 0.0, 0.5))
            if t >= BOOT_MS * 1e-3 + 0.5:  # position starts half a second after attitude
                w(wall + 2, 1, m.MAVLink_local_position_ned_message(ms, 0.1 * j, 0.2 * j, -1.0, 0, 0, 0))
            w(wall + 3, 1, m.MAVLink_debug_vect_message(b"ASMC_KA", ms * 1000, *ka_value(j)))
            w(wall + 4, 1, m.MAVLink_debug_vect_message(b"ASMC_TQ", ms * 1000, 0.01, -0.02, 0.003))
            w(wall + 5, 1, m.MAVLink_debug_vect_message(b"ASMC_S", ms * 1000, 0.1, 0.2, 0.3))
            w(wall + 6, 1, m.MAVLink_debug_vect_message(b"OTHER", ms * 1000, 9.0, 9.0, 9.0))
        if second_system and k % 2 == 0:
            w(
                wall + 7,
                2,
                m.MAVLink_attitude_quaternion_message(
                    ms + 7, *quat_wxyz(0.0, 0.0, 1.0)[0], 0.0, 0.0, 0.0, [0.0, 0.0, 0.0, 0.0]
                ),
            )
    w.close()


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    path = tmp_path_factory.mktemp("tlog") / "flight.tlog"
    write_flight(path)
    return path


@pytest.fixture(scope="module")
def arrays(flight):
    return tlog_arrays(flight)


def test_shapes_and_vehicle_time_base(arrays):
    n = N_ATT
    assert arrays["t"].shape == (n,)
    assert arrays["q"].shape == (n, 4)
    for key in ("q_ref", "position", "velocity"):
        assert arrays[key].shape[0] == n
    for key in ("Ka", "torque", "s"):
        assert arrays[key].shape == (n, 3)
    assert arrays["q_ref"].shape == (n, 4)
    assert arrays["position"].shape == (n, 3)
    # seconds from the vehicle's boot, 50 Hz, not the tlog's wall clock
    np.testing.assert_allclose(arrays["t"], (BOOT_MS + 20 * np.arange(n)) * 1e-3, atol=1e-9)


def test_yaw_matches_ramp(arrays):
    q = arrays["q"]
    yaw, pitch, roll = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("ZYX").T
    err = np.angle(np.exp(1j * (yaw - yaw_ramp(arrays["t"]))))
    assert np.max(np.abs(err)) < 1e-5
    np.testing.assert_allclose(roll, 0.02, atol=1e-5)
    np.testing.assert_allclose(pitch, -0.01, atol=1e-5)
    assert np.ptp(np.unwrap(yaw)) > 2.0  # the ramp really turned, through ±π


def test_series_are_zero_order_held(arrays):
    t = arrays["t"]
    k = np.arange(N_ATT)
    expected = np.array([ka_value(j) for j in k // 5])  # debug at every 5th attitude sample, held in between
    np.testing.assert_allclose(arrays["Ka"], expected, rtol=1e-6)
    np.testing.assert_allclose(arrays["torque"], np.tile([0.01, -0.02, 0.003], (N_ATT, 1)), rtol=1e-6)
    np.testing.assert_allclose(arrays["s"], np.tile([0.1, 0.2, 0.3], (N_ATT, 1)), rtol=1e-6)
    # position begins 0.5 s in: NaN before its first message, held afterwards
    before = t < BOOT_MS * 1e-3 + 0.5
    assert np.isnan(arrays["position"][before]).all()
    assert np.isfinite(arrays["position"][~before]).all()
    np.testing.assert_allclose(arrays["position"][~before, 0], 0.1 * (k[~before] // 5), rtol=1e-6)
    yaw_ref = Rotation.from_quat(arrays["q_ref"][:, [1, 2, 3, 0]]).as_euler("ZYX")[:, 0]
    held = yaw_ramp(t[(k // 5) * 5])
    assert np.max(np.abs(np.angle(np.exp(1j * (yaw_ref - held))))) < 1e-5


def test_mission_waypoints_in_enu(arrays):
    wps = arrays["waypoints_enu"]
    assert wps.shape == (len(WAYPOINTS), 4)
    np.testing.assert_allclose(wps[:, :3], np.array(WAYPOINTS)[:, :3], atol=0.02)
    np.testing.assert_allclose(wps[:, 3], np.array(WAYPOINTS)[:, 3], atol=1e-5)


def test_second_system_selected_by_sysid(flight, arrays):
    other = tlog_arrays(flight, sysid=2)
    assert other["t"].shape == (N_ATT // 2,)
    np.testing.assert_allclose(other["t"], (BOOT_MS + 7 + 40 * np.arange(N_ATT // 2)) * 1e-3, atol=1e-9)
    yaw = Rotation.from_quat(other["q"][:, [1, 2, 3, 0]]).as_euler("ZYX")[:, 0]
    np.testing.assert_allclose(yaw, 1.0, atol=1e-5)
    for key in ("Ka", "position", "q_ref", "waypoints_enu"):
        assert key not in other
    # the default (system 1) saw none of system 2's samples
    assert not np.isin(arrays["t"], other["t"]).any()
    with pytest.raises(PlotError, match=r"system 3"):
        tlog_arrays(flight, sysid=3)


def test_attitude_euler_fallback_and_no_mission(tmp_path):
    path = tmp_path / "euler.tlog"
    w = TlogWriter(path)
    w(WALL_US, 1, heartbeat())
    yaws = np.linspace(-1.0, 1.0, 20)
    for k, yaw in enumerate(yaws):
        w(WALL_US + 1000 * k, 1, m.MAVLink_attitude_message(100 * k, 0.1, 0.05, yaw, 0.0, 0.0, 0.0))
    w.close()
    out, note = load_any(path)
    assert set(out) == {"t", "q"}
    ref = quat_wxyz(np.full(20, 0.1), np.full(20, 0.05), yaws)
    dot = np.abs(np.sum(out["q"] * ref, axis=1))
    np.testing.assert_allclose(dot, 1.0, atol=1e-6)
    assert note == "(from telemetry at ~10 Hz)"


def test_load_any_note_and_plot(flight, tmp_path):
    log, note = load_any(flight)
    assert note == "(from telemetry at ~50 Hz)"
    assert log["t"].shape == (N_ATT,)
    out = tmp_path / "fig2.png"
    titles = plot(flight, out)
    assert titles == list(PANEL_TITLES)
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_report_directory_with_tlog(flight, tmp_path):
    (tmp_path / "flight.tlog").write_bytes(flight.read_bytes())
    log, note = load_any(tmp_path)
    assert note == "(from telemetry at ~50 Hz)"
    assert log["q"].shape == (N_ATT, 4)


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    from sim import report, runner, scenario

    out = tmp_path_factory.mktemp("report")
    result = runner.fly(replace(scenario.load("paper"), duration=2.0))
    report.write_report(result, out, figure=False)
    return out


def test_run_log_npz_and_report_directory(report_dir, flight, tmp_path):
    log, note = load_any(report_dir / "log.npz")
    assert note is None
    n = log["t"].shape[0]
    assert n > 0 and log["q"].shape == (n, 4) and log["Ka"].shape == (n, 3)
    assert log["waypoints_enu"].shape[1] == 4
    (report_dir / "other.tlog").write_bytes(flight.read_bytes())  # log.npz is preferred over a tlog
    log2, note2 = load_any(report_dir)
    assert note2 is None and log2["t"].shape == (n,)
    out = tmp_path / "run.png"
    assert plot(report_dir, out, title="paper run") == list(PANEL_TITLES)
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_bad_inputs_name_the_file(tmp_path):
    missing = tmp_path / "missing.tlog"
    for fn in (tlog_arrays, load_any):
        with pytest.raises(PlotError, match=r"missing\.tlog"):
            fn(missing)
    with pytest.raises(PlotError, match=r"missing\.tlog"):
        plot(missing, tmp_path / "x.png")

    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    with pytest.raises(PlotError, match=r"empty\.tlog.*no vehicle"):
        load_any(empty)

    garbage = tmp_path / "garbage.tlog"
    garbage.write_bytes(np.random.default_rng(1).integers(0, 256, 20000, dtype=np.uint8).tobytes())
    with pytest.raises(PlotError, match=r"garbage\.tlog.*no vehicle"):
        load_any(garbage)

    only_hb = tmp_path / "heartbeat.tlog"
    w = TlogWriter(only_hb)
    w(WALL_US, 1, heartbeat())
    w.close()
    with pytest.raises(PlotError, match=r"heartbeat\.tlog.*no attitude"):
        tlog_arrays(only_hb)

    gcs_only = tmp_path / "gcs.tlog"
    w = TlogWriter(gcs_only)
    w(WALL_US, 255, heartbeat(m.MAV_AUTOPILOT_INVALID))
    w.close()
    with pytest.raises(PlotError, match=r"gcs\.tlog.*no vehicle"):
        tlog_arrays(gcs_only)

    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    with pytest.raises(PlotError, match=r"notes\.txt"):
        load_any(text)

    bad_npz = tmp_path / "log.npz"
    bad_npz.write_bytes(b"not a zip")
    with pytest.raises(PlotError, match=r"log\.npz"):
        load_any(bad_npz)

    empty_dir = tmp_path / "report"
    empty_dir.mkdir()
    with pytest.raises(PlotError, match=r"report"):
        load_any(empty_dir)
