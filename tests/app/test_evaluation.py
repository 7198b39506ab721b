"""The evaluation harness: identical seeds, bit-for-bit CSVs, resume after a kill, bad input."""

import os
import signal
import subprocess
import sys
import time

import pytest

from auv_formation_env.app.cli import main

SMALL = ["--scenarios", "paper-homogeneous", "--policies", "paper-consensus", "predictor", "zero",
         "--delays", "0", "0.5",
         "--topologies", "paper", "--seeds", "3", "--duration", "4", "--no-progress"]


#: The tests that compare a run of SMALL with its default run share that run (one worker).
SHARES_SMALL = pytest.mark.xdist_group("small_sweep")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """SMALL run once as given (the default workers): the folder, which the tests only read."""
    out = tmp_path_factory.mktemp("small") / "sweep"
    assert main(["evaluate", *SMALL, "--out", str(out)]) == 0
    return out


@SHARES_SMALL
def test_same_seeds_give_the_same_csv_and_a_report(small, tmp_path, capsys):
    assert main(["evaluate", *SMALL, "--out", str(tmp_path / "b"), "--workers", "1"]) == 0
    a = (small / "episodes.csv").read_bytes()
    assert a == (tmp_path / "b" / "episodes.csv").read_bytes()
    assert len(a.decode().splitlines()) == 1 + 3 * 2 * 3
    report = (small / "report.md").read_text()
    assert "predictor" in report and "Exact delay margins" in report
    assert (small / "robustness.png").stat().st_size > 0
    # the terminal gets the summary: one line per graph and delay band, its best policy
    out = capsys.readouterr().out.splitlines()
    table = out[out.index(next(line for line in out if line.startswith("scenario"))) + 1:-1]
    assert len(out) <= 30 and len(table) == 2  # paper graph: no delay, beyond its margin
    assert all(line.split()[0] == "paper-homogeneous" and "predictor" in line for line in table)
    assert out[-1].startswith("wrote ")


@SHARES_SMALL
def test_a_killed_sweep_resumes_to_the_same_rows(small, tmp_path, capsys):
    reference = small
    target = tmp_path / "killed"
    args = [sys.executable, "-m", "auv_formation_env.app.cli", "evaluate", *SMALL, "--workers", "1",
            "--out", str(target)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    working = target / "episodes.partial.csv"  # rows are appended here while the sweep runs
    deadline = time.time() + 120
    while time.time() < deadline:
        if working.exists() and len(working.read_text().splitlines()) >= 4:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(working.read_text().splitlines())
    assert 4 <= partial < 1 + 18  # killed midway, with whole rows only
    assert not (target / "episodes.csv").exists()  # written once, at the end
    assert main(["evaluate", *SMALL, "--out", str(target), "--resume"]) == 0
    assert (target / "episodes.csv").read_bytes() == (reference / "episodes.csv").read_bytes()
    assert not working.exists()


@pytest.mark.parametrize("extra, fragment", [
    (["--policies", "mpc"], "allowed: paper-consensus"),
    (["--policies", "ppo:/nonexistent/model.zip"], "no model at"),
    (["--delays"], "expected at least one argument"),
    (["--delays", "-0.1"], "delays: got [-0.1]"),
])
def test_bad_input_one_line_nonzero(tmp_path, capsys, extra, fragment):
    args = [a for a in SMALL if a != "--no-progress"]
    assert main(["evaluate", *args, *extra, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_existing_results_are_never_overwritten(tmp_path, capsys):
    out = tmp_path / "done"
    assert main(["evaluate", *SMALL, "--out", str(out)]) == 0
    before = (out / "episodes.csv").read_bytes()
    assert main(["evaluate", *SMALL, "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert (out / "episodes.csv").read_bytes() == before


def test_non_writable_output_folder(tmp_path, capsys):
    if os.geteuid() == 0:
        # root writes anywhere; use a path under a file instead, which no one can create
        blocker = tmp_path / "file"
        blocker.write_text("x")
        out = blocker / "sub"
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        out = locked / "sub"
    assert main(["evaluate", *SMALL, "--out", str(out)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.slow
@SHARES_SMALL
def test_ray_backend_gives_the_same_csv_as_processes(small, tmp_path, capsys):
    pytest.importorskip("ray")
    assert main(["evaluate", *SMALL, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    assert (tmp_path / "ray" / "episodes.csv").read_bytes() == \
        (small / "episodes.csv").read_bytes()


def test_random_delay_setting_keeps_the_scenarios_own_models(tmp_path, capsys):
    out = tmp_path / "random"
    assert main(["evaluate", "--policies", "paper-consensus", "predictor", "--scenarios",
                 "paper-random-delay", "--delays", "scenario", "0.5", "--topologies", "paper",
                 "--seeds", "2", "--duration", "4", "--no-progress", "--out", str(out)]) == 0
    text = (out / "episodes.csv").read_text()
    assert "|tau=scenario|" in text and "|tau=0.5|" in text
    assert "| scenario |" in (out / "report.md").read_text()


@pytest.mark.slow
def test_action_level_override_composes_the_baselines(tmp_path, capsys):
    import csv

    rows = {}
    for level in ("acceleration", "velocity"):
        out = tmp_path / level
        assert main(["evaluate", "--policies", "predictor", "--delays", "0.5", "--topologies",
                     "paper", "--seeds", "1", "--duration", "20", "--no-progress",
                     "--action-level", level, "--out", str(out)]) == 0
        with (out / "episodes.csv").open() as handle:
            rows[level] = next(csv.DictReader(handle))
    # The same law through the velocity level's heading loop: formed both times (< 1 m).
    assert float(rows["velocity"]["formation_error"]) < 1.0
    assert float(rows["acceleration"]["formation_error"]) < 1.0


@pytest.mark.slow
def test_batched_cells_give_the_csv_bytes_of_one_episode_at_a_time(tmp_path, monkeypatch):
    """A policy's cells run as the worlds of one batch; the CSV equals, byte for byte, the one
    written running every episode alone, for a stateful law, a random policy and a trained model,
    under drawn conditions, with episodes that end early among them."""
    pytest.importorskip("stable_baselines3", reason="ppo-paper needs the train extra")
    from auv_formation_env.app import evaluation
    from auv_formation_env.app.evaluation import Sweep, evaluate, runner

    sweep = Sweep(policies=("paper-heterogeneous", "random", "ppo-paper"),
                  scenarios=("paper-random-delay",), delays=(0.2, "scenario"),
                  topologies=("paper", "random"), seeds=(0, 1, 2), duration=1.0,
                  overrides={"region_radius": 11.5})
    evaluate(sweep, tmp_path / "batched", workers=1, progress=False)
    monkeypatch.setattr(runner, "run_unit", lambda jobs, duration, overrides: [
        evaluation.run_job(job, duration, overrides) for job in jobs])
    evaluate(sweep, tmp_path / "alone", workers=1, progress=False)
    batched = (tmp_path / "batched" / "episodes.csv").read_bytes()
    assert batched == (tmp_path / "alone" / "episodes.csv").read_bytes()
    text = batched.decode()
    assert "left_region" in text and "horizon" in text  # early ends are among them
    report = (tmp_path / "batched" / "report.md").read_text()
    assert "ended early (collision, left region)" in report
    assert (tmp_path / "batched" / "drawn_delays.png").exists()
