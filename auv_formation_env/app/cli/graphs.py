"""``topology`` and ``margin``: communication graphs and their delay margins.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ...validation import InputError
from .common import CliError, check_output_file


def _load_adjacency(path: str):
    import numpy as np

    from ...comms import Topology

    try:
        a = np.loadtxt(path, delimiter="," if path.endswith(".csv") else None, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"adjacency file {path!r}: {exc}") from None
    return Topology(a, directed=not np.array_equal(a, a.T), leader=0, name=Path(path).stem)


#: Most nodes ``topology`` builds: it lists every link and computes every Laplacian eigenvalue
#: (O(n^2) memory, O(n^3) time). Measured: a complete graph of 2000 nodes takes 19 s, 1.3 GB and
#: prints 72 MB of JSON.
TOPOLOGY_MAX_NODES = 2000


def cmd_topology(args: argparse.Namespace) -> int:
    import numpy as np

    from ...comms.generators import MAX_NODES, circle_layout, dense_gib, from_kind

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
        check_output_file("--plot", Path(args.plot), args.overwrite)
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
    summary = topo.summary()
    if args.plot:
        from ...visual.graph import draw_topology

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

def cmd_margin(args: argparse.Namespace) -> int:
    import dataclasses

    import numpy as np

    from ...analysis import margins
    from ...analysis.loop import closed_loop
    from ...analysis.margin_sweep import sweep_points
    from ...analysis.margins import MAX_NODES, check_size, stderr_progress
    from ...comms.generators import from_kind

    nodes = 1 + args.clusters * args.cluster_size if args.topology == "hybrid" else args.n
    if not args.adjacency and args.topology != "paper" and nodes > MAX_NODES + 1:
        flag = "--clusters * --cluster-size + 1" if args.topology == "hybrid" else "--n"
        raise CliError(f"auv-formation margin: error: {flag}: got {nodes} nodes; allowed: at "
                       f"most {MAX_NODES + 1} (the leader and "
                       f"{MAX_NODES} running nodes: an O(n^3) "
                       "eigen-decomposition and dense (n, n) matrices)")
    if args.adjacency:
        topo = _load_adjacency(args.adjacency)
    else:
        topo, _ = from_kind(args.topology, n=args.n, rng=np.random.default_rng(args.seed),
                            k=args.k, p=args.p, comm_range=args.range, area=args.area,
                            clusters=args.clusters, cluster_size=args.cluster_size,
                            member_links=args.member_links)
    loop = closed_loop(topo.adjacency, args.leader)  # a graph cut off: one line, exit 2
    check_size(loop.n, args.form, loop.regular, not args.no_simulate)  # before any notice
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
    if report.theorem1_bound is None:
        print("Theorem 1 bound: none (complex eigenvalues; the theorem assumes real ones)")
    else:
        print("Theorem 1 bound (min over nonzero real eigenvalues): "
              f"{report.theorem1_bound:.5f} s")
    print(f"exact delay margin: {report.exact_margin:.5f} s")
    if report.simulated_margin is not None:
        print(f"simulated margin (bisection, double integrator): {report.simulated_margin:.5f} s")
    return 0


# --- simulate -------------------------------------------------------------------------------
