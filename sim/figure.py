"""Render the seed paper's Fig. 2 panels from a flight log.

``write_figure(log, path)`` draws six panels (trajectory, altitude, torque
command, adaptive gains, roll/pitch tracking, yaw tracking) into one PNG and
returns the list of panel titles drawn.

matplotlib is imported lazily inside :func:`write_figure` (with the
non-interactive ``Agg`` backend), so importing this module never requires
matplotlib.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

PANEL_TITLES = (
    "Trajectory",
    "Altitude",
    "Torque command",
    "Adaptive gains",
    "Roll / pitch",
    "Yaw",
)


def _quat_to_euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised ZYX (MAVLink) Euler angles [rad] from scalar-first quaternions (N,4)."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _unwrap_deg(a: np.ndarray) -> np.ndarray:
    """Unwrap an angle series [rad] and convert to degrees, tolerating NaNs."""
    a = np.asarray(a, dtype=float)
    out = np.full_like(a, np.nan)
    finite = np.isfinite(a)
    if finite.any():
        out[finite] = np.degrees(np.unwrap(a[finite]))
    return out


def _get(log: Mapping[str, np.ndarray], key: str, n: int, width: int | None) -> np.ndarray | None:
    """Fetch ``log[key]`` as a float array of length ``n`` (or None if absent/mismatched)."""
    if key not in log or log[key] is None:
        return None
    arr = np.asarray(log[key], dtype=float)
    if arr.shape[0] != n:
        return None
    if width is not None:
        if arr.ndim != 2 or arr.shape[1] < width:
            return None
    return arr


def _headroom(ax, frac: float = 0.3) -> None:
    """Extend the top of the y-range so a top-placed legend does not cover data."""
    lo, hi = ax.get_ylim()
    if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
        ax.set_ylim(lo, hi + frac * (hi - lo))


def _equal_aspect_limits(ax, pos: np.ndarray | None, wps: np.ndarray) -> None:
    """Padded x/y limits with an equal data aspect that fill the axes box.

    Called after layout so the axes box size is final: the shorter data
    range is widened to match the box shape, keeping waypoint markers and
    their number labels inside the frame (``adjustable="datalim"`` ignores
    explicit limits and would clip labels at the edge).
    """
    xs, ys = [], []
    if pos is not None:
        xs.append(pos[:, 1])
        ys.append(pos[:, 0])
    if len(wps):
        xs.append(wps[:, 0])
        ys.append(wps[:, 1])
    x = np.concatenate(xs) if xs else np.zeros(0)
    y = np.concatenate(ys) if ys else np.zeros(0)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if not x.size or not y.size:
        ax.set_aspect("equal", adjustable="datalim")
        return
    span = max(x.max() - x.min(), y.max() - y.min(), 1.0)
    pad = 0.12 * span
    x0, x1 = x.min() - pad, x.max() + pad
    y0, y1 = y.min() - pad, y.max() + pad
    fig_w, fig_h = ax.figure.get_size_inches()
    box = ax.get_position()
    ratio = (box.height * fig_h) / max(box.width * fig_w, 1e-9)  # height / width
    dx, dy = x1 - x0, y1 - y0
    if dy / dx < ratio:
        cy, dy = 0.5 * (y0 + y1), dx * ratio
        y0, y1 = cy - 0.5 * dy, cy + 0.5 * dy
    else:
        cx, dx = 0.5 * (x0 + x1), dy / ratio
        x0, x1 = cx - 0.5 * dx, cx + 0.5 * dx
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")


def _no_data(ax, text: str = "no data") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="0.4")


def _labels(ax, panel: int, xlabel: str, ylabel: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(PANEL_TITLES[panel])
    ax.grid(True, alpha=0.3)


def _trajectory(ax, pos: np.ndarray | None, wps: np.ndarray, n: int) -> None:
    """Panel 1: the trajectory (ENU: x east, y north) and the waypoints."""
    if pos is not None:
        ax.plot(pos[:, 1], pos[:, 0], color="C0", lw=1.2, label="vehicle")
        if n:
            ax.plot(pos[0, 1], pos[0, 0], "o", color="C2", ms=5, label="start")
    if len(wps):
        ax.plot(wps[:, 0], wps[:, 1], "s--", color="C3", ms=6, lw=0.8, mfc="none", label="waypoints")
        for i, (wx, wy) in enumerate(wps[:, :2]):
            ax.annotate(
                str(i), (wx, wy), textcoords="offset points", xytext=(5, 5), fontsize=9, color="C3", fontweight="bold"
            )
    if pos is None and not len(wps):
        _no_data(ax)
    else:
        ax.legend(loc="best", fontsize=8)
    _labels(ax, 0, "x east (m)", "y north (m)")


def _altitude(ax, t: np.ndarray, pos: np.ndarray | None, wps: np.ndarray) -> None:
    """Panel 2: the altitude (ENU up) and the waypoints' altitudes."""
    if pos is not None:
        ax.plot(t, -pos[:, 2], color="C0", lw=1.2, label="z (up)")
    for i, wz in enumerate(np.unique(wps[:, 2]) if len(wps) else []):
        ax.axhline(wz, ls="--", color="C3", lw=0.9, label="waypoint alt" if i == 0 else None)
    if pos is None and not len(wps):
        _no_data(ax)
    else:
        ax.legend(loc="best", fontsize=8)
    _labels(ax, 1, "time (s)", "z up (m)")


def _torque(ax, t: np.ndarray, torque: np.ndarray | None) -> None:
    """Panel 3: the torque command."""
    if torque is not None and np.isfinite(torque[:, :3]).any():
        for j, lab in enumerate(("T1 roll", "T2 pitch", "T3 yaw")):
            ax.plot(t, torque[:, j], lw=0.6, color=f"C{j}", label=lab)
        _headroom(ax, 0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    else:
        _no_data(ax)
    _labels(ax, 2, "time (s)", "torque (N m)")


def _gains(ax, t: np.ndarray, ka: np.ndarray | None, n: int) -> None:
    """Panel 4: the adaptive gains (none for the PD baseline)."""
    if ka is not None and np.isfinite(ka[:, :3]).any():
        for j in range(3):
            ax.plot(t, ka[:, j], lw=1.0, color=f"C{j}", label=f"Ka{j + 1}")
        ax.legend(loc="best", fontsize=8, ncol=3)
    else:
        _no_data(ax, "PD baseline: no adaptive gain")
        t0 = float(t[0]) if n and np.isfinite(t[0]) else 0.0
        t1 = float(t[-1]) if n > 1 and np.isfinite(t[-1]) and t[-1] > t0 else t0 + 1.0
        ax.set_xlim(t0, t1)
    _labels(ax, 3, "time (s)", "Ka")


def _roll_pitch(ax, t: np.ndarray, q: np.ndarray | None, q_ref: np.ndarray | None) -> None:
    """Panel 5: roll and pitch against the shaped command."""
    if q is not None or q_ref is not None:
        if q is not None:
            r, p, _ = _quat_to_euler(q)
            ax.plot(t, np.degrees(r), color="C0", lw=1.0, label="roll")
            ax.plot(t, np.degrees(p), color="C1", lw=1.0, label="pitch")
        if q_ref is not None:
            r, p, _ = _quat_to_euler(q_ref)
            ax.plot(t, np.degrees(r), color="C0", lw=1.0, ls="--", label="roll ref")
            ax.plot(t, np.degrees(p), color="C1", lw=1.0, ls="--", label="pitch ref")
        _headroom(ax, 0.45)
        ax.legend(loc="upper right", fontsize=8, ncol=4, framealpha=0.9)
    else:
        _no_data(ax)
    _labels(ax, 4, "time (s)", "angle (deg)")


def _yaw(ax, t: np.ndarray, q: np.ndarray | None, q_ref: np.ndarray | None, q_cmd: np.ndarray | None) -> None:
    """Panel 6: the yaw (NED) against the shaped and the raw command."""
    if q is not None or q_ref is not None or q_cmd is not None:
        if q is not None:
            ax.plot(t, _unwrap_deg(_quat_to_euler(q)[2]), color="C0", lw=1.2, label="yaw")
        if q_ref is not None:
            ax.plot(t, _unwrap_deg(_quat_to_euler(q_ref)[2]), color="C1", lw=1.0, ls="--", label="yaw ref (shaped)")
        if q_cmd is not None:
            ax.plot(t, _unwrap_deg(_quat_to_euler(q_cmd)[2]), color="C2", lw=1.0, ls=":", label="yaw cmd (raw)")
        ax.legend(loc="best", fontsize=8)
    else:
        _no_data(ax)
    _labels(ax, 5, "time (s)", "yaw (NED, deg)")


def write_figure(
    log: Mapping[str, np.ndarray],
    path: str | os.PathLike,
    title: str = "",
    telemetry_rate_note: str | None = None,
) -> list[str]:
    """Render the Fig. 2 panels of ``log`` into a PNG at ``path``.

    Returns the list of panel titles drawn (always the six titles of
    :data:`PANEL_TITLES`; panels without data show an explanatory text).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(log["t"], dtype=float).reshape(-1)
    n = t.shape[0]
    pos = _get(log, "position", n, 3)
    q = _get(log, "q", n, 4)
    wps = log.get("waypoints_enu") if hasattr(log, "get") else None
    if wps is None:
        wps = np.zeros((0, 4))
    wps = np.asarray(wps, dtype=float).reshape(-1, 4) if np.size(wps) else np.zeros((0, 4))

    fig, axes = plt.subplots(3, 2, figsize=(12, 10), dpi=110)
    ax_traj, ax_alt, ax_tq, ax_ka, ax_rp, ax_yaw = axes.ravel()
    _trajectory(ax_traj, pos, wps, n)
    _altitude(ax_alt, t, pos, wps)
    _torque(ax_tq, t, _get(log, "torque", n, 3))
    _gains(ax_ka, t, _get(log, "Ka", n, 3), n)
    q_ref = _get(log, "q_ref", n, 4)
    _roll_pitch(ax_rp, t, q, q_ref)
    _yaw(ax_yaw, t, q, q_ref, _get(log, "q_cmd", n, 4))

    sup = title or ""
    if telemetry_rate_note:
        sup = f"{sup} {telemetry_rate_note}".strip()
    if sup:
        fig.suptitle(sup, fontsize=13)
    fig.tight_layout()
    if pos is not None or len(wps):
        _equal_aspect_limits(ax_traj, pos, wps)

    fig.savefig(os.fspath(path), dpi=110)
    plt.close(fig)
    return list(PANEL_TITLES)


__all__ = ["PANEL_TITLES", "write_figure"]
