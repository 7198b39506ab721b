"""Cell statistics: means with t intervals, exact (Clopper-Pearson) intervals for rates,
bootstrap intervals for counts, and the tables of cells the report and the figures read.
"""

from __future__ import annotations

import math

import numpy as np

from ...core.task import ENDINGS
from .sweep import SCENARIO_DELAY, delay_label


def nan_last(value: float) -> float:
    """Sort key that puts a missing mean after every number."""
    return math.inf if math.isnan(value) else value


def label_order(label: str) -> tuple:
    """Constant delays in increasing order, then the scenario's own."""
    return (1, 0.0) if label == SCENARIO_DELAY else (0, float(label))


#: Confidence level of every interval in the report.
CONFIDENCE = 0.95


def _too_few(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, nan, nan) of fewer than two values: no interval; all NaN for none."""
    mean = float(values[0]) if len(values) else math.nan
    return mean, math.nan, math.nan


def mean_interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and its Student-t interval, over the finite values (for metrics that are roughly
    normal over seeds: formation error, settling time, energy, separation)."""
    from scipy import stats

    values = values[np.isfinite(values)]
    if len(values) < 2:
        return _too_few(values)
    mean = float(values.mean())
    half = float(stats.t.ppf(0.5 + CONFIDENCE / 2, len(values) - 1) * values.std(ddof=1)
                 / math.sqrt(len(values)))
    return mean, mean - half, mean + half


def proportion_interval(successes: int, trials: int) -> tuple[float, float]:
    """Clopper-Pearson ("exact") interval of a success probability from 0/1 episodes: it never
    leaves [0, 1] and covers at least the nominal level for every n, which matters at 20 seeds
    where a normal approximation gives 1.00 +- 0.00 for 20 of 20."""
    from scipy import stats

    ci = stats.binomtest(successes, trials).proportion_ci(CONFIDENCE, method="exact")
    return float(ci.low), float(ci.high)


def count_interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean of non-negative counts (collision steps) and its percentile-bootstrap interval. The
    counts are mostly 0 with a few large ones, far from normal; percentiles of resampled means stay
    within [min, max] of the data, so the interval never goes below zero. Fixed resampling seed,
    so reports compare bit for bit."""
    from scipy import stats

    values = values[np.isfinite(values)]
    if len(values) < 2:
        return _too_few(values)
    mean = float(values.mean())
    ci = stats.bootstrap((values,), np.mean, confidence_level=CONFIDENCE, n_resamples=9999,
                         method="percentile", rng=np.random.default_rng(0)).confidence_interval
    return mean, float(ci.low), float(ci.high)


def _values(members: list[dict], metric: str) -> np.ndarray:
    return np.array([float(r[metric]) if r[metric] not in ("", None) else math.nan
                     for r in members])


def aggregate(rows: dict[str, dict]) -> list[dict]:
    """One entry per cell: ``(mean, low, high)`` per metric, and the counts behind them."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows.values():
        delay = row["delay"]
        delay = delay if delay == SCENARIO_DELAY else float(delay)
        key = (row["policy"], row["scenario"], row["topology"], delay)
        groups.setdefault(key, []).append(row)
    out = []
    for (policy, scenario, topology, delay), members in sorted(groups.items(),
                                                               key=lambda kv: _sort_key(kv[0])):
        entry = {"policy": policy, "scenario": scenario, "topology": topology, "delay": delay,
                 "episodes": len(members)}
        full = [r for r in members if r["ended_by"] == "horizon"]
        for ending in ENDINGS[2:]:  # after "running" and "horizon"
            entry[ending] = sum(r["ended_by"] == ending for r in members)
        entry["full"] = len(full)
        for metric in ("formation_error", "final_formation_error", "settling_time",
                       "control_energy"):
            entry[metric] = mean_interval(_values(full, metric))
        entry["min_separation"] = mean_interval(_values(members, "min_separation"))
        entry["settled"] = int(np.isfinite(_values(full, "settling_time")).sum())
        successes = int(_values(members, "success").sum())
        entry["successes"] = successes
        entry["success"] = (successes / len(members), *proportion_interval(successes,
                                                                             len(members)))
        collisions = _values(members, "collision_steps")
        entry["collision_steps"] = count_interval(collisions)
        entry["collided"] = int((collisions > 0).sum())
        out.append(entry)
    return out


def _sort_key(key: tuple) -> tuple:
    policy, scenario, topology, delay = key
    return (policy, scenario, topology, (1, 0.0) if delay == SCENARIO_DELAY else (0, delay))


#: Delay bands of the summary, in order: relative to each graph's exact margin of Eq. 16.
BANDS = ("no delay", "within the margin", "beyond the margin", "scenario's own")


def delay_band(delay, margin: float) -> str:
    """The summary's band of a delay setting, given the graph's exact delay margin (s)."""
    if delay == SCENARIO_DELAY:
        return BANDS[3]
    if float(delay) == 0.0:
        return BANDS[0]
    return BANDS[1] if float(delay) <= margin else BANDS[2]


def summary(rows: dict[str, dict], margins: dict[str, float]) -> list[dict]:
    """Best policy per scenario, graph and delay band: the highest success rate over the band's
    episodes, ties broken by the lower mean formation error; the runner-up beside it."""
    pools: dict[tuple, dict[str, list[dict]]] = {}
    for row in rows.values():
        delay = row["delay"] if row["delay"] == SCENARIO_DELAY else float(row["delay"])
        key = (row["scenario"], row["topology"], delay_band(delay, margins[row["topology"]]))
        pools.setdefault(key, {}).setdefault(row["policy"], []).append(row)
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows.values()))
    topologies = list(dict.fromkeys(r["topology"] for r in rows.values()))
    out = []
    for key in sorted(pools, key=lambda k: (scenarios.index(k[0]), topologies.index(k[1]),
                                            BANDS.index(k[2]))):
        ranked = []
        for policy, members in pools[key].items():
            successes = int(_values(members, "success").sum())
            error = mean_interval(_values([r for r in members if r["ended_by"] == "horizon"],
                                          "formation_error"))
            rate = successes / len(members)
            ranked.append({"policy": policy, "successes": successes, "episodes": len(members),
                           "success": (rate, *proportion_interval(successes, len(members))),
                           "formation_error": error,
                           "delays": sorted({delay_label(r["delay"] if r["delay"] ==
                                                          SCENARIO_DELAY else float(r["delay"]))
                                             for r in members}, key=label_order)})
        ranked.sort(key=lambda e: (-e["success"][0], nan_last(e["formation_error"][0]),
                                   e["policy"]))
        out.append({"scenario": key[0], "topology": key[1], "band": key[2],
                    "best": ranked[0], "runner_up": ranked[1] if len(ranked) > 1 else None})
    return out
