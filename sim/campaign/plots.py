"""The campaign's figures: box plots per metric and configuration, the boundary-layer trade-off (torque total
variation against attitude error across ε), and the attitude-error traces overlaid.

matplotlib (the ``plots`` extra) is imported only by :func:`write_figures`; without it :func:`available` is
false and the command says so instead of drawing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sim.campaign.spec import ControllerFacts
from sim.campaign.stats import BY_KEY, RMS_RATIO_LIMIT, TV_CUT_TARGET, Groups, boundary_layers, pd_config, pure_config

# (metric, log scale)
BOX_METRICS = (
    ("attitude_error_rms_deg", True),
    ("attitude_error_max_deg", True),
    ("torque_total_variation", True),
    ("final_error_m", True),
    ("mission_time_s", False),
    ("ka_end", True),
)


OTHER_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:orange", "tab:gray")  # not red,
# blue or green: the pure law, the boundary layers and PD


def _plain_log_axes(ax: Any) -> None:
    from matplotlib.ticker import FuncFormatter, NullFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
        axis.set_minor_formatter(NullFormatter())


def available() -> str | None:
    """None if matplotlib can be imported, else why not."""
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:
        return f"{exc} (install the 'plots' extra: pip install -e '.[plots]')"
    return None


def _values(recs: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    xs = [r["metrics"].get(key) for r in recs if r.get("metrics")]
    arr = np.asarray([x for x in xs if x is not None], dtype=float)
    return arr[np.isfinite(arr)]


def _role_colors(configs: Sequence[str], facts: Mapping[str, ControllerFacts]) -> list[Any]:
    """The trade-off's colours for the traces too: the pure law red, PD green, the boundary layers blue (darker
    for a larger ε), everything else from :data:`OTHER_COLORS`."""
    from matplotlib import colormaps

    ref, pd = pure_config(facts), pd_config(facts)
    layers = [label for _, label in boundary_layers(facts)]
    blues = colormaps["Blues"]
    out: list[Any] = []
    other = 0
    for c in configs:
        if c == ref:
            out.append("tab:red")
        elif c == pd:
            out.append("tab:green")
        elif c in layers:
            out.append(blues(0.45 + 0.5 * (layers.index(c) + 1) / len(layers)))
        else:
            out.append(OTHER_COLORS[other % len(OTHER_COLORS)])
            other += 1
    return out


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return math.ceil(n / cols), cols


def box_plots(
    groups: Groups, facts: Mapping[str, ControllerFacts], configs: Sequence[str], variations: Sequence[str], path: Path
) -> Path:
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    from matplotlib.ticker import FuncFormatter

    colors = _role_colors(configs, facts)
    n_boxes = len(configs) * len(variations)
    width = min(32.0, max(9.0, 0.28 * n_boxes + 3.0))
    fig = Figure(figsize=(width, 2.6 * len(BOX_METRICS) + 0.8), layout="constrained")
    axes = fig.subplots(len(BOX_METRICS), 1, squeeze=False)[:, 0]
    step = len(configs) + 1
    for ax, (key, log) in zip(axes, BOX_METRICS):
        m = BY_KEY[key]
        for vi, v in enumerate(variations):
            for ci, c in enumerate(configs):
                vals = _values(groups.get((v, c), []), key) * m.scale
                if log:
                    vals = vals[vals > 0]
                if vals.size == 0:
                    continue
                bp = ax.boxplot(
                    [vals],
                    positions=[vi * step + ci],
                    widths=0.7,
                    patch_artist=True,
                    whis=(5, 95),
                    showfliers=True,
                    flierprops={"markersize": 2},
                )
                for patch in bp["boxes"]:
                    patch.set_facecolor(colors[ci])
                    patch.set_alpha(0.8)
                for line in bp["medians"]:
                    line.set_color("black")
        if log:
            ax.set_yscale("log")
            ax.yaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
        ax.set_ylabel(f"{m.label}\n({m.unit})" if m.unit else m.label, fontsize=8)
        ax.set_xticks([vi * step + (len(configs) - 1) / 2 for vi in range(len(variations))], list(variations))
        ax.set_xlim(-1, len(variations) * step - 1)
        ax.grid(axis="y", alpha=0.3, which="both")
        for vi in range(1, len(variations)):
            ax.axvline(vi * step - 1, color="0.8", lw=0.8)
    fig.legend(
        handles=[Patch(facecolor=colors[i], label=c) for i, c in enumerate(configs)],
        loc="outside upper center",
        ncols=min(len(configs), 9),
        fontsize=8,
    )
    fig.supxlabel(
        "one value per flight: boxes p25–p75, whiskers p5–p95, median black (non-finite values and "
        "waypoints never reached left out)",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    return path


def _tradeoff_axes(ax: Any, groups: Groups, facts: Mapping[str, ControllerFacts], v: str) -> None:
    """One variation's trade-off: TV against rms, medians with p5–p95 bars, the target region shaded."""
    ref, pd = pure_config(facts), pd_config(facts)
    layers = boundary_layers(facts)
    others = [c for c in facts if c != ref and c != pd and c not in {label for _, label in layers}]

    def point(recs: Sequence[Mapping[str, Any]], **kw: Any) -> tuple[float, float] | None:
        tv, rms = _values(recs, "torque_total_variation"), _values(recs, "attitude_error_rms_deg")
        if tv.size == 0 or rms.size == 0:
            return None
        x, y = float(np.median(tv)), float(np.median(rms))
        xe = [[x - np.percentile(tv, 5)], [np.percentile(tv, 95) - x]]
        ye = [[y - np.percentile(rms, 5)], [np.percentile(rms, 95) - y]]
        ax.errorbar([x], [y], xerr=xe, yerr=ye, capsize=2, lw=0.8, **kw)
        return x, y

    pts = []
    for eps, label in layers:
        p = point(groups.get((v, label), []), fmt="o", color="tab:blue", ms=4)
        if p:
            pts.append(p)
            ax.annotate(f"ε={eps:g}", p, textcoords="offset points", xytext=(4, 4), fontsize=7)
    if pts:
        ax.plot(*zip(*pts), color="tab:blue", lw=1, label="boundary layer, by ε")
    pure = point(groups.get((v, ref), []), fmt="*", color="tab:red", ms=11, label=f"{ref} (pure law)") if ref else None
    if pd:
        point(groups.get((v, pd), []), fmt="s", color="tab:green", ms=6, label=f"{pd}")
    for i, c in enumerate(others):
        point(groups.get((v, c), []), fmt="D", color=OTHER_COLORS[i % len(OTHER_COLORS)], ms=5, label=c)
    ax.set_xscale("log")
    ax.set_yscale("log")
    if pure:
        x, y = pure[0] / TV_CUT_TARGET, pure[1] * RMS_RATIO_LIMIT
        ax.relim()
        ax.autoscale_view()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        x0, x1, y0, y1 = min(x0, x / 2), max(x1, x * 2), min(y0, y / 2), max(y1, y * 2)
        ax.axvline(x, color="0.5", ls="--", lw=0.8)
        ax.axhline(y, color="0.5", ls=":", lw=0.8)
        target = f"≥ {TV_CUT_TARGET:g}× less TV and ≤ {RMS_RATIO_LIMIT:g}× the rms of the pure law"
        ax.fill_between([x0, x], [y0, y0], [y, y], color="tab:green", alpha=0.1, label=target)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    _plain_log_axes(ax)
    ax.set_xlabel("torque total variation (N m/s)")
    ax.set_ylabel("attitude error rms (°)")
    ax.set_title(v, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=6, loc="best")


def _traces_axes(
    ax: Any, traces: Mapping[int, np.ndarray], groups: Groups, configs: Sequence[str], v: str, colors: Sequence[Any]
) -> None:
    """One variation's attitude-error traces: every seed thin, the median over seeds thick, one colour each."""
    from matplotlib.ticker import FuncFormatter

    for c, color in zip(configs, colors):
        tr = [traces[r["index"]] for r in groups.get((v, c), []) if r["index"] in traces]
        tr = [x for x in tr if x.shape[1]]
        if not tr:
            continue
        for x in tr:
            ax.plot(x[0], np.maximum(x[1], 1e-4), color=color, lw=0.3, alpha=0.12)
        n = min(x.shape[1] for x in tr)
        with np.errstate(all="ignore"):
            med = np.nanmedian(np.vstack([x[1, :n] for x in tr]), axis=0)
        ax.plot(tr[0][0, :n], np.maximum(med, 1e-4), color=color, lw=1.1, label=c)
    ax.set_yscale("log")
    ax.set_ylim(bottom=1e-3)
    ax.yaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("attitude error (°)")
    ax.set_title(v, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=6, loc="upper left", ncols=2)


def tradeoff_plot(groups: Groups, facts: Mapping[str, ControllerFacts], variations: Sequence[str], path: Path) -> Path:
    from matplotlib.figure import Figure

    rows, cols = _grid(len(variations))
    fig = Figure(figsize=(5.2 * cols, 4.2 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, v in zip(axes, variations):
        _tradeoff_axes(ax, groups, facts, v)
    for ax in axes[len(variations) :]:
        ax.set_visible(False)
    fig.suptitle("chattering against precision: medians over seeds, bars p5–p95", fontsize=10)
    fig.savefig(path, dpi=110)
    return path


def traces_plot(
    traces: Mapping[int, np.ndarray],
    groups: Groups,
    facts: Mapping[str, ControllerFacts],
    configs: Sequence[str],
    variations: Sequence[str],
    path: Path,
) -> Path:
    from matplotlib.figure import Figure

    colors = _role_colors(configs, facts)
    rows, cols = _grid(len(variations))
    fig = Figure(figsize=(5.6 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, v in zip(axes, variations):
        _traces_axes(ax, traces, groups, configs, v, colors)
    for ax in axes[len(variations) :]:
        ax.set_visible(False)
    fig.suptitle("attitude error against the shaped command: every seed (thin) and the median (thick)", fontsize=10)
    fig.savefig(path, dpi=110)
    return path


def overview_plot(
    doc: Mapping[str, Any],
    groups: Groups,
    facts: Mapping[str, ControllerFacts],
    traces: Mapping[int, np.ndarray],
    path: Path,
) -> Path:
    """Two panels: the first variation's trade-off, and the traces of the first variation with an event (a step
    or a failure; else the first) for every configuration but the boundary layers, plus the boundary layer
    closest to the targets."""
    from matplotlib.figure import Figure

    c = doc["campaign"]
    configs = [x["label"] for x in c["configs"]]
    variations = c["variations"]
    first = variations[0]["label"]
    event = next((v["label"] for v in variations if v.get("at") is not None), first)
    layers = {label for _, label in boundary_layers(facts)}
    entry = doc["epsilon_tradeoff"].get("variations", {}).get(first, {})
    near = entry.get("best") or entry.get("largest_cut_within_rms_limit")
    shown = [x for x in configs if x not in layers or (near is not None and facts[x].epsilon == near)]
    tradeoff = bool(pure_config(facts) and layers)
    fig = Figure(figsize=(11.5 if tradeoff else 6.0, 4.3), layout="constrained")
    axes = fig.subplots(1, 2 if tradeoff else 1, squeeze=False)[0]
    if tradeoff:
        _tradeoff_axes(axes[0], groups, facts, first)
        axes[0].set_title(f"{first}: torque total variation against attitude error", fontsize=10)
    colors = _role_colors(configs, facts)
    _traces_axes(axes[-1], traces, groups, shown, event, [colors[configs.index(x)] for x in shown])
    axes[-1].set_title(f"{event}: attitude error, every seed and the median", fontsize=10)
    fig.savefig(path, dpi=100)
    return path


def write_figures(
    doc: Mapping[str, Any],
    groups: Groups,
    facts: Mapping[str, ControllerFacts],
    traces: Mapping[int, np.ndarray],
    out: Path,
) -> list[Path]:
    c = doc["campaign"]
    configs = [x["label"] for x in c["configs"]]
    variations = [v["label"] for v in c["variations"]]
    written = [box_plots(groups, facts, configs, variations, out / "boxplots.png")]
    if pure_config(facts) and boundary_layers(facts):
        written.append(tradeoff_plot(groups, facts, variations, out / "tradeoff.png"))
    written.append(traces_plot(traces, groups, facts, configs, variations, out / "traces.png"))
    written.append(overview_plot(doc, groups, facts, traces, out / "overview.png"))
    return written
