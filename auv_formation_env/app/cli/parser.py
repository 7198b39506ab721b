"""The argument parser of ``auv-formation``: one subcommand per job, names listed in ``--help``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from .common import _Parser, delay_setting, finite_float, positive_float, seed
from .episodes import cmd_demo, cmd_reproduce, cmd_simulate
from .graphs import cmd_margin, cmd_topology
from .sweeps import cmd_bench, cmd_evaluate
from .vehicles import cmd_autopilot, cmd_maneuver


def _names_epilog() -> str:
    """The scenario presets and policy names, for ``--help``."""
    import textwrap

    from ...task.scenario import PRESETS
    from ..policies import POLICIES  # the registry, with the trained models registered

    def block(title: str, names: Sequence[str]) -> str:
        return f"{title}:\n" + textwrap.fill(", ".join(names), width=96, initial_indent="  ",
                                             subsequent_indent="  ", break_on_hyphens=False)

    return "\n".join((
        block("scenarios (--scenario, --scenarios; or a TOML file)", list(PRESETS)),
        block("policies (--policy, --policies)", list(POLICIES)),
        "outputs: simulate, demo, maneuver --csv, topology --plot and reproduce-paper refuse to "
        "replace\nearlier outputs unless --overwrite is given; evaluate continues one with "
        "--resume.",
    ))


def build_parser() -> argparse.ArgumentParser:
    from ... import __version__

    parser = _Parser(prog="auv-formation", description="AUV formation control environment",
                     epilog=_names_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    demo = sub.add_parser("demo", help="validation manoeuvres of the vehicle models")
    demo.add_argument("--duration", type=finite_float, default=200.0, help="s (default 200)")
    demo.add_argument("--dt", type=finite_float, default=0.05, help="step, s (default 0.05)")
    demo.add_argument("--out", help="folder for validation.json")
    demo.add_argument("--overwrite", action="store_true", help="replace an earlier validation.json")
    demo.set_defaults(func=cmd_demo)

    man = sub.add_parser("maneuver", help="one open-loop manoeuvre under constant commands")
    man.add_argument("--vehicle", default="remus100", help="vehicle parameter set")
    man.add_argument("--rpm", type=finite_float, default=1525.0, help="shaft speed (rpm)")
    man.add_argument("--rudder", type=finite_float, default=0.0, help="rudder angle (deg)")
    man.add_argument("--stern", type=finite_float, default=0.0, help="stern-plane angle (deg)")
    man.add_argument("--duration", type=finite_float, default=300.0, help="run length (s)")
    man.add_argument("--dt", type=finite_float, default=0.02, help="RK4 step (s)")
    man.add_argument("--current-north", type=finite_float, default=0.0,
                     help="current (m/s, speed at most 5)")
    man.add_argument("--current-east", type=finite_float, default=0.0,
                     help="current (m/s, speed at most 5)")
    man.add_argument("--crossflow", choices=["exact", "strips"], default=None,
                     help="cross-flow drag: exact integral or the 21-strip sum of Fossen's "
                          "remus100 file (default: the vehicle's own, exact)")
    man.add_argument("--csv", help="write the time series here (angles in deg, rates deg/s)")
    man.add_argument("--overwrite", action="store_true", help="replace an existing --csv file")
    man.add_argument("--json", action="store_true", help="print one JSON object")
    man.set_defaults(func=cmd_maneuver)

    ap = sub.add_parser("autopilot", help="step responses of the 6-DoF autopilots")
    ap.add_argument("--vehicle", default="remus100")
    ap.add_argument("--loop", default="all",
                    choices=["all", "surge_speed", "yaw_rate", "heading", "heave_rate", "depth"])
    ap.add_argument("--duration", type=finite_float, default=120.0, help="s (default 120)")
    ap.add_argument("--json", action="store_true")
    ap.set_defaults(func=cmd_autopilot)

    from ...comms.generators import KINDS
    from ...task.scenario import ACTION_LEVELS

    topo = sub.add_parser("topology", help="build and inspect a communication graph")
    topo.add_argument("--kind", choices=KINDS, default="paper")
    topo.add_argument("--adjacency", help="read an (n, n) adjacency from a text or CSV file")
    topo.add_argument("--n", type=int, help="nodes (line, ring, star, complete, knn, random, "
                      "proximity; default 5, at most 10001)")
    topo.add_argument("--clusters", type=int, default=4, help="hybrid: clusters m")
    topo.add_argument("--cluster-size", type=int, default=12,
                      help="hybrid: vehicles per cluster, its pilot included")
    topo.add_argument("--member-links", choices=["none", "all", "range"], default="none")
    topo.add_argument("--k", type=int, help="knn: neighbours (default 2)")
    topo.add_argument("--p", type=finite_float, help="random: edge probability (default 0.3)")
    topo.add_argument("--range", type=finite_float, default=400.0, help="proximity range (m)")
    topo.add_argument("--area", type=positive_float, default=1000.0, help="square side (m)")
    topo.add_argument("--seed", type=seed, default=0)
    topo.add_argument("--plot", help="write a picture of the graph (PNG)")
    topo.add_argument("--overwrite", action="store_true", help="replace an existing --plot file")
    topo.add_argument("--json", action="store_true")
    topo.set_defaults(func=cmd_topology)

    margin = sub.add_parser(
        "margin", help="delay margins of the paper's law on a graph",
        description="Delay margins of the paper's consensus law on the double integrator. "
        "--leader exact (default) is the loop the environment simulates (node 0 held on the "
        "reference path), --leader node the paper's all-nodes loop. Closed form per "
        "eigenvalue for the symmetric form (and for Eq. 16 on equal degrees); otherwise a "
        "frequency sweep of about 350 eigenvalue problems of the graph's size, with progress "
        "on stderr from 40 nodes.")
    margin.add_argument("--topology", choices=KINDS, default="paper")
    margin.add_argument("--adjacency", help="read an (n, n) adjacency from a text or CSV file "
                        "(node 0 the leader)")
    margin.add_argument("--leader", choices=["exact", "node"], default="exact",
                        help="exact: the environment's loop (default); node: the paper's")
    margin.add_argument("--n", type=int, default=5)
    margin.add_argument("--clusters", type=int, default=2)
    margin.add_argument("--cluster-size", type=int, default=3)
    margin.add_argument("--member-links", choices=["none", "all", "range"], default="none")
    margin.add_argument("--k", type=int, default=2, help="knn: neighbours")
    margin.add_argument("--p", type=finite_float, default=0.3, help="random: edge probability")
    margin.add_argument("--range", type=positive_float, default=400.0,
                        help="proximity range (m)")
    margin.add_argument("--area", type=positive_float, default=1000.0, help="square side (m)")
    margin.add_argument("--seed", type=seed, default=0)
    margin.add_argument("--gamma", type=finite_float, default=2.0)
    margin.add_argument("--form", choices=["eq16", "symmetric"], default="eq16")
    margin.add_argument("--no-simulate", action="store_true", help="skip the bisection")
    margin.add_argument("--json", action="store_true")
    margin.set_defaults(func=cmd_margin)

    sim = sub.add_parser("simulate", help="one episode of a policy: CSV, metrics, figures")
    sim.add_argument("--scenario", default="paper-homogeneous",
                     help="a preset name (listed in auv-formation --help), or a scenario TOML "
                     "file (save_toml writes one)")
    sim.add_argument("--action-level", choices=ACTION_LEVELS,
                     help="override the scenario's; baselines are composed for it")
    sim.add_argument("--policy", default="paper-consensus",
                     help="a policy name (listed in auv-formation --help) or ppo:PATH")
    sim.add_argument("--delay", type=finite_float, help="constant delay tau (s)")
    sim.add_argument("--seed", type=seed, default=0)
    sim.add_argument("--duration", type=finite_float, help="episode length (s)")
    sim.add_argument("--out", help="folder for trajectories.csv, metrics.json and figures")
    sim.add_argument("--overwrite", action="store_true", help="replace earlier outputs in --out")
    sim.add_argument("--json", action="store_true")
    sim.set_defaults(func=cmd_simulate)

    rep = sub.add_parser("reproduce-paper", help="the paper's §4 runs, with contrasts")
    rep.add_argument("--out", default="paper-reproduction", help="output folder")
    rep.add_argument("--seed", type=seed, default=0)
    rep.add_argument("--overwrite", action="store_true", help="replace an earlier reproduction")
    rep.set_defaults(func=cmd_reproduce)

    ev = sub.add_parser("evaluate", help="policies x delays x topologies x seeds, with a report")
    ev.add_argument("--policies", nargs="+", help="policy names (default: every baseline and "
                    "ppo-generalist); ppo:PATH for a trained model")
    ev.add_argument("--scenarios", nargs="+",
                    help="scenario presets (default paper-homogeneous paper-remus)")
    ev.add_argument("--delays", nargs="+", type=delay_setting,
                    help="constant delays in s, or 'scenario' for each scenario's own (random) "
                    "delay and loss models (default 0 0.1 0.2 0.5 1)")
    ev.add_argument("--topologies", nargs="+", choices=KINDS, help="default: paper ring star")
    ev.add_argument("--action-level", choices=ACTION_LEVELS,
                    help="override the scenarios' (baselines are composed for it)")
    seeds = ev.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, help="seeds 0..N-1 (default 20)")
    seeds.add_argument("--seed-list", nargs="+", type=int,
                       help="explicit seeds instead: distinct integers >= 0")
    ev.add_argument("--duration", type=finite_float, default=20.0, help="episode length (s)")
    ev.add_argument("--out", default="evaluation", help="output folder (default evaluation)")
    from ..evaluation import WORKERS_PER_CORE, max_workers

    ev.add_argument("--workers", type=int, default=2,
                    help=f"worker processes, 1 to {max_workers()} ({WORKERS_PER_CORE} per core "
                    "here); each runs seeds of one sweep cell (a policy, scenario, delay and "
                    "graph) at a time (default 2)")
    ev.add_argument("--resume", action="store_true",
                    help="continue the sweep in --out: keeps its whole rows, runs the rest; "
                    "refused if its manifest.json records other settings")
    ev.add_argument("--backend", choices=["process", "ray"], default="process",
                    help="local processes, or Ray tasks (the ray extra)")
    ev.add_argument("--simulator", choices=["numba", "numpy"], default=None,
                    help="the simulator's backend: compiled kernels, or the numpy reference "
                         "(default: $AUV_FORMATION_BACKEND, else numba)")
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=cmd_evaluate)

    bench = sub.add_parser("bench", help="environment throughput (prints measured figures)")
    bench.add_argument("--quick", action="store_true", help="tiny sizes, for a smoke test")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--peers", action="store_true",
                       help="MPE2 simple_spread and our cases, interleaved, with ratios")
    bench.add_argument("--torchrl", action="store_true",
                       help="the native TorchRL env against the VecEnv and PettingZooWrapper "
                            "(needs the torchrl extra)")
    bench.set_defaults(func=cmd_bench)
    return parser
