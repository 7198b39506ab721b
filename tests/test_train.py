"""train/ppo.py runs as a script, writes its run folder, and resumes from its checkpoints."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

SCRIPT = Path(__file__).resolve().parents[1] / "train" / "ppo.py"


def run(tmp_path, *extra):
    env = {**os.environ, "CI": "1"}
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--total-timesteps", "512", "--n-envs", "2",
         "--n-steps", "64", "--batch-size", "256", "--n-epochs", "1", "--eval-every", "256",
         "--checkpoint-every", "256", "--eval-seeds", "1", "--duration", "5",
         "--out", str(tmp_path), *extra],
        capture_output=True, text=True, env=env, timeout=600, check=True,
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_short_training_run_writes_its_folder_and_resumes(tmp_path):
    summary = run(tmp_path)
    folder = tmp_path / "paper-random-delay__ppo__seed0"
    for name in ("args.json", "model.zip", "model.pkl", "eval.csv", "summary.json"):
        assert (folder / name).exists(), name
    assert sorted(p.name for p in (folder / "checkpoints").glob("*.zip")) == [
        "step_000000000256.zip", "step_000000000512.zip"]
    assert any((folder / "tb").rglob("events.out.tfevents.*"))
    assert summary["steps"] == 512 and summary["formation_error_rms"] >= 0
    resumed = run(tmp_path, "--resume", "--total-timesteps", "1024")
    assert resumed["steps"] == 1024  # continued from 512: one more rollout of 64 x 8 steps


def test_help_lists_every_argument():
    out = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True,
                         text=True, check=True).stdout
    for flag in ("--scenario", "--curriculum", "--resume", "--torch-threads", "--eval-seeds"):
        assert flag in out
