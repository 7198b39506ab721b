"""``evaluate`` and ``bench``: sweeps on identical seeds, and the throughput benchmarks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ...validation import InputError


def cmd_evaluate(args: argparse.Namespace) -> int:
    from ..evaluation import Sweep, evaluate

    if not args.out.strip():  # Path("") is the current folder: written into unasked
        raise InputError(f"--out: got {args.out!r}; allowed: a folder path ('.' for the "
                         "current folder)")
    out = Path(args.out)
    if args.simulator:  # through the environment, so worker processes use it too
        os.environ["AUV_FORMATION_BACKEND"] = args.simulator
    try:
        defaults = Sweep()
        if args.seeds is not None and args.seeds < 1:
            raise InputError(f"seeds: got {args.seeds}; allowed: --seeds N with N >= 1 "
                             "(seeds 0..N-1), or --seed-list")
        if args.seed_list is not None:
            seeds = tuple(args.seed_list)
        else:
            seeds = range(args.seeds) if args.seeds is not None else defaults.seeds
        sweep = Sweep(
            policies=tuple(args.policies or defaults.policies),
            scenarios=tuple(args.scenarios or defaults.scenarios),
            delays=tuple(args.delays if args.delays is not None else defaults.delays),
            topologies=tuple(args.topologies or defaults.topologies),
            seeds=seeds, duration=args.duration,
            overrides={"action_level": args.action_level} if args.action_level else {},
        )
        path = evaluate(sweep, out, workers=args.workers, resume=args.resume,
                        progress=not args.no_progress, executor=args.backend)
    except KeyboardInterrupt:
        print(f"auv-formation evaluate: interrupted; finished episodes are kept in {out}, and "
              "the same command with --resume continues", file=sys.stderr)
        return 130
    from ..evaluation.report import terminal_summary
    from ..evaluation.store import read_rows

    print(terminal_summary(read_rows(path)))
    print(f"wrote {path}, {out / 'report.md'} (every cell, with intervals) and "
          f"{out / 'robustness.png'}")
    return 0


# --- bench ----------------------------------------------------------------------------------

def cmd_bench(args: argparse.Namespace) -> int:
    import os
    import platform

    if args.torchrl:
        from ..benchmarks.torchrl_bench import print_torchrl, run_torchrl

        try:
            import auv_formation_env.torchrl  # noqa: F401
        except ImportError as error:
            raise InputError(f"--torchrl: {error}") from None
        result = run_torchrl(quick=args.quick)
        if args.json:
            print(json.dumps(result))
        else:
            print_torchrl(result)
        return 0
    if args.peers:
        from ..benchmarks.peers import print_peers, run_peers

        result = run_peers(quick=args.quick)
        if args.json:
            print(json.dumps(result))
        else:
            print_peers(result)
        return 0
    from ..benchmarks.env import run_all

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
