"""The ``auv-formation`` command line.

Every subcommand turns bad input into a one-line message on stderr and exit status 2, and writes
its files atomically (a temporary file renamed into place), so nothing already written is damaged.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .atomic import atomic_write_text


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (argparse prints the whole usage by default)."""

    def error(self, message: str):  # type: ignore[override]
        raise CliError(f"{self.prog}: error: {message}")


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"got {text}; allowed: a number > 0")
    return value


def _seed(text: str) -> int:
    """A seed for numpy's generators: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}; allowed: an integer >= 0") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"got {value}; allowed: an integer >= 0")
    return value


def _delay_setting(text: str):
    return text if text == "scenario" else _finite_float(text)


def _check_output_file(flag: str, path: Path, overwrite: bool) -> None:
    """Before any work: ``path`` can be written, and does not exist unless ``--overwrite``."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise CliError(f"auv-formation: error: {flag}: {path} is a directory; allowed: a file "
                       "path")
    if not parent.is_dir():
        raise CliError(f"auv-formation: error: {flag}: folder {parent} does not exist; allowed: "
                       "a file in an existing folder")
    if not os.access(parent, os.W_OK):
        raise CliError(f"auv-formation: error: {flag}: folder {parent} is not writable")
    if path.exists() and not overwrite:
        raise CliError(f"auv-formation: error: {flag}: {path} exists; allowed: --overwrite to "
                       f"replace it, or another {flag}")


def _check_output_dir(flag: str, out: Path, files: Sequence[str], overwrite: bool) -> None:
    """Before any work: the folder ``out`` can be made or written, and holds none of ``files``
    (what the command writes) unless ``--overwrite``."""
    if out.exists() and not out.is_dir():
        raise CliError(f"auv-formation: error: {flag}: {out} is a file; allowed: a folder")
    existing = out if out.exists() else next(p for p in out.absolute().parents if p.exists())
    if not os.access(existing, os.W_OK):
        raise CliError(f"auv-formation: error: {flag}: folder {existing} is not writable")
    found = [name for name in files if (out / name).exists()]
    if found and not overwrite:
        raise CliError(f"auv-formation: error: {flag}: {out / found[0]} exists; allowed: "
                       f"--overwrite to replace the files in {out}, or another {flag}")


def _write_csv(path: Path, header: Sequence[str], rows) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([[f"{v:.9g}" for v in row] for row in rows])
    atomic_write_text(path, buffer.getvalue())


# --- maneuver ------------------------------------------------------------------------------

def _cmd_maneuver(args: argparse.Namespace) -> int:
    import dataclasses

    from .dynamics.maneuver import MANEUVER_COLUMNS, MAX_CURRENT, run_maneuver
    from .dynamics.vehicles import get_vehicle

    spec = get_vehicle(args.vehicle)
    if args.crossflow is not None:
        spec = dataclasses.replace(spec, crossflow=args.crossflow)
    for flag, value in (("--current-north", args.current_north),
                        ("--current-east", args.current_east)):
        if abs(value) > MAX_CURRENT:
            raise CliError(f"auv-formation maneuver: error: {flag}: got {value:g} m/s; allowed: "
                           f"-{MAX_CURRENT:g} to {MAX_CURRENT:g} m/s (and a current speed of at "
                           f"most {MAX_CURRENT:g} m/s)")
    if args.csv:
        _check_output_file("--csv", Path(args.csv), args.overwrite)
    result = run_maneuver(
        spec, args.rpm, args.rudder, args.stern, args.duration, args.dt,
        current_ned=(args.current_north, args.current_east, 0.0),
    )
    if args.csv:
        _write_csv(Path(args.csv), MANEUVER_COLUMNS, result.table)
    summary = {
        "vehicle": spec.name, "rpm": args.rpm, "rudder_deg": args.rudder,
        "stern_deg": args.stern, "crossflow": spec.crossflow, "duration": args.duration,
        "dt": args.dt, **result.metrics,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>20}: {value if not isinstance(value, float) else f'{value:.4g}'}")
    return 0


# --- autopilot step responses ---------------------------------------------------------------

def _cmd_autopilot(args: argparse.Namespace) -> int:
    from .dynamics.maneuver import STEP_TESTS, step_response
    from .dynamics.vehicles import get_vehicle

    spec = get_vehicle(args.vehicle)
    loops = list(STEP_TESTS) if args.loop == "all" else [args.loop]
    rows = [step_response(spec, loop, duration=args.duration) for loop in loops]
    if args.json:
        print(json.dumps({"vehicle": spec.name, "responses": rows}))
        return 0
    print(f"{spec.name} autopilot step responses")
    print(f"{'loop':<12} {'step':>10} {'rise 10-90% s':>14} {'overshoot %':>12} "
          f"{'steady error %':>15} {'settle 5% s':>12}")
    for r in rows:
        fmt = lambda v: "never" if v is None else f"{v:.2f}"  # noqa: E731
        print(f"{r['loop']:<12} {r['step']:>6.3g} {r['unit']:<4}{fmt(r['rise_time_s']):>13} "
              f"{r['overshoot_percent']:>12.1f} {r['steady_error_percent']:>15.2f} "
              f"{fmt(r['settling_time_5pct_s']):>12}")
    return 0


# --- demo: the main job until the evaluation harness lands ----------------------------------

def _cmd_demo(args: argparse.Namespace) -> int:
    from .dynamics.maneuver import ManeuverCase, run_maneuvers, validate_maneuvers
    from .dynamics.vehicles import VEHICLES

    if args.out:
        _check_output_dir("--out", Path(args.out), ["validation.json"], args.overwrite)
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

def _topology_summary(topo) -> dict:
    import numpy as np

    eig = topo.eigenvalues
    if np.all(np.abs(np.imag(eig)) < 1e-9):
        eigenvalues = [round(float(v), 12) + 0.0 for v in np.real(eig)]
    else:
        eigenvalues = [[round(float(v.real), 12), round(float(v.imag), 12)] for v in eig]
    root = 0 if topo.leader is None else topo.leader
    rooted = topo.directed or topo.leader is not None
    cut = topo.cut_off_from(root) if rooted else ([] if topo.is_connected else
                                                   topo.cut_off_from(root))
    return {
        "name": topo.name,
        "nodes": topo.n,
        "directed": topo.directed,
        "leader": topo.leader,
        "edges": [[i, j, w] for i, j, w in topo.edges],
        "connected": topo.is_connected if not topo.directed else not cut,
        "cut_off": cut,
        "eigenvalues": eigenvalues,
        "algebraic_connectivity": round(topo.algebraic_connectivity, 12),
    }


def _load_adjacency(path: str):
    import numpy as np

    from .comms import Topology

    try:
        a = np.loadtxt(path, delimiter="," if path.endswith(".csv") else None, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ValueError(f"adjacency file {path!r}: {exc}") from None
    return Topology(a, directed=not np.array_equal(a, a.T), leader=0, name=Path(path).stem)


#: Most nodes ``topology`` builds: it lists every link and computes every Laplacian eigenvalue
#: (O(n^2) memory, O(n^3) time). Measured: a complete graph of 2000 nodes takes 19 s, 1.3 GB and
#: prints 72 MB of JSON.
TOPOLOGY_MAX_NODES = 2000


def _cmd_topology(args: argparse.Namespace) -> int:
    import numpy as np

    from .comms.generators import MAX_NODES, circle_layout, dense_gib, from_kind

    if args.n is not None and (args.adjacency or args.kind in ("paper", "hybrid")):
        source = "--adjacency" if args.adjacency else f"--kind {args.kind}"
        sizes = {"paper": "a 5-node graph", "hybrid": "1 + clusters * cluster_size nodes"}
        what = "the file's size" if args.adjacency else sizes[args.kind]
        raise CliError(f"auv-formation topology: error: --n: got {args.n} with {source} "
                       f"({what}); allowed: --n only with line, ring, star, complete, knn, "
                       "random or proximity")
    for flag, value, kind in (("--k", args.k, "knn"), ("--p", args.p, "random")):
        if value is not None and (args.adjacency or args.kind != kind):
            source = "--adjacency" if args.adjacency else f"--kind {args.kind}"
            raise CliError(f"auv-formation topology: error: {flag}: got {value:g} with {source}, "
                           f"which does not use it; allowed: {flag} only with --kind {kind}")
    nodes = 1 + args.clusters * args.cluster_size if args.kind == "hybrid" else args.n
    if not args.adjacency and nodes is not None and nodes > TOPOLOGY_MAX_NODES:
        flag = "--clusters * --cluster-size + 1" if args.kind == "hybrid" else "--n"
        need = f"; the graph alone needs {dense_gib(nodes):.3g} GiB" if nodes > MAX_NODES else ""
        raise CliError(f"auv-formation topology: error: {flag}: got {nodes} nodes; allowed: at "
                       f"most {TOPOLOGY_MAX_NODES} for this command, which lists every link and "
                       f"every Laplacian eigenvalue (the library's generators take up to "
                       f"{MAX_NODES}){need}")
    if args.plot:
        _check_output_file("--plot", Path(args.plot), args.overwrite)
    if args.adjacency:
        topo = _load_adjacency(args.adjacency)
        positions = circle_layout(topo.n)
    else:
        topo, positions = from_kind(
            args.kind, n=5 if args.n is None else args.n, rng=np.random.default_rng(args.seed),
            k=2 if args.k is None else args.k, p=0.3 if args.p is None else args.p,
            comm_range=args.range, area=args.area, clusters=args.clusters,
            cluster_size=args.cluster_size, member_links=args.member_links,
        )
    summary = _topology_summary(topo)
    if args.plot:
        from .render_graph import draw_topology

        draw_topology(topo, positions, args.plot)
    if args.json:
        print(json.dumps(summary))
        return 0
    kind = "directed" if topo.directed else "undirected"
    print(f"{summary['name']}: {topo.n} nodes, {len(summary['edges'])} directed links ({kind})")
    status = "yes" if summary["connected"] else f"no (cut off: {summary['cut_off']})"
    print(f"{'rooted at leader' if topo.directed else 'connected'}: {status}")
    print("edges (receiver <- sender: weight):")
    for i, j, w in summary["edges"]:
        print(f"  {i} <- {j}: {w:g}")
    print("Laplacian eigenvalues:", summary["eigenvalues"])
    print(f"algebraic connectivity: {summary['algebraic_connectivity']:.6g}")
    return 0


# --- margin ---------------------------------------------------------------------------------

def _cmd_margin(args: argparse.Namespace) -> int:
    import dataclasses

    import numpy as np

    from .analysis import margins
    from .analysis.margins import closed_loop, stderr_progress, sweep_points
    from .comms.generators import from_kind

    if args.adjacency:
        topo = _load_adjacency(args.adjacency)
    else:
        topo, _ = from_kind(args.topology, n=args.n, rng=np.random.default_rng(args.seed),
                            k=args.k, p=args.p, comm_range=args.range, area=args.area,
                            clusters=args.clusters, cluster_size=args.cluster_size,
                            member_links=args.member_links)
    loop = closed_loop(topo.adjacency, args.leader)  # a graph cut off: one line, exit 2
    progress = None
    if args.form == "eq16" and not loop.regular and loop.n >= 40:
        print(f"margin: Eq. 16 on {loop.n} nodes of unequal degree: frequency sweep of about "
              f"{sweep_points()} eigenvalue problems of size {loop.n} (O(n^3) each)",
              file=sys.stderr)
        progress = stderr_progress("margin: sweep")
    if not args.no_simulate and loop.n >= 40:
        print("margin: the simulated margin bisects with 12 simulations of the delay equation "
              "(--no-simulate skips it)", file=sys.stderr)
    report = margins(topo.adjacency, gamma=args.gamma, form=args.form,
                     simulate=not args.no_simulate, leader=args.leader, progress=progress)
    data = dataclasses.asdict(report)
    if args.json:
        print(json.dumps(data))
        return 0
    which = ("exact: the loop the environment simulates (leader held on its path; the "
             "followers' grounded Laplacian)" if report.leader == "exact" else
             "node: the paper's loop (Eq. 21-27, every node runs the law; the Laplacian)")
    print(f"{topo.name or 'graph'}: form {report.form}, gamma {report.gamma:g}, loop {which}")
    diagonal = any("exact_margin" in row for row in report.per_eigenvalue)
    print("eigenvalue  Theorem 1 bound (s)" + ("  exact factor margin (s)" if diagonal else ""))
    for row in report.per_eigenvalue:
        lam = row["eigenvalue"]
        label = f"{lam:>10.4f}" if isinstance(lam, float) else f"{lam[0]:.3f}{lam[1]:+.3f}j"
        bound = row.get("theorem1_bound")
        text = f"{label:>10}  " + (f"{bound:>19.5f}" if bound is not None else
                                  f"{'(lambda = 0)' if lam == 0 else '(complex)':>19}")
        if "exact_margin" in row:
            text += f"  {row['exact_margin']:>23.5f}"
        print(text)
    print(f"Theorem 1 bound (min over nonzero real eigenvalues): {report.theorem1_bound:.5f} s")
    print(f"exact delay margin: {report.exact_margin:.5f} s")
    if report.simulated_margin is not None:
        print(f"simulated margin (bisection, double integrator): {report.simulated_margin:.5f} s")
    return 0


# --- simulate -------------------------------------------------------------------------------

#: What ``simulate --out`` writes (simulation.write_outputs and plots.episode_figures).
SIMULATE_FILES = ("trajectories.csv", "metrics.json", "top_view.png", "view_3d.png",
                  "states.png", "formation_error.png")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .environment import AUVFormationEnv
    from .policies import resolve_policy
    from .simulation import end_summary, episode_metrics, run_episode, write_outputs
    from .task.scenario import get_scenario, load_toml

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
        _check_output_dir("--out", Path(args.out), SIMULATE_FILES, args.overwrite)
    policy = resolve_policy(args.policy, scenario.neighbour_slots, scenario.max_acceleration,
                            scenario)
    env = AUVFormationEnv(scenario)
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

def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    out = Path(args.out)
    _check_output_dir("--out", out, ["reproduction.json", "reproduction.md"], args.overwrite)
    reproduce(out, seed=args.seed)
    print((out / "reproduction.md").read_text())
    print(f"figures and metrics in {out}/run*/")
    return 0


# --- evaluate -------------------------------------------------------------------------------

def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .evaluation import Sweep, evaluate

    out = Path(args.out)
    try:
        defaults = Sweep()
        if args.seeds is not None and args.seeds < 1:
            raise ValueError(f"seeds: got {args.seeds}; allowed: --seeds N with N >= 1 "
                             "(seeds 0..N-1), or --seed-list")
        if args.seed_list is not None:
            seeds = tuple(args.seed_list)
        else:
            seeds = tuple(range(args.seeds)) if args.seeds is not None else defaults.seeds
        sweep = Sweep(
            policies=tuple(args.policies or defaults.policies),
            scenarios=tuple(args.scenarios or defaults.scenarios),
            delays=tuple(args.delays if args.delays is not None else defaults.delays),
            topologies=tuple(args.topologies or defaults.topologies),
            seeds=seeds, duration=args.duration,
            overrides={"action_level": args.action_level} if args.action_level else {},
        )
        path = evaluate(sweep, out, workers=args.workers, resume=args.resume,
                        progress=not args.no_progress, backend=args.backend)
    except KeyboardInterrupt:
        print(f"auv-formation evaluate: interrupted; finished episodes are kept in {out}, and "
              "the same command with --resume continues", file=sys.stderr)
        return 130
    print(f"wrote {path}, {out / 'report.md'} and {out / 'robustness.png'}")
    return 0


# --- bench ----------------------------------------------------------------------------------

def _cmd_bench(args: argparse.Namespace) -> int:
    import os
    import platform

    if args.peers:
        from .benchmarks.peers import print_peers, run_peers

        result = run_peers(quick=args.quick)
        if args.json:
            print(json.dumps(result))
        else:
            print_peers(result)
        return 0
    from .benchmarks.env import run_all

    result = run_all(quick=args.quick)
    result["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count(),
                         "processor": platform.processor() or platform.machine(),
                         "omp_num_threads": os.environ.get("OMP_NUM_THREADS")}
    if args.json:
        print(json.dumps(result))
        return 0
    print("ParallelEnv env-steps/s (ring graph, constant 0.5 s delay):")
    for row in result["parallel_env"]:
        print(f"  {row['model']:<18} N = {row['followers']:>3}: {row['env_steps_per_s']:>9,.0f}")
    print("VecEnv agent-steps/s:")
    if isinstance(result["vec_env"], str):
        print(f"  {result['vec_env']}")
    else:
        for row in result["vec_env"]:
            print(f"  {row['model']:<18} {row['slots']} slots: "
                  f"{row['agent_steps_per_s']:>11,.0f}")
    print("ParallelEnv under the hybrid topology (kinematic):")
    for row in result["hybrid"]:
        print(f"  {row['followers']:>5} followers, {row['links']:>5} links: "
              f"{row['env_steps_per_s']:>8,.1f} env-steps/s, "
              f"{row['us_per_agent_plus_link']:.2f} us per (agent + link)")
    return 0


# --- entry point ----------------------------------------------------------------------------

def _names_epilog() -> str:
    """The scenario presets and policy names, for ``--help``."""
    import textwrap

    from baselines import POLICIES

    from .policies import SHIPPED
    from .task.scenario import PRESETS

    def block(title: str, names: Sequence[str]) -> str:
        return f"{title}:\n" + textwrap.fill(", ".join(names), width=96, initial_indent="  ",
                                             subsequent_indent="  ", break_on_hyphens=False)

    return "\n".join((
        block("scenarios (--scenario, --scenarios; or a TOML file)", list(PRESETS)),
        block("policies (--policy, --policies)", [*POLICIES, *SHIPPED, "ppo:PATH"]),
        "outputs: simulate, demo, maneuver --csv, topology --plot and reproduce-paper refuse to "
        "replace\nearlier outputs unless --overwrite is given; evaluate continues one with "
        "--resume.",
    ))


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="auv-formation", description="AUV formation control environment",
                     epilog=_names_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    demo = sub.add_parser("demo", help="validation manoeuvres of the vehicle models")
    demo.add_argument("--duration", type=_finite_float, default=200.0, help="s (default 200)")
    demo.add_argument("--dt", type=_finite_float, default=0.05, help="step, s (default 0.05)")
    demo.add_argument("--out", help="folder for validation.json")
    demo.add_argument("--overwrite", action="store_true", help="replace an earlier validation.json")
    demo.set_defaults(func=_cmd_demo)

    man = sub.add_parser("maneuver", help="one open-loop manoeuvre under constant commands")
    man.add_argument("--vehicle", default="remus100", help="vehicle parameter set")
    man.add_argument("--rpm", type=_finite_float, default=1525.0, help="shaft speed (rpm)")
    man.add_argument("--rudder", type=_finite_float, default=0.0, help="rudder angle (deg)")
    man.add_argument("--stern", type=_finite_float, default=0.0, help="stern-plane angle (deg)")
    man.add_argument("--duration", type=_finite_float, default=300.0, help="run length (s)")
    man.add_argument("--dt", type=_finite_float, default=0.02, help="RK4 step (s)")
    man.add_argument("--current-north", type=_finite_float, default=0.0,
                     help="current (m/s, speed at most 5)")
    man.add_argument("--current-east", type=_finite_float, default=0.0,
                     help="current (m/s, speed at most 5)")
    man.add_argument("--crossflow", choices=["exact", "strips"], default=None,
                     help="cross-flow drag: exact integral or the 21-strip sum of Fossen's "
                          "remus100 file (default: the vehicle's own, exact)")
    man.add_argument("--csv", help="write the time series here (angles in deg, rates deg/s)")
    man.add_argument("--overwrite", action="store_true", help="replace an existing --csv file")
    man.add_argument("--json", action="store_true", help="print one JSON object")
    man.set_defaults(func=_cmd_maneuver)

    ap = sub.add_parser("autopilot", help="step responses of the 6-DoF autopilots")
    ap.add_argument("--vehicle", default="remus100")
    ap.add_argument("--loop", default="all",
                    choices=["all", "surge_speed", "yaw_rate", "heading", "heave_rate", "depth"])
    ap.add_argument("--duration", type=_finite_float, default=120.0, help="s (default 120)")
    ap.add_argument("--json", action="store_true")
    ap.set_defaults(func=_cmd_autopilot)

    from .comms.generators import KINDS
    from .task.scenario import ACTION_LEVELS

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
    topo.add_argument("--p", type=_finite_float, help="random: edge probability (default 0.3)")
    topo.add_argument("--range", type=_finite_float, default=400.0, help="proximity range (m)")
    topo.add_argument("--area", type=_positive_float, default=1000.0, help="square side (m)")
    topo.add_argument("--seed", type=_seed, default=0)
    topo.add_argument("--plot", help="write a picture of the graph (PNG)")
    topo.add_argument("--overwrite", action="store_true", help="replace an existing --plot file")
    topo.add_argument("--json", action="store_true")
    topo.set_defaults(func=_cmd_topology)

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
    margin.add_argument("--p", type=_finite_float, default=0.3, help="random: edge probability")
    margin.add_argument("--range", type=_finite_float, default=400.0, help="proximity range (m)")
    margin.add_argument("--area", type=_finite_float, default=1000.0, help="square side (m)")
    margin.add_argument("--seed", type=int, default=0)
    margin.add_argument("--gamma", type=_finite_float, default=2.0)
    margin.add_argument("--form", choices=["eq16", "symmetric"], default="eq16")
    margin.add_argument("--no-simulate", action="store_true", help="skip the bisection")
    margin.add_argument("--json", action="store_true")
    margin.set_defaults(func=_cmd_margin)

    sim = sub.add_parser("simulate", help="one episode of a policy: CSV, metrics, figures")
    sim.add_argument("--scenario", default="paper-homogeneous",
                     help="a preset name (listed in auv-formation --help), or a scenario TOML "
                     "file (save_toml writes one)")
    sim.add_argument("--action-level", choices=ACTION_LEVELS,
                     help="override the scenario's; baselines are composed for it")
    sim.add_argument("--policy", default="paper-consensus",
                     help="a policy name (listed in auv-formation --help) or ppo:PATH")
    sim.add_argument("--delay", type=_finite_float, help="constant delay tau (s)")
    sim.add_argument("--seed", type=_seed, default=0)
    sim.add_argument("--duration", type=_finite_float, help="episode length (s)")
    sim.add_argument("--out", help="folder for trajectories.csv, metrics.json and figures")
    sim.add_argument("--overwrite", action="store_true", help="replace earlier outputs in --out")
    sim.add_argument("--json", action="store_true")
    sim.set_defaults(func=_cmd_simulate)

    rep = sub.add_parser("reproduce-paper", help="the paper's §4 runs, with contrasts")
    rep.add_argument("--out", default="paper-reproduction", help="output folder")
    rep.add_argument("--seed", type=_seed, default=0)
    rep.add_argument("--overwrite", action="store_true", help="replace an earlier reproduction")
    rep.set_defaults(func=_cmd_reproduce)

    ev = sub.add_parser("evaluate", help="policies x delays x topologies x seeds, with a report")
    ev.add_argument("--policies", nargs="+", help="policy names (default: every baseline and "
                    "ppo-generalist); ppo:PATH for a trained model")
    ev.add_argument("--scenarios", nargs="+",
                    help="scenario presets (default paper-homogeneous paper-remus)")
    ev.add_argument("--delays", nargs="+", type=_delay_setting,
                    help="constant delays in s, or 'scenario' for each scenario's own (random) "
                    "delay and loss models (default 0 0.1 0.2 0.5 1)")
    ev.add_argument("--topologies", nargs="+", choices=KINDS, help="default: paper ring star")
    ev.add_argument("--action-level", choices=ACTION_LEVELS,
                    help="override the scenarios' (baselines are composed for it)")
    seeds = ev.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, help="seeds 0..N-1 (default 20)")
    seeds.add_argument("--seed-list", nargs="+", type=int,
                       help="explicit seeds instead: distinct integers >= 0")
    ev.add_argument("--duration", type=_finite_float, default=20.0, help="episode length (s)")
    ev.add_argument("--out", default="evaluation", help="output folder (default evaluation)")
    from .evaluation import WORKERS_PER_CORE, max_workers

    ev.add_argument("--workers", type=int, default=2,
                    help=f"worker processes, 1 to {max_workers()} ({WORKERS_PER_CORE} per core "
                    "here); each runs seeds of one sweep cell (a policy, scenario, delay and "
                    "graph) at a time (default 2)")
    ev.add_argument("--resume", action="store_true",
                    help="continue the sweep in --out: keeps its whole rows, runs the rest; "
                    "refused if its manifest.json records other settings")
    ev.add_argument("--backend", choices=["process", "ray"], default="process",
                    help="local processes, or Ray tasks (the ray extra)")
    ev.add_argument("--no-progress", action="store_true", help="no progress bar")
    ev.set_defaults(func=_cmd_evaluate)

    bench = sub.add_parser("bench", help="environment throughput (prints measured figures)")
    bench.add_argument("--quick", action="store_true", help="tiny sizes, for a smoke test")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--peers", action="store_true",
                       help="MPE2 simple_spread and our cases, interleaved, with ratios")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from .runtime import keep_freed_memory

    keep_freed_memory()
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except CliError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"auv-formation: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:  # a size no check foresaw: still one line, not a traceback
        print("auv-formation: error: out of memory; allowed: smaller sizes (see "
              "docs/bad-inputs.md for the bounds)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
