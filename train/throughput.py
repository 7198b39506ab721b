"""Training throughput of two PPO recipes side by side: each run of ``train/ppo.py`` trains for
``--steps`` agent-steps with no evaluation, the recipes alternating in fresh processes
(A, B, A, B, ...), and the agent-steps/s of each run (``summary.json``, evaluation excluded) is
printed with the ratio of the medians. A benchmark, not a test: on a shared machine, compare the
ratio of one invocation.

    python train/throughput.py --steps 200000 --repeats 2 \\
        --a "--n-epochs 5 --hidden 64" --b "--n-epochs 5 --hidden 32 --activation relu"
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent / "ppo.py"
COMMON = ["--scenario", "paper-homogeneous", "--randomise", "--graphs",
          "paper,ring,star,random", "--tau-max", "0.6", "--loss-max", "0", "--no-heldout-curve",
          "--eval-every", "1000000000", "--checkpoint-every", "1000000000", "--eval-seeds", "1",
          "--no-progress"]


def rate(extra: list[str], steps: int, out: Path) -> float:
    subprocess.run([sys.executable, str(SCRIPT), *COMMON, "--total-timesteps", str(steps),
                    "--out", str(out), *extra], check=True, capture_output=True,
                   env={**os.environ, "CI": "1", "OMP_NUM_THREADS": "1"})
    summary = next(out.glob("*/summary.json"))
    return json.loads(summary.read_text())["agent_steps_per_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--a", default="", help="recipe A's extra arguments")
    parser.add_argument("--b", default="", help="recipe B's extra arguments")
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    rates: dict[str, list[float]] = {"A": [], "B": []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            for name, extra in (("A", args.a), ("B", args.b)):
                value = rate(shlex.split(extra), args.steps, Path(tmp) / f"{name}{k}")
                rates[name].append(value)
                print(f"{name} run {k}: {value:,.0f} agent-steps/s", flush=True)
    a, b = statistics.median(rates["A"]), statistics.median(rates["B"])
    print(f"A {args.a!r}: median {a:,.0f}; B {args.b!r}: median {b:,.0f}; B / A = {b / a:.2f}")


if __name__ == "__main__":
    main()
