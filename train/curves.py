"""Learning curves of a recipe over its training seeds: the validation curve's mean
(``heldout_mean`` of each run's ``eval.csv``) against agent-steps, as the mean over seeds with its
min-max spread, written as a CSV and a PNG (the training page's figures).

    python train/curves.py runs/scratch_seed{0,1,2}/paper-homogeneous__ppo__seed* \\
        --label ppo-scratch --out docs/reference/curves/ppo-scratch
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

import numpy as np


def read_curve(run: Path, column: str) -> dict[int, float]:
    with (run / "eval.csv").open() as handle:
        return {int(float(r["steps"])): float(r[column]) for r in csv.DictReader(handle)
                if r.get(column)}


def recipe_curve(runs: list[Path], column: str = "heldout_mean") -> list[dict]:
    """One row per evaluation point that every run has (matched by rounding the step count to
    the evaluation interval's grid): mean, min and max over the runs."""
    curves = [read_curve(r, column) for r in runs]
    grid = [sorted(c) for c in curves]
    points = min(len(g) for g in grid)
    rows = []
    for k in range(points):
        values = np.array([curves[i][grid[i][k]] for i in range(len(runs))])
        rows.append({"agent_steps": int(np.mean([g[k] for g in grid])), "seeds": len(runs),
                     "mean": float(values.mean()), "min": float(values.min()),
                     "max": float(values.max()),
                     "per_seed": " ".join(f"{v:.4g}" for v in values)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--label", required=True)
    parser.add_argument("--column", default="heldout_mean")
    parser.add_argument("--out", type=Path, required=True, help="path without suffix")
    args = parser.parse_args()
    rows = recipe_curve(args.runs, args.column)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: f"{v:.4g}" if isinstance(v, float) else v for k, v in r.items()}
                     for r in rows)
    from auv_formation_env.util.atomic import atomic_write_bytes, atomic_write_text

    atomic_write_text(args.out.with_suffix(".csv"), buffer.getvalue())
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["agent_steps"] for r in rows]) / 1e6
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.fill_between(steps, [r["min"] for r in rows], [r["max"] for r in rows], alpha=0.3,
                    label=f"min-max over {rows[0]['seeds']} seeds")
    ax.plot(steps, [r["mean"] for r in rows], lw=2, label="mean")
    ax.set_yscale("log")
    ax.set_xlabel("agent-steps (millions)")
    ax.set_ylabel("validation formation error (m)")
    ax.set_title(f"{args.label}: {args.column} on validation seeds")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(args.out.with_suffix(".png"), png.getvalue())
    for r in rows:
        print(r)


if __name__ == "__main__":
    main()
