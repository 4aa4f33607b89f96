"""Plots of computed scores and curves, as PNG files (matplotlib's Agg backend, no display).

Every function takes what gcrl_bench.scoring computed and a path; none computes a statistic.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; must come before pyplot is imported

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

Curve = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # x, mean, low, high: [epochs] each
DPI = 130


def agent_colors(agents: Sequence[str]) -> dict[str, tuple]:
    """One color per agent, the same in every plot of a report."""
    import seaborn as sns

    palette = sns.color_palette("colorblind" if len(agents) <= 10 else "husl", n_colors=len(agents))
    return dict(zip(agents, palette, strict=True))


def _save(fig, path: Path) -> Path:
    from gcrl_bench.records import unwritable

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI, bbox_inches="tight")  # rliable's layouts crop labels otherwise
    except OSError as error:
        raise unwritable(path, error) from None
    finally:
        plt.close(fig)
    return path


def plot_task_curves(
    task: str,
    panels: Mapping[str, Mapping[str, Curve]],
    colors: Mapping[str, tuple],
    path: Path,
    xlabel: str = "env steps",
) -> Path:
    """One row of panels for a task (success rate, ISB, TSB, ...): per agent the mean over seeds
    as a line and the band from the lowest to the highest seed."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.4), squeeze=False)
    for ax, (title, curves) in zip(axes[0], panels.items(), strict=True):
        for agent, (x, mean, low, high) in curves.items():
            ax.plot(
                x,
                mean,
                color=colors[agent],
                lw=2,
                label=agent,
                marker="o" if len(x) < 8 else None,
                ms=3,
            )
            ax.fill_between(x, low, high, color=colors[agent], alpha=0.2, lw=0)
        if title.startswith("success"):
            ax.set_ylim(-0.03, 1.03)
        else:
            ax.axhline(0.0, color="k", lw=0.8, alpha=0.5)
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


def plot_aggregates(
    points: Mapping[str, np.ndarray],
    intervals: Mapping[str, np.ndarray],
    metric_names: Sequence[str],
    order: Sequence[str],
    colors: Mapping[str, tuple],
    path: Path,
    xlabel: str = "final success rate",
) -> Path:
    """rliable's interval-estimate plot: one panel per metric, one bar (the 95% CI) per agent
    with the point estimate as a tick, agents in `order` from the top."""
    from rliable import plot_utils

    algorithms = list(order)[::-1]  # rliable draws the first algorithm at the bottom
    fig, axes = plot_utils.plot_interval_estimates(
        points,
        intervals,
        metric_names=list(metric_names),
        algorithms=algorithms,
        colors=dict(colors),
        xlabel="",
        row_height=max(0.45, 1.6 / len(algorithms)),
        wspace=0.25,  # rliable's 0.11 runs one panel's last tick into the next one's first
    )
    # rliable puts its x label at a fixed height, over the tick labels of short figures: place
    # it under the lowest tick label instead
    fig.canvas.draw()
    to_figure = fig.transFigure.inverted()
    bottom = min(ax.get_tightbbox().transformed(to_figure).y0 for ax in np.ravel(axes))
    fig.text(0.5, bottom - 0.02, xlabel, ha="center", va="top", fontsize="xx-large")
    return _save(fig, path)


def plot_profiles(
    taus: np.ndarray,
    profiles: Mapping[str, np.ndarray],
    bands: Mapping[str, np.ndarray],
    colors: Mapping[str, tuple],
    path: Path,
    xlabel: str = "final success rate",
) -> Path:
    """rliable's performance profiles: the fraction of runs with a score above tau."""
    from rliable import plot_utils

    fig, ax = plt.subplots(figsize=(6.5, 4))
    plot_utils.plot_performance_profiles(
        profiles,
        taus,
        performance_profile_cis=bands,
        colors=dict(colors),
        ax=ax,
        xlabel=xlabel + r" $\tau$",
        ylabel=r"fraction of runs with a score $> \tau$",
        labelsize="large",
        ticklabelsize="medium",
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="medium", frameon=False)
    return _save(fig, path)


PAIR = "|"  # joins "X|Y" for rliable's probability-of-improvement plot (labels may hold commas)


def plot_improvement(
    points: Mapping[tuple[str, str], float],
    intervals: Mapping[tuple[str, str], np.ndarray],
    path: Path,
) -> Path:
    """rliable's probability-of-improvement plot: P(X > Y) with its 95% CI per pair."""
    from rliable import plot_utils

    fig, ax = plt.subplots(figsize=(5, 0.6 * len(points) + 1.2))
    keys = {pair: f"{pair[0]}{PAIR}{pair[1]}" for pair in points}
    plot_utils.plot_probability_of_improvement(
        {keys[p]: v for p, v in points.items()},
        {keys[p]: v for p, v in intervals.items()},
        pair_separator=PAIR,
        ax=ax,
        xticks=[0.0, 0.25, 0.5, 0.75, 1.0],
        labelsize="large",
        ticklabelsize="medium",
    )
    ax.axvline(0.5, color="k", lw=0.8, ls="--", alpha=0.5)
    ax.set_xlim(0.0, 1.0)
    return _save(fig, path)
