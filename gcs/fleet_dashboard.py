"""``python -m gcs monitor`` on a link several vehicles share (a PX4 SITL fleet on 14550): a row per vehicle heard.

Same contract as :class:`gcs.dashboard.Dashboard` (pure, no I/O): ``update(msg, now)`` with every received message,
``render(now)`` for a ``rich.live.Live``, ``snapshot(now)`` for ``--json``. A vehicle appears with its first
autopilot HEARTBEAT (cameras, companions and other ground stations on the link do not count) and keeps a full
``Dashboard`` of its own. While only one vehicle has been heard, ``render`` and ``snapshot`` are that vehicle's
dashboard, unchanged; from the second on they are the fleet table (``gcs monitor --sysid N`` shows one vehicle's
full dashboard) and ``{"vehicles": [...]}``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rich import box
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from autopilot.common.vehicle_status import autopilot_heartbeat
from gcs.dashboard import DASH, Dashboard

COLUMNS = ("sysid", "mode", "armed", "link: loss, hb", "N, E, alt m", "mission", "att. error", "Ka x y z")
_WHOLE = {"sysid": 3, "mode": 8, "armed": 8, "mission": 3}  # columns never wrapped, with their minimum widths


class FleetDashboard:
    """Every vehicle heard on one link, each with its own :class:`Dashboard`; ``first``: a sysid known already."""

    def __init__(
        self, first: int | None = None, window: float = 5.0, clock: Callable[[], float] | None = time.monotonic
    ) -> None:
        self.window, self.clock = window, clock
        self.vehicles: dict[int, Dashboard] = {}
        self.ignored = 0  # messages of systems that are not (yet) vehicles
        self.link_errors = 0
        if first is not None:
            self._add(first)

    def _add(self, sysid: int) -> None:
        self.vehicles[sysid] = Dashboard(sysid, self.window, self.clock)

    @property
    def sysids(self) -> list[int]:
        return sorted(self.vehicles)

    def update(self, msg: Any, now: float) -> None:
        if msg.get_type() == "BAD_DATA":
            self.link_errors += 1
            for dash in self.vehicles.values():
                dash.update(msg, now)
            return
        sysid = msg.get_srcSystem()
        if sysid not in self.vehicles:
            if autopilot_heartbeat(msg) is None:
                self.ignored += 1
                return
            self._add(sysid)
        self.vehicles[sysid].update(msg, now)

    def _single(self) -> Dashboard | None:
        return next(iter(self.vehicles.values())) if len(self.vehicles) == 1 else None

    # --- output ---------------------------------------------------------------------------------------------------

    def snapshot(self, now: float | None = None) -> dict[str, Any]:
        """One vehicle: its dashboard's snapshot; several: ``{"vehicles": [snapshot, ...], ...}`` by sysid."""
        single = self._single()
        if single is not None:
            snap = single.snapshot(now)
            snap["link"]["ignored"] += self.ignored
            return snap
        return {
            "vehicles": [self.vehicles[s].snapshot(now) for s in self.sysids],
            "ignored": self.ignored,
            "errors": self.link_errors,
        }

    def render(self, now: float | None = None) -> RenderableType:
        single = self._single()
        if single is not None:
            return single.render(now)
        if not self.vehicles:
            return Text("no vehicle heard yet", style="dim")
        t = Table(title=f"{len(self.vehicles)} vehicles on this link", title_justify="left", box=box.SIMPLE_HEAD)
        for col in COLUMNS:  # narrow consoles wrap the long cells; the short ones stay whole
            t.add_column(
                col,
                justify="left" if col in ("mode", COLUMNS[3], "mission") else "right",
                no_wrap=col in _WHOLE,
                min_width=_WHOLE.get(col),
            )
        for sysid in self.sysids:
            t.add_row(*row(self.vehicles[sysid], now))
        hint = Text("one vehicle's full dashboard: gcs monitor --sysid N", style="dim")
        return Group(t, hint)


def row(d: Dashboard, now: float | None = None) -> tuple[RenderableType, ...]:
    """One vehicle's cells: sysid, mode, armed, link, position, mission, attitude error, Ka."""
    stale = d.is_stale(now)
    style = "dim" if stale else ""
    armed: RenderableType = DASH
    if d.armed is not None:
        armed = Text("ARMED", style="bold red") if d.armed else Text("disarmed", style="green")
    loss, age = d.loss_pct(now), d.heartbeat_age(now)
    link = Text(f"{DASH if loss is None else f'{loss:.0f} %'}, ")
    if age is None:
        link.append("no heartbeat", style="red")
    else:
        link.append(f"{age:.1f} s", style="bold red" if stale else "")
        if stale:
            link.append(" STALE", style="bold red")
    alt = d.rel_alt if d.rel_alt is not None else (-d.local[2] if d.local is not None else None)
    if d.local is None and alt is None:
        position = DASH
    else:
        ne = DASH if d.local is None else f"{d.local[0]:.1f}, {d.local[1]:.1f}"
        position = f"{ne}, {DASH if alt is None else f'{alt:.1f}'}"
    progress = d.mission_progress()
    if d.mission_seq is None:
        mission = DASH
    elif d.mission_total is None:
        mission = "no mission"
    else:
        done = "" if progress is None else f" {100 * progress:.0f} %"
        mission = f"{d.mission_seq + 1}/{d.mission_total}{done}"
    err = d.error_deg()
    ka = d.asmc.get("ka")
    ka_text = DASH if ka is None else " ".join(DASH if k is None else f"{k:.4f}" for k in ka)
    mode = Text(DASH if d.mode is None else str(d.mode), style="bold" if not stale else style)
    return (
        Text(str(d.sysid), style="bold"),
        mode,
        armed,
        link,
        Text(position, style=style),
        Text(mission, style=style),
        Text(DASH if err is None else f"{err:.2f}°", style=style),
        Text(ka_text, style=style),
    )
