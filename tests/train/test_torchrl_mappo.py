"""train/torchrl_mappo.py runs as a script (two CI-sized iterations of MAPPO and of IPPO) and
writes its run folder (optional: skips without the torchrl extra)."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torchrl", reason="the torchrl extra is not installed")

SCRIPT = Path(__file__).resolve().parents[2] / "train" / "torchrl_mappo.py"


@pytest.mark.parametrize("algorithm", ["mappo", "ippo"])
def test_a_short_run_writes_its_folder(tmp_path, algorithm):
    root = str(SCRIPT.parents[1])  # this checkout's package, not an installed one
    env = {**os.environ, "CI": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    result = subprocess.run(
        [sys.executable, str(SCRIPT), "--algorithm", algorithm, "--total-frames", "320",
         "--num-envs", "4", "--frames-per-batch", "160", "--minibatch-size", "80",
         "--epochs", "1", "--duration", "2", "--hidden", "16", "--out", str(tmp_path)],
        capture_output=True, text=True, env=env, timeout=600, check=True)
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    folder = tmp_path / f"paper-homogeneous__{algorithm}__seed0"
    assert summary["run"] == folder.name and summary["frames"] == 320
    assert summary["iterations"] == 2
    for name in ("args.json", "policy.pt", "curve.csv"):
        assert (folder / name).exists(), name
    assert any((folder / "tb").rglob("events.out.tfevents.*"))
    with open(folder / "curve.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["frames"]) for r in rows] == [160, 320]
    assert all(float(r["formation_error"]) > 0 for r in rows)
    # 40-step episodes in 40-step batches of 4 worlds: each batch ends 4 episodes
    assert all(r["episode_reward"] != "nan" for r in rows)


def test_bad_arguments_are_one_line_errors(tmp_path):
    result = subprocess.run([sys.executable, str(SCRIPT), "--algorithm", "qmix"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    assert "--algorithm: got 'qmix'; allowed: mappo, ippo" in result.stderr
