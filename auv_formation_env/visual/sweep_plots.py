"""The sweep's figures: robustness against delay and formation error against drawn delay.

A row's ``delay`` is a number of seconds, or a label (a string) for the scenario's own drawn
delays, which have no place on a delay axis.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from .png import save_png


def _constant(delay) -> bool:
    return not isinstance(delay, str)


def drawn_delay_figure(rows: list[dict], margins: dict[str, float]):
    """Formation error of every episode under drawn conditions against its drawn delay bound, one
    panel per graph, one colour per policy; crosses mark episodes that ended early."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    topologies = sorted({r["topology"] for r in rows})
    policies = sorted({r["policy"] for r in rows})
    colours = {p: plt.get_cmap("tab10")(k % 10) for k, p in enumerate(policies)}
    fig, axes = plt.subplots(1, len(topologies), figsize=(4.2 * len(topologies) + 2.4, 3.6),
                             squeeze=False, layout="constrained")
    for col, topology in enumerate(topologies):
        ax = axes[0, col]
        for policy in policies:
            members = [r for r in rows if r["topology"] == topology and r["policy"] == policy]
            for full, marker in ((True, "o"), (False, "x")):
                part = [r for r in members if (r["ended_by"] == "horizon") == full]
                if part:
                    ax.scatter([float(r["delay_bound"]) for r in part],
                               [float(r["formation_error"]) for r in part], s=12,
                               marker=marker, color=colours[policy],
                               label=policy if full else None)
        ax.axvline(margins[topology], color="k", ls="--", lw=1, label="exact margin")
        ax.set_yscale("log")
        ax.set_xlabel("drawn delay bound (s)")
        ax.set_title(f"{topology} graph")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("formation error (m)")
    handles, labels = [], []
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="outside right upper", fontsize=8)
    return fig



def robustness_figure(table: list[dict], margins: dict[str, float]):
    """Formation error and success rate against constant delay: one column per graph and, for
    each scenario, a row of formation error above a row of success rate (so a sweep of two
    scenarios and three graphs is a 4 x 3 grid, readable at a page's width, not one long row).
    One colour per policy throughout, the exact margin dashed, one legend for every panel. The
    formation-error panels of a scenario share one log axis (the same ticks side by side).
    Error bars: the intervals of :func:`aggregate` (one reaching zero runs off the bottom of the
    log axis); policies are dodged sideways, by 1.2 % of the largest delay in the error rows and
    by a policy's share of the smallest gap between delays in the success rows, so that seven
    policies' success intervals, which pile up at 0 and 1, stand apart."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = sorted({e["scenario"] for e in table})
    topologies = sorted({e["topology"] for e in table})
    several = len(scenarios) > 1
    policies = sorted({e["policy"] for e in table})
    colours = {p: plt.get_cmap("tab10")(k % 10) for k, p in enumerate(policies)}
    fig, axes = plt.subplots(2 * len(scenarios), len(topologies),
                             figsize=(3.4 * len(topologies) + 2.2, 3.0 * len(scenarios) + 0.6),
                             squeeze=False, sharex="col", layout="constrained")
    constant = sorted({e["delay"] for e in table if _constant(e["delay"])})
    largest = max(constant, default=0.0) or 1.0
    gaps = [b - a for a, b in itertools.pairwise(constant)] or [largest]
    dodges = {"formation_error": 0.012 * largest,
              "success": 0.7 * min(gaps) / max(len(policies), 1)}
    for row, scenario in enumerate(scenarios):
        mine_scenario = [e for e in table if e["scenario"] == scenario]
        positive = [v for e in mine_scenario if _constant(e["delay"])
                    for v in e["formation_error"][:2] if v > 0]  # NaN compares False
        floor = 0.5 * min(positive, default=1.0)  # the bottom of the row's log axis (m)
        for col, topology in enumerate(topologies):
            top, bottom = axes[2 * row, col], axes[2 * row + 1, col]
            mine = [e for e in mine_scenario if e["topology"] == topology]
            for policy in policies:
                entries = sorted((e for e in mine if e["policy"] == policy
                                  and _constant(e["delay"])), key=lambda e: e["delay"])
                if not entries:
                    continue
                offset = policies.index(policy) - (len(policies) - 1) / 2
                for ax, metric in ((top, "formation_error"), (bottom, "success")):
                    delays = [e["delay"] + offset * dodges[metric] for e in entries]
                    mean, low, high = (np.array([e[metric][k] for e in entries])
                                       for k in range(3))
                    if metric == "formation_error":
                        # A log axis cannot show zero: an interval reaching it runs off.
                        low = np.where(low > 0, low, floor * 1e-3)
                    yerr = np.vstack([np.nan_to_num(mean - low), np.nan_to_num(high - mean)])
                    ax.errorbar(delays, mean, yerr=yerr, marker="o", ms=3, capsize=2,
                                color=colours[policy], label=policy)
            for ax in (top, bottom):
                ax.axvline(margins[topology], color="k", ls="--", lw=1, label="exact margin")
                ax.grid(alpha=0.3)
            top.set_yscale("log")
            top.set_title((f"{scenario}, " if several else "")
                          + f"{topology}: margin {margins[topology]:.3f} s", fontsize=9)
            bottom.set_ylim(-0.05, 1.05)
            if col == 0:
                top.set_ylabel("formation error (m)")
                bottom.set_ylabel("success rate")
            if row == len(scenarios) - 1:
                bottom.set_xlabel("constant delay (s)")
            if not any(_constant(e["delay"]) for e in mine):
                for ax in (top, bottom):
                    ax.text(0.5, 0.5, "no constant delays in this sweep", ha="center",
                            va="center", transform=ax.transAxes)
        _share_log_axis([axes[2 * row, col] for col in range(len(topologies))], floor)
    handles, labels = axes[1, 0].get_legend_handles_labels()
    for ax in axes.flat:  # every policy and the margin line, once, from whichever panel has it
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.legend(handles, labels, loc="outside right upper", fontsize=8,
               title="policy (every panel)", title_fontsize=8)
    return fig


def _share_log_axis(row: list, floor: float) -> None:
    """One log range for the panels of a row: from ``floor`` to the highest top any of them
    chose, so their ticks are the same."""
    from matplotlib.ticker import NullFormatter

    top = max(ax.get_ylim()[1] for ax in row)
    for ax in row:
        ax.set_ylim(floor, top)
        ax.yaxis.set_minor_formatter(NullFormatter())  # decades only: no 6x10^0 clutter


def save_robustness(table: list[dict], margins: dict[str, float], path: Path) -> Path:
    return save_png(robustness_figure(table, margins), path, dpi=90)


def save_drawn_delays(rows: list[dict], margins: dict[str, float], path: Path) -> Path:
    return save_png(drawn_delay_figure(rows, margins), path, dpi=90)
