"""Ship a recipe's policy: of several training runs (one per training seed), the one whose best
checkpoint scored lowest on the validation seeds is copied into ``auv_formation_env/shipped/NAME/``
(``model.zip``, ``model.pkl``) with a portable ``meta.json``: each run's command as run from the
repository root, the git commit, seeds, wall time, agent-steps, the validation scores of every seed
(the spread of the recipe) and how the shipped one was chosen. No path of this machine is written.

    python train/ship.py runs/scratch_seed*/paper-homogeneous__ppo__seed* --name ppo-scratch \\
        --imitation false --note "RL from random weights"
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def portable(command: str) -> str:
    """The command with ``--out`` pointing at ``runs`` (the folder is the user's choice)."""
    words = command.split()
    for k, word in enumerate(words[:-1]):
        if word == "--out":
            words[k + 1] = "runs"
    return " ".join(words)


def run_record(run: Path) -> dict:
    args = json.loads((run / "args.json").read_text())
    provenance = json.loads((run / "run.json").read_text())
    best = json.loads((run / "best.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    validation = best["validation"]
    return {
        "command": portable(provenance["command"]),
        "git_commit": provenance["git_commit"],
        "seed": args["seed"],
        "agent_steps": summary["steps"],
        "wall_time_s": round(summary["wall_time_s"], 1),
        "agent_steps_per_s": round(summary["agent_steps_per_s"], 1),
        "best_checkpoint_steps": best["steps"],
        "validation_score_m": round(validation.get("heldout_mean",
                                                   validation["formation_error_rms"]), 4),
        "final_validation_score_m": round(summary.get("heldout_mean",
                                                      summary["formation_error_rms"]), 4),
        "versions": {k: provenance[k] for k in ("python", "torch", "stable_baselines3")},
        "args": args,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--name", required=True)
    parser.add_argument("--imitation", default="false",
                        help="'false', or a description of the imitation in its history")
    parser.add_argument("--note", default="")
    parser.add_argument("--commit", default="",
                        help="the commit holding the runs' code, where run.json's is dirty")
    parser.add_argument("--init-note", default="",
                        help="where the --init-from weights of the commands come from")
    args = parser.parse_args()
    records = [run_record(r) for r in args.runs]
    scores = np.array([r["validation_score_m"] for r in records])
    chosen = int(np.argmin(scores))
    run = args.runs[chosen]
    folder = ROOT / "auv_formation_env" / "shipped" / args.name
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run / "best.zip", folder / "model.zip")
    if (run / "best.pkl").exists():
        shutil.copyfile(run / "best.pkl", folder / "model.pkl")
    first = records[0]["args"]
    meta = {
        "name": args.name,
        "note": args.note,
        "command": [r["command"] for r in records],
        "git_commit": [args.commit] if args.commit else sorted({r["git_commit"]
                                                                 for r in records}),
        "imitation": False if args.imitation == "false" else args.imitation,
        **({"init_from": args.init_note} if args.init_note else {}),
        "reward_version": first["reward_version"],
        "training_seeds": {
            "runs": [r["seed"] for r in records],
            "worlds": "world w of training part j starts from seed + w + 10000 j, then the "
                      "64-bit episode seeds of its stream",
            "validation": (f"10000-{10000 + first['eval_seeds'] - 1} (training scenario) and "
                           f"50000-{50000 + first['eval_seeds'] - 1} (validation curve); "
                           "acceptance seeds 1000-1019 and 3000-3019 are used by no run"),
        },
        "agent_steps": [r["agent_steps"] for r in records],
        "wall_time_s": [r["wall_time_s"] for r in records],
        "agent_steps_per_s": [r["agent_steps_per_s"] for r in records],
        "validation": {
            "curve": (f"{first['heldout_scenario']}, {first['heldout_duration']:g} s, graphs "
                      f"{first['heldout_graphs']}, tau {first['heldout_delays']} s, seeds "
                      f"50000-{50000 + first['eval_seeds'] - 1}: mean RMS formation error of "
                      "the last quarter (m)"),
            "best_per_seed_m": [r["validation_score_m"] for r in records],
            "final_per_seed_m": [r["final_validation_score_m"] for r in records],
            "best_mean_m": round(float(scores.mean()), 4),
            "best_spread_m": [round(float(scores.min()), 4), round(float(scores.max()), 4)],
        },
        "selection": (f"seed {records[chosen]['seed']}'s best.zip (its checkpoint at "
                      f"{records[chosen]['best_checkpoint_steps']} agent-steps): the lowest "
                      "validation score of the seeds' best checkpoints"),
        "versions": records[chosen]["versions"],
    }
    text = json.dumps(meta, indent=2) + "\n"
    for needle in (str(ROOT), str(Path.home()), "/tmp/"):
        if needle in text:
            raise SystemExit(f"meta.json would name a path of this machine ({needle}); fix the "
                             "run's command")
    (folder / "meta.json").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
