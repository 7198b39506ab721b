"""``auv-formation reproduce-paper``: the paper's §4.1 and §4.2 runs as stated, plus contrasts.

Every run is one seeded episode through the environment's API with a baseline policy; the figures
of each run go to its own folder, and a Markdown table of the metrics to ``reproduction.md``.

Margins quoted here are those of the loop the environment simulates (``leader="exact"``: the
virtual leader held on its path, the followers' grounded Laplacian), with the paper's all-nodes
loop (Eq. 21-27) given beside them for comparison.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..analysis import delay_margin
from ..comms.generators import paper
from ..environment import AUVFormationEnv
from ..task.scenario import get_scenario
from ..util.atomic import atomic_write_text
from .policies import resolve_policy
from .simulation import episode_metrics, run_episode, write_outputs

#: Exact margin (s) of Eq. 16 with gamma = 2 on the paper's graph, of the loop simulated here.
MARGIN = delay_margin(paper().adjacency, 2.0, "eq16", "exact")

#: (label, preset, policy, tau) of each run; the first of each section is the paper's own setting.
RUNS = (
    ("§4.1 as stated: Eq. 16, tau = 0.5 s", "paper-homogeneous", "paper-consensus", 0.5),
    ("§4.1, tau = 0", "paper-homogeneous", "paper-consensus", 0.0),
    (f"§4.1, tau = 0.1 s (inside the exact margin {MARGIN:.3f} s of the loop simulated)",
     "paper-homogeneous", "paper-consensus", 0.1),
    ("§4.1, tau = 0.2 s", "paper-homogeneous", "paper-consensus", 0.2),
    ("§4.1, symmetric form, tau = 0.5 s", "paper-homogeneous", "paper-consensus:symmetric", 0.5),
    ("§4.1, predictor, tau = 0.5 s", "paper-homogeneous", "predictor", 0.5),
    ("§4.1 on the double integrator, tau = 0.5 s", "paper-double-integrator", "paper-consensus",
     0.5),
    ("§4.2 as stated: Eq. 35-36 on the Eq. 29 group, tau = 0.5 s", "paper-heterogeneous",
     "paper-heterogeneous", 0.5),
    ("§4.2, Eq. 35-36, tau = 0", "paper-heterogeneous", "paper-heterogeneous", 0.0),
    ("§4.2, Eq. 35-36, tau = 0.1 s", "paper-heterogeneous", "paper-heterogeneous", 0.1),
    ("§4.2, Eq. 35-36 symmetric form, tau = 0.1 s", "paper-heterogeneous",
     "paper-heterogeneous:symmetric", 0.1),
    ("§4.2, Eq. 35-36 symmetric form, tau = 0.5 s", "paper-heterogeneous",
     "paper-heterogeneous:symmetric", 0.5),
    ("§4.2 group under Eq. 16, tau = 0.5 s", "paper-heterogeneous", "paper-consensus", 0.5),
    ("§4.2 group, predictor, tau = 0.5 s", "paper-heterogeneous", "predictor", 0.5),
    ("Eq. 11 group with per-vehicle time constants, Eq. 16, tau = 0.5 s",
     "heterogeneous-kinematic", "paper-consensus", 0.5),
)


def reproduce(out: Path, seed: int = 0, runs=RUNS, duration: float | None = None) -> list[dict]:
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    extra = {} if duration is None else {"duration": duration}
    for k, (label, preset, policy_name, tau) in enumerate(runs):
        scenario = get_scenario(preset, delay={"kind": "constant", "tau": tau}, **extra)
        policy = resolve_policy(policy_name, scenario.neighbour_slots, scenario.max_acceleration,
                                scenario)
        episode = run_episode(AUVFormationEnv(scenario), policy, seed)
        metrics = episode_metrics(episode, scenario.dt, scenario.success_threshold)
        # "formed": the first time the mean formation error drops below the threshold.
        below = (episode.formation_error.mean(axis=1) < scenario.success_threshold).nonzero()[0]
        metrics["first_below_threshold"] = (float(episode.time[1:][below[0]]) if len(below)
                                            else None)
        write_outputs(episode, metrics, out / f"run{k}", label)
        rows.append({"run": k, "label": label, "preset": preset, "policy": policy_name,
                     "tau": tau, **metrics})
    graph = paper().adjacency
    found = {(form, leader): delay_margin(graph, 2.0, form, leader)
             for form in ("eq16", "symmetric") for leader in ("exact", "node")}
    atomic_write_text(out / "reproduction.json", json.dumps(rows, indent=2) + "\n")
    atomic_write_text(out / "reproduction.md", markdown(rows, found))
    return rows


def _fmt(value, digits=2) -> str:
    if value is None:
        return "never"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.{digits}f}"


def markdown(rows: list[dict], found: dict[tuple[str, str], float]) -> str:
    """The table, then the margins: ``found[(form, leader)]`` (s)."""
    lines = [
        "| run | ended | final error (m) | max error (m) | RMS last quarter (m) | settling (s) | "
        "converged | control energy | min separation (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        converged = "– (ended early)" if r["converged"] is None else _fmt(r["converged"])
        lines.append(
            f"| {r['label']} | {r['ended_by']} at {r['end_time']:g} s ({r['steps']} steps) | "
            f"{_fmt(r['final_formation_error'])} | "
            f"{_fmt(r['max_formation_error'])} | {_fmt(r['rms_last_quarter'])} | "
            f"{_fmt(r['settling_time'], 1)} | {converged} | "
            f"{_fmt(r['control_energy'], 0)} | {_fmt(r['min_separation'])} |")
    lines.append("")
    lines.append(
        "Exact delay margins of the paper's graph with gamma = 2 (double integrator, x and y; "
        "z has gamma_z = 1 and larger margins), of the loop simulated here (virtual leader held "
        f"on its path, the followers' grounded Laplacian): Eq. 16 {found['eq16', 'exact']:.4f} "
        f"s, symmetric form {found['symmetric', 'exact']:.4f} s. Of the paper's all-nodes loop "
        f"(Eq. 21-27), for comparison: {found['eq16', 'node']:.4f} s and "
        f"{found['symmetric', 'node']:.4f} s. "
        f"Threshold for settling and convergence: {rows[0]['threshold_m']:g} m.")
    return "\n".join(lines) + "\n"
