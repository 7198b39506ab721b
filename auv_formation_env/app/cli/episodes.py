"""``demo``, ``simulate`` and ``reproduce``: single episodes and the paper's runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ...util.atomic import atomic_write_text
from .common import CliError, check_output_dir


def cmd_demo(args: argparse.Namespace) -> int:
    from ...dynamics.maneuver import ManeuverCase, run_maneuvers, validate_maneuvers
    from ...dynamics.vehicles import VEHICLES

    if args.out:
        check_output_dir("--out", Path(args.out), ["validation.json"], args.overwrite)
    cases, labels = [], []
    for spec in VEHICLES.values():
        top = spec.propeller.max_rpm
        for fraction in (1 / 3, 2 / 3, 1.0):
            cases.append(ManeuverCase(spec, round(top * fraction)))
            labels.append((spec.name, "straight", round(top * fraction), 0, 0))
        for rudder in (10, 15):
            cases.append(ManeuverCase(spec, top, rudder_deg=rudder))
            labels.append((spec.name, "turn", round(top), rudder, 0))
        cases.append(ManeuverCase(spec, top, stern_deg=5))
        labels.append((spec.name, "dive", round(top), 0, 5))
    validate_maneuvers(cases, args.duration, args.dt)
    print("auv-formation demo: open-loop validation manoeuvres of the 6-DoF vehicle models")
    print(f"(each from rest for {args.duration:g} s at dt = {args.dt:g} s, all in one batched "
          "integration)\n")
    results = run_maneuvers(cases, args.duration, args.dt)
    header = (f"{'vehicle':<16} {'test':<9} {'rpm':>5} {'rudder':>6} {'stern':>5} "
              f"{'speed m/s':>9} {'yaw deg/s':>9} {'radius m':>8} {'pitch deg':>9} "
              f"{'dive m/s':>8}")
    print(header)
    print("-" * len(header))
    table = []
    for (name, test, rpm, rudder, stern), result in zip(labels, results, strict=True):
        m = result.metrics
        radius = "-" if m["turning_radius"] is None else f"{m['turning_radius']:.1f}"
        print(f"{name:<16} {test:<9} {rpm:>5} {rudder:>6} {stern:>5} "
              f"{m['steady_surge_speed']:>9.3f} {m['steady_yaw_rate']:>9.2f} {radius:>8} "
              f"{m['steady_pitch']:>9.2f} {m['steady_dive_rate']:>8.3f}")
        table.append({"vehicle": name, "test": test, "rpm": rpm, "rudder_deg": rudder,
                      "stern_deg": stern, **m})
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "validation.json", json.dumps(table, indent=2))
        print(f"\nwrote {out / 'validation.json'}")
    return 0


# --- topology -------------------------------------------------------------------------------
#: What ``simulate --out`` writes (simulation.write_outputs and plots.episode_figures).
SIMULATE_FILES = ("trajectories.csv", "metrics.json", "top_view.png", "view_3d.png",
                  "states.png", "formation_error.png")


def cmd_simulate(args: argparse.Namespace) -> int:
    from ...environment import AUVFormationEnv
    from ...kernels.first_run import announce
    from ...task.scenario import get_scenario, load_toml
    from ..policies import resolve_policy
    from ..simulation import end_summary, episode_metrics, run_episode, write_outputs

    if args.delay is not None and args.delay < 0:
        raise CliError(f"auv-formation simulate: error: --delay: got {args.delay:g}; allowed: "
                       ">= 0 s")
    overrides = {}
    if args.delay is not None:
        overrides["delay"] = {"kind": "constant", "tau": args.delay}
        overrides["randomisation"] = {"delay_kinds": [], "loss_range": [0.0, 0.0]}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.action_level is not None:
        overrides["action_level"] = args.action_level
    base = load_toml(args.scenario) if args.scenario.endswith(".toml") else args.scenario
    scenario = get_scenario(base, **overrides)
    if args.out:
        check_output_dir("--out", Path(args.out), SIMULATE_FILES, args.overwrite)
    policy = resolve_policy(args.policy, scenario.neighbour_slots, scenario.max_acceleration,
                            scenario)
    env = AUVFormationEnv(scenario)
    announce("auv-formation simulate", [scenario.model], env.world.backend)
    episode = run_episode(env, policy, args.seed)
    metrics = {"scenario": scenario.name, "policy": args.policy, "seed": args.seed,
               "delay": args.delay, **episode_metrics(episode, scenario.dt,
                                                      scenario.success_threshold)}
    if episode.ended_by != "horizon":
        print(f"auv-formation simulate: warning: the episode ended before the horizon "
              f"({scenario.duration:g} s): {end_summary(episode)}", file=sys.stderr)
    if args.out:
        written = write_outputs(episode, metrics, Path(args.out),
                                f"{scenario.name}, {args.policy}")
        metrics["files"] = [str(p) for p in written]
    if args.json:
        print(json.dumps(metrics))
    else:
        for key, value in metrics.items():
            print(f"{key:>22}: {value}")
    return 0


# --- reproduce-paper ------------------------------------------------------------------------

def cmd_reproduce(args: argparse.Namespace) -> int:
    from ..reproduce import reproduce

    out = Path(args.out)
    check_output_dir("--out", out, ["reproduction.json", "reproduction.md"], args.overwrite)
    reproduce(out, seed=args.seed)
    print((out / "reproduction.md").read_text())
    print(f"figures and metrics in {out}/run*/")
    return 0


# --- evaluate -------------------------------------------------------------------------------
