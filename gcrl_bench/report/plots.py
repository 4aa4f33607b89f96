"""Plots of computed scores and curves, as PNG files (matplotlib's Agg backend, no display).

Every function takes what gcrl_bench.report.scoring computed and a path; none computes a statistic.
Each agent keeps one colour and marker in every plot of a report and of the board
(`agent_styles`): the nine built-ins a fixed one each, any other agent one of the others,
chosen from its name.
"""

from __future__ import annotations

import re
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")  # files only; must come before pyplot is imported

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import FormatStrFormatter, MaxNLocator  # noqa: E402

from gcrl_bench.run.records import unwritable

Curve = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # x, mean, low, high: [epochs] each
DPI = 130


class Style(NamedTuple):
    color: str
    marker: str


# the built-in agents by name; colours from seaborn's colorblind and dark palettes
BUILTIN_STYLES = {
    "her": Style("#949494", "o"),
    "mher": Style("#0173b2", "s"),
    "mher-lambda": Style("#56b4e9", "^"),
    "mmher": Style("#ca9161", "v"),
    "is-mher": Style("#cc78bc", "D"),
    "tmher-lambda": Style("#029e73", "P"),
    "qr-mher": Style("#591e71", "X"),
    "br-mher": Style("#d55e00", "*"),
    "wgcsl": Style("#de8f05", "h"),
}
OTHER_STYLES = tuple(
    Style(color, marker)
    for color, marker in zip(
        ("#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"),
        ("p", "<", ">", "d", "H", "8", "1", "2"),
        strict=True,
    )
)


def base_name(agent: str) -> str:
    """The agent a label names: 'br-mher' for 'br-mher-n3', 'her,overlap' or 'her@quick'."""
    return re.sub(r"-n[0-9]+$", "", agent.partition("@")[0].partition(",")[0])


def agent_styles(agents: Sequence[str]) -> dict[str, Style]:
    """One colour and marker per agent: a built-in's own (the first of its labels, in sorted
    order, where several are given), any other agent the free one its name's hash points to."""
    styles: dict[str, Style] = {}
    for agent in sorted(agents):
        own = BUILTIN_STYLES.get(base_name(agent))
        if own is not None and own not in styles.values():
            styles[agent] = own
    for agent in sorted(a for a in agents if a not in styles):
        start = zlib.crc32(agent.encode())  # the same for the same name, in every process
        free = [s for s in OTHER_STYLES if s not in styles.values()] or list(OTHER_STYLES)
        styles[agent] = free[start % len(free)]
    return {agent: styles[agent] for agent in agents}


def _save(fig, path: Path) -> Path:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI, bbox_inches="tight")
    except OSError as error:
        raise unwritable(path, error) from None
    finally:
        plt.close(fig)
    return path


def _spread_out(curves: Mapping[str, Curve]) -> bool:
    """Whether one agent's values dwarf the others' (WGCSL's biases near -T against the TD3
    agents' few units): a linear axis would squash the others into a band."""
    sizes = [
        np.nanmax(np.abs(mean)) for _, mean, _, _ in curves.values() if np.isfinite(mean).any()
    ]
    if len(sizes) < 2:
        return False
    return max(sizes) > 5.0 and max(sizes) > 6.0 * float(np.median(sizes))


def plot_task_curves(
    task: str,
    panels: Mapping[str, Mapping[str, Curve]],
    styles: Mapping[str, Style],
    path: Path,
    xlabel: str = "env steps",
) -> Path:
    """One row of panels for a task (success rate, ISB, TSB, ...): per agent the mean over seeds
    as a line and the band from the lowest to the highest seed. A bias panel where one agent's
    values dwarf the others' has a symmetric-log axis, linear within +-1."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels), 3.6), squeeze=False)
    for ax, (title, curves) in zip(axes[0], panels.items(), strict=True):
        for agent, (x, mean, low, high) in curves.items():
            color, marker = styles[agent]
            ax.plot(
                x,
                mean,
                color=color,
                lw=1.8,
                label=agent,
                marker=marker,
                ms=5,
                markevery=max(1, len(x) // 8),
            )
            ax.fill_between(x, low, high, color=color, alpha=0.15, lw=0)
        if title.startswith("success"):
            ax.set_ylim(-0.03, 1.03)
        else:
            ax.axhline(0.0, color="k", lw=0.8, alpha=0.5)
            if _spread_out(curves):
                ax.set_yscale("symlog", linthresh=1.0)
                ax.margins(y=0.08)
                title += " (symlog axis)"
        if not curves:
            ax.text(
                0.5, 0.5, "no agent reports it", ha="center", va="center", transform=ax.transAxes
            )
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.25)
        ax.spines[["top", "right"]].set_visible(False)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.suptitle(f"{task}: mean over seeds, band from the lowest to the highest seed", y=1.02)
    fig.legend(
        handles,
        labels,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        frameon=False,
        ncol=min(len(labels), 5),
    )
    fig.tight_layout()
    return _save(fig, path)


def _score_ticks(ax) -> None:
    """At most four ticks, two decimals: labels that never run together."""
    ax.xaxis.set_major_locator(MaxNLocator(nbins=3, min_n_ticks=2))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%.2f"))


def plot_aggregates(
    points: Mapping[str, np.ndarray],
    intervals: Mapping[str, np.ndarray],
    metric_names: Sequence[str],
    order: Sequence[str],
    styles: Mapping[str, Style],
    path: Path,
    xlabel: str = "final success rate",
) -> Path:
    """rliable's interval-estimate plot, drawn here: one panel per metric, one bar (the 95% CI)
    per agent with the point estimate as a tick, agents in `order` from the top."""
    agents = list(order)
    fig, axes = plt.subplots(
        1,
        len(metric_names),
        figsize=(3.0 * len(metric_names), 0.42 * len(agents) + 1.3),
        squeeze=False,
    )
    for m, (ax, metric) in enumerate(zip(axes[0], metric_names, strict=True)):
        for row, agent in enumerate(agents):
            y = len(agents) - 1 - row  # the first agent on top
            low, high = intervals[agent][:, m]
            color = styles[agent].color
            ax.barh(y, max(high - low, 1e-3), left=low, height=0.6, color=color, alpha=0.75)
            ax.vlines(points[agent][m], y - 0.32, y + 0.32, color="k", alpha=0.7)
        ax.set_title(metric)
        ax.set_yticks(range(len(agents)))
        ax.set_yticklabels(agents[::-1] if m == 0 else [])
        if m == 0:
            for label, agent in zip(ax.get_yticklabels(), agents[::-1], strict=True):
                label.set_color(styles[agent].color)
        else:
            ax.tick_params(axis="y", length=0)
        lows = [intervals[a][0, m] for a in agents]
        highs = [intervals[a][1, m] for a in agents]
        span = max(max(highs) - min(lows), 0.02)
        ax.set_xlim(min(lows) - 0.08 * span, max(highs) + 0.08 * span)
        _score_ticks(ax)
        ax.grid(True, axis="x", alpha=0.25)
        ax.spines[["top", "right", "left"]].set_visible(False)
    fig.supxlabel(xlabel + " (optimality gap: 1 - score, lower is better)")
    fig.tight_layout()
    return _save(fig, path)


def plot_profiles(
    taus: np.ndarray,
    profiles: Mapping[str, np.ndarray],
    bands: Mapping[str, np.ndarray],
    styles: Mapping[str, Style],
    path: Path,
    xlabel: str = "final success rate",
    order: Sequence[str] | None = None,
) -> Path:
    """rliable's performance profiles: the fraction of runs with a score above tau, with its
    band; the x-axis spans the scores, from a little below the lowest to a little above the
    highest."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    # the lowest score is where a profile first leaves 1, the highest where the last leaves 0
    below = [i for i in range(len(taus)) if any(p[i] < 1.0 for p in profiles.values())]
    above = [i for i in range(len(taus)) if any(p[i] > 0.0 for p in profiles.values())]
    start = taus[max(0, below[0] - 2)] if below else taus[0]
    end = taus[min(len(taus) - 1, above[-1] + 2)] if above else taus[-1]
    end = max(end, min(taus[-1], start + 0.05))
    shown = [i for i in range(len(taus)) if start <= taus[i] <= end]  # markers where the axis is
    for k, agent in enumerate(order or profiles):  # the legend in `order`
        profile, (color, marker) = profiles[agent], styles[agent]
        falling = [i for i in shown if 0.0 < profile[i] < 1.0] or shown
        every = max(1, len(shown) // 8)
        marks = falling[k % every :: every] or falling[:1]  # staggered between agents
        ax.plot(
            taus, profile, color=color, lw=1.8, label=agent, marker=marker, ms=5, markevery=marks
        )
        ax.fill_between(taus, *bands[agent], color=color, alpha=0.15, lw=0)
    ax.set_xlim(start, end)
    ax.set_ylim(-0.02, 1.02)
    _score_ticks(ax)
    ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
    ax.set_xlabel(xlabel + r" $\tau$")
    ax.set_ylabel(r"fraction of runs with a score $> \tau$")
    ax.grid(True, alpha=0.25)
    ax.spines[["top", "right"]].set_visible(False)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    return _save(fig, path)


def plot_improvement(
    points: Mapping[tuple[str, str], float],
    intervals: Mapping[tuple[str, str], np.ndarray],
    styles: Mapping[str, Style],
    path: Path,
) -> Path:
    """rliable's probability-of-improvement plot, drawn here: P(X > Y) with its 95% CI per pair,
    in X's colour."""
    pairs = list(points)
    fig, ax = plt.subplots(figsize=(5.5, 0.45 * len(pairs) + 1.2))
    for row, (x, y) in enumerate(pairs):
        at = len(pairs) - 1 - row
        low, high = intervals[(x, y)]
        color = styles[x].color if x in styles else "#444444"
        ax.barh(at, max(high - low, 1e-3), left=low, height=0.6, color=color, alpha=0.75)
        ax.vlines(points[(x, y)], at - 0.32, at + 0.32, color="k", alpha=0.7)
    ax.set_yticks(range(len(pairs)))
    ax.set_yticklabels([f"{x} > {y}" for x, y in pairs][::-1])
    ax.axvline(0.5, color="k", lw=0.8, ls="--", alpha=0.5)
    ax.set_xlim(0.0, 1.0)
    ax.set_xticks([0.0, 0.25, 0.5, 0.75, 1.0])
    ax.set_xlabel("P(X > Y)")
    ax.grid(True, axis="x", alpha=0.25)
    ax.spines[["top", "right", "left"]].set_visible(False)
    return _save(fig, path)
