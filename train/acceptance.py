"""The acceptance table of issue 11 from an ``auv-formation evaluate`` folder's episodes.csv.

One row per graph and delay: each policy's formation error (mean over seeds with a 95 % Student-t
half-width, episodes that reached the horizon only, as the evaluation report counts them), and
the three checks: the candidate below ``random`` in every cell, below ``paper-consensus`` in every
cell with tau >= 0.2 s, and its mean over the cells at most 1.5 m.

    python train/acceptance.py evaluation/episodes.csv --candidate ppo-generalist
    python train/acceptance.py evaluation/episodes.csv --candidate ppo-scratch --paired predictor
"""

from __future__ import annotations

import argparse
import csv
import math
from collections import defaultdict

import numpy as np


def cell_stats(values: list[float]) -> tuple[float, float]:
    """Mean and 95 % Student-t half-width."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return float(x.mean()), math.nan
    half = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean()), float(half)


def table(path: str, candidate: str, policies: list[str]) -> str:
    cells: dict[tuple, list[float]] = defaultdict(list)
    with open(path) as handle:
        for row in csv.DictReader(handle):
            if row["ended_by"] != "horizon":
                continue
            key = (row["topology"], float(row["delay"]), row["policy"])
            cells[key].append(float(row["formation_error"]))
    graphs = list(dict.fromkeys(k[0] for k in cells))
    delays = sorted({k[1] for k in cells})
    lines = ["| graph | tau (s) | " + " | ".join(policies) + " | better than random | "
             "better than paper-consensus (tau >= 0.2) |",
             "|---|---|" + "---|" * (len(policies) + 2)]
    means, checks = [], {"random": True, "consensus": True}
    for graph in graphs:
        for tau in delays:
            stats = {p: cell_stats(cells[(graph, tau, p)]) for p in policies
                     if cells.get((graph, tau, p))}
            mine = stats[candidate][0]
            means.append(mine)
            beats_random = mine < stats["random"][0] if "random" in stats else True
            beats_consensus = (mine < stats["paper-consensus"][0]
                               if tau >= 0.2 and "paper-consensus" in stats else None)
            checks["random"] &= beats_random
            if beats_consensus is not None:
                checks["consensus"] &= beats_consensus
            text = [f"{stats[p][0]:.2f} ± {stats[p][1]:.2f}" if p in stats else "–"
                    for p in policies]
            lines.append(f"| {graph} | {tau:g} | " + " | ".join(text) +
                         f" | {'yes' if beats_random else 'NO'} | " +
                         ("–" if beats_consensus is None else
                          "yes" if beats_consensus else "NO") + " |")
    mean = float(np.mean(means))
    lines.append("")
    lines.append(f"{candidate}: mean over the {len(means)} cells {mean:.3f} m (at most 1.5: "
                 f"{'yes' if mean <= 1.5 else 'NO'}); better than random everywhere: "
                 f"{'yes' if checks['random'] else 'NO'}; better than paper-consensus at "
                 f"tau >= 0.2 s: {'yes' if checks['consensus'] else 'NO'}")
    for p in policies:
        if p != candidate:
            values = [cell_stats(cells[(g, t, p)])[0] for g in graphs for t in delays
                      if cells.get((g, t, p))]
            lines.append(f"{p}: mean over the cells {np.mean(values):.3f} m")
    return "\n".join(lines)


def paired(path: str, candidate: str, reference: str = "predictor") -> str:
    """Per cell (scenario, graph, delay): the paired difference candidate - reference over the
    seeds both ran to the horizon, its mean with a 95 % Student-t interval, and whether the
    interval lies entirely below zero (the candidate better on these seeds)."""
    from scipy import stats

    errors: dict[tuple, dict[int, float]] = defaultdict(dict)
    with open(path) as handle:
        for row in csv.DictReader(handle):
            if row["ended_by"] == "horizon" and row["policy"] in (candidate, reference):
                key = (row["scenario"], row["topology"], row["delay"], row["policy"])
                errors[key][int(row["seed"])] = float(row["formation_error"])
    cells = sorted({k[:3] for k in errors})
    lines = [f"| scenario | graph | tau (s) | {candidate} (m) | {reference} (m) | paired "
             "difference, 95 % (m) | better |", "|---|---|---|---|---|---|---|"]
    for cell in cells:
        mine, theirs = errors[(*cell, candidate)], errors[(*cell, reference)]
        seeds = sorted(set(mine) & set(theirs))
        if len(seeds) < 2:
            continue
        d = np.array([mine[s] - theirs[s] for s in seeds])
        half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
        better = d.mean() + half < 0
        lines.append(f"| {cell[0]} | {cell[1]} | {cell[2]} | "
                     f"{np.mean([mine[s] for s in seeds]):.3f} | "
                     f"{np.mean([theirs[s] for s in seeds]):.3f} | {d.mean():+.3f} ± {half:.3f}"
                     f" | {'yes' if better else 'no'} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("episodes")
    parser.add_argument("--candidate", default="ppo-generalist")
    parser.add_argument("--policies", nargs="+",
                        default=["ppo-generalist", "predictor", "paper-consensus", "random"])
    parser.add_argument("--paired", metavar="REFERENCE", default="",
                        help="instead: the paired difference candidate - REFERENCE per cell")
    args = parser.parse_args()
    if args.paired:
        print(paired(args.episodes, args.candidate, args.paired))
        return
    print(table(args.episodes, args.candidate, args.policies))


if __name__ == "__main__":
    main()
