"""Tests for sim.figure.write_figure (Fig. 2 panel rendering)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from sim.figure import write_figure

EXPECTED_TITLES = [
    "Trajectory",
    "Altitude",
    "Torque command",
    "Adaptive gains",
    "Roll / pitch",
    "Yaw",
]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _yaw_quat(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """ZYX Euler -> scalar-first quaternion, vectorised."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=1,
    )


def _synthetic_log(n: int = 500, pd: bool = False) -> dict[str, np.ndarray]:
    dt = 0.02
    t = np.arange(n) * dt
    s = t / t[-1]
    # ENU path through (0,0) -> (5,0) -> (5,5) at 1 m altitude.
    east = np.where(s < 0.5, 10 * s, 5.0)
    north = np.where(s < 0.5, 0.0, 10 * (s - 0.5))
    up = 1.0 - np.exp(-t / 0.5)
    position = np.stack([north, east, -up], axis=1)
    velocity = np.gradient(position, dt, axis=0)

    roll = 0.05 * np.sin(2 * np.pi * 0.5 * t)
    pitch = 0.04 * np.cos(2 * np.pi * 0.3 * t)
    # NED yaw: heading 0.5236 rad CCW from east == 60 deg clockwise from north,
    # then a turn crossing +-180 deg to exercise unwrapping.
    yaw_cmd = np.where(s < 0.5, np.radians(60.0), np.radians(60.0) + np.radians(150.0))
    yaw_cmd = np.arctan2(np.sin(yaw_cmd), np.cos(yaw_cmd))
    yaw_ref = np.radians(60.0) + np.radians(150.0) * np.clip((s - 0.5) * 8, 0, 1)
    yaw = yaw_ref - 0.02 * np.sin(t)
    q = _yaw_quat(roll, pitch, yaw)
    q_ref = _yaw_quat(roll * 1.1, pitch * 1.1, yaw_ref)
    q_cmd = _yaw_quat(roll * 1.2, pitch * 1.2, yaw_cmd)

    rng = np.random.default_rng(0)
    torque = 0.05 * np.sign(np.sin(2 * np.pi * 20 * t))[:, None] * rng.uniform(0.5, 1.0, (n, 3))
    ka = np.stack([0.1 + 0.5 * s, 0.1 + 0.4 * s, 0.05 + 0.2 * s], axis=1)
    if pd:
        ka = np.full((n, 3), np.nan)

    return {
        "t": t,
        "position": position,
        "velocity": velocity,
        "q": q,
        "q_ref": q_ref,
        "q_cmd": q_cmd,
        "omega": np.zeros((n, 3)),
        "rate_ref": np.zeros((n, 3)),
        "s": 0.01 * rng.standard_normal((n, 3)),
        "Ka": ka,
        "torque": torque,
        "gibbs": np.zeros((n, 3)),
        "rotors": np.full((n, 4), 800.0),
        "motor_cmd": np.full((n, 4), 0.5),
        "thrust": np.full(n, 9.81),
        "waypoint": np.where(s < 0.5, 1, 2).astype(float),
        "flags": np.zeros(n),
        "error_angle": np.abs(yaw - yaw_ref),
        "waypoints_enu": np.array([[0.0, 0.0, 1.0, 0.5236], [5.0, 0.0, 1.0, 0.5236], [5.0, 5.0, 1.0, 0.0]]),
    }


def _check_png(path) -> None:
    import matplotlib.image as mpimg

    assert path.exists()
    with open(path, "rb") as fh:
        assert fh.read(8) == PNG_MAGIC
    img = mpimg.imread(str(path))
    h, w = img.shape[:2]
    assert h > 500 and w > 500


def test_write_figure_smc_log(tmp_path):
    out = tmp_path / "fig2.png"
    titles = write_figure(_synthetic_log(), out, title="synthetic flight", telemetry_rate_note="(telemetry rate)")
    assert titles == EXPECTED_TITLES
    _check_png(out)


def test_write_figure_pd_log_without_adaptive_gain(tmp_path):
    out = tmp_path / "fig2_pd.png"
    titles = write_figure(_synthetic_log(pd=True), str(out), title="PD baseline")
    assert titles == EXPECTED_TITLES
    _check_png(out)


def test_write_figure_empty_waypoints(tmp_path):
    log = _synthetic_log()
    log["waypoints_enu"] = np.zeros((0, 4))
    out = tmp_path / "fig2_nowp.png"
    assert write_figure(log, out) == EXPECTED_TITLES
    _check_png(out)


def test_import_does_not_need_pyplot():
    import importlib
    import sys

    mod = importlib.import_module("sim.figure")
    assert hasattr(mod, "write_figure")
    # importing the module alone must not pull in pyplot
    src = open(mod.__file__, encoding="utf-8").read()
    assert "import matplotlib" not in src.split("def write_figure", 1)[0]
    assert "sim.figure" in sys.modules
