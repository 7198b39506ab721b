"""``report.md``: the sweep's tables with their intervals, and the figures beside it.
"""

from __future__ import annotations

import math
from pathlib import Path

from ...util.atomic import atomic_write_text
from ...visual.sweep_plots import save_drawn_delays, save_robustness
from .stats import aggregate, summary
from .sweep import SCENARIO_DELAY, Sweep, delay_label


def _interval(value: tuple[float, float, float], digits: int, bounds: bool = False) -> str:
    """``mean ± half-width``, or with ``bounds`` ``mean [low, high]``; "–" without a mean."""
    mean, low, high = value
    if math.isnan(mean):
        return "–"
    if math.isnan(low):
        return f"{mean:.{digits}f}"
    if bounds:
        return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"
    return f"{mean:.{digits}f} ± {(high - low) / 2:.{digits}f}"


def _range(value: tuple[float, float, float], digits: int) -> str:
    return _interval(value, digits, bounds=True)


def _seeds_text(seeds: tuple[int, ...]) -> str:
    seeds = tuple(int(s) for s in seeds)
    if seeds == tuple(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}..{seeds[-1]} ({len(seeds)})"
    listed = ", ".join(map(str, seeds[:10])) + (", ..." if len(seeds) > 10 else "")
    return f"{listed} ({len(seeds)})"


def write_report(sweep: Sweep, rows: dict[str, dict], out: Path) -> Path:
    table = aggregate(rows)
    spans = graph_margins(rows)
    margins = {topology: low for topology, (low, _) in spans.items()}
    several = len(sweep.scenarios) > 1
    lines = [
        "# Evaluation report", "",
        f"{len(rows)} episodes: policies {', '.join(sweep.policies)}; scenarios "
        f"{', '.join(sweep.scenarios)}; delays "
        f"{', '.join(d if d == SCENARIO_DELAY else f'{d:g} s' for d in sweep.delays)}"
        f" ('scenario': each scenario's own delay and loss models); topologies "
        f"{', '.join(sweep.topologies)}; seeds {_seeds_text(sweep.seeds)}; "
        f"{sweep.duration:g} s episodes. Every policy meets identical conditions for a given "
        "seed.", "",
        "Exact delay margins of Eq. 16 with gamma = 2 on the double integrator, for the loop "
        "the environment simulates (the leader exact), over the graphs the episodes drew (a "
        "range where they differ; bands and dashed lines use the smallest): "
        + ", ".join(f"{k} {lo:.4f} s" if lo == hi else f"{k} {lo:.4f}-{hi:.4f} s"
                    for k, (lo, hi) in spans.items()) + ".", "",
        "Episodes that ended early (a collision, where the scenario terminates on one, or a "
        "vehicle leaving the region) count as failures in the success rate, and are counted "
        "apart in the 'ended early' column; the formation error, settling time and energy of a "
        "cell are means over the episodes that reached the horizon only, so that every mean is "
        "over the same window.", "",
        "## Summary", "",
        "Best policy per graph and delay band (bands relative to the graph's exact margin): the "
        "highest success rate over the band's episodes, ties broken by the lower formation "
        "error. Success with its 95 % Clopper-Pearson interval; formation error as mean ± 95 % "
        "Student-t half-width.", "",
        ("| scenario " if several else "") + "| graph | delay band | delays (s) | best policy "
        "| success | formation error (m) | runner-up (success, error) |",
        ("|---" if several else "") + "|---|---|---|---|---|---|---|",
    ]
    for s in summary(rows, margins):
        best, second = s["best"], s["runner_up"]
        runner = "–" if second is None else (
            f"{second['policy']} ({second['successes']}/{second['episodes']}, "
            f"{_interval(second['formation_error'], 2)} m)")
        lines.append(
            (f"| {s['scenario']} " if several else "") + f"| {s['topology']} | {s['band']} | "
            f"{', '.join(best['delays'])} | {best['policy']} | "
            f"{best['successes']}/{best['episodes']} [{best['success'][1]:.2f}, "
            f"{best['success'][2]:.2f}] | "
            f"{_interval(best['formation_error'], 2)} | {runner} |")
    lines += [
        "", "## Every cell", "",
        "Formation error: RMS over the last quarter of the episode of the mean distance to the "
        "slots (m); final: the same distance at the last step. Where the final error is well "
        "below the last quarter's, the episode ended in the transient: the cell judges how fast "
        "a policy converges, not where it settles (lengthen --duration for the steady state). "
        "Success: settled below the scenario's threshold and stayed there; the rate "
        "with its 95 % Clopper-Pearson interval (exact binomial, within [0, 1]). Collision steps: "
        "mean over seeds with a 95 % percentile-bootstrap interval (never below zero), and the "
        "episodes with any collision. Other metrics: mean ± 95 % Student-t half-width over "
        "seeds; settling time over the episodes that settled.", "",
        "| scenario | topology | delay (s) | policy | formation error (m) | final (m) | success | "
        "settling (s, settled) | control energy | min separation (m) | collision steps "
        "(episodes) | ended early (collision, left region) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in table:
        lines.append(
            f"| {e['scenario']} | {e['topology']} | {delay_label(e['delay'])} | {e['policy']} | "
            f"{_interval(e['formation_error'], 2)} | "
            f"{_interval(e['final_formation_error'], 2)} | {_range(e['success'], 2)} | "
            f"{_interval(e['settling_time'], 1)} ({e['settled']}/{e['episodes']}) | "
            f"{_interval(e['control_energy'], 0)} | {_interval(e['min_separation'], 2)} | "
            f"{_range(e['collision_steps'], 1)} ({e['collided']}/{e['episodes']}) | "
            f"{e['collision'] + e['left_region']} ({e['collision']}, {e['left_region']}) |")
    lines += ["", "![robustness](robustness.png)", ""]
    drawn = [r for r in rows.values() if r["delay"] == SCENARIO_DELAY]
    if drawn:
        lines += ["Under each scenario's own (drawn) delays: every episode's formation error "
                  "against the delay bound it drew.", "", "![drawn delays](drawn_delays.png)",
                  ""]
        save_drawn_delays(drawn, margins, out / "drawn_delays.png")
    atomic_write_text(out / "report.md", "\n".join(lines))
    save_robustness(table, margins, out / "robustness.png")
    return out / "report.md"


def graph_margins(rows: dict[str, dict]) -> dict[str, tuple[float, float]]:
    """Per topology kind, the smallest and largest exact margin of the graphs its episodes drew."""
    out: dict[str, list[float]] = {}
    for row in rows.values():
        out.setdefault(row["topology"], []).append(float(row["margin"]))
    return {k: (min(v), max(v)) for k, v in out.items()}


def terminal_summary(rows: dict[str, dict]) -> str:
    """The report's summary as plain text for the terminal, one line per scenario, graph and
    delay band (the default suite: 18 lines under a two-line header)."""
    spans = graph_margins(rows)
    entries = summary(rows, {topology: low for topology, (low, _) in spans.items()})
    header = ("scenario", "graph", "delay band", "best policy", "success", "error (m)",
              "runner-up")
    table = [header]
    for s in entries:
        best, second = s["best"], s["runner_up"]
        mean = best["formation_error"][0]
        table.append((s["scenario"], s["topology"], s["band"], best["policy"],
                      f"{best['successes']}/{best['episodes']}",
                      "–" if math.isnan(mean) else f"{mean:.2f}",
                      "–" if second is None else
                      f"{second['policy']} {second['successes']}/{second['episodes']}"))
    widths = [max(len(row[k]) for row in table) for k in range(len(header))]
    lines = ["Best policy per graph and delay band (success over the band's episodes; error: "
             "mean formation error", "of those that reached the horizon; report.md has the "
             "intervals and every cell):"]
    lines += ["  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True))
              .rstrip() for row in table]
    return "\n".join(lines)
