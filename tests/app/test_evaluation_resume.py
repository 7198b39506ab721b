"""The evaluation harness, issue #13: resume that loses nothing and mixes nothing (cut rows, the
manifest), rows appended in O(1), bad input refused before any work, Ctrl-C, the statistics of the
report, its summary table and the layout of robustness.png."""

import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auv_formation_env.app import evaluation
from auv_formation_env.app.cli import main
from auv_formation_env.app.evaluation import (
    EPISODES,
    MANIFEST,
    WORKING,
    Sweep,
    cell_key,
    count_interval,
    evaluate,
    max_workers,
    mean_interval,
    proportion_interval,
    report,
    run_unit,
    runner,
    store,
)
from auv_formation_env.visual.sweep_plots import robustness_figure

TINY = ["--scenarios", "paper-homogeneous", "--policies", "paper-consensus", "zero",
        "--delays", "0",
        "--topologies", "paper",
        "--seeds", "3", "--duration", "2", "--no-progress", "--workers", "1"]
TINY_JOBS = 6
#: Sweeps here run the kinematic paper scenario only (the default suite adds paper-remus).
HOMOGENEOUS = ("paper-homogeneous",)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reference") / "sweep"
    assert main(["evaluate", *TINY, "--out", str(out)]) == 0
    return out


def _with(args: list[str], flag: str, *values: str) -> list[str]:
    """``args`` with ``flag`` given ``values`` (replacing its values there, if any)."""
    args = list(args)
    if flag in args:
        position = args.index(flag)
        end = position + 1
        while end < len(args) and not args[end].startswith("--"):
            end += 1
        del args[position:end]
    return [*args, flag, *values]


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else {}


def _count_episodes(monkeypatch) -> list[str]:
    """Record the jobs the harness runs (in-process, --workers 1)."""
    ran: list[str] = []
    real = runner.run_unit

    def counting(jobs, duration, overrides):
        ran.extend(job["job"] for job in jobs)
        return real(jobs, duration, overrides)

    monkeypatch.setattr(runner, "run_unit", counting)
    return ran


def _cut_at(data: bytes, where: str) -> int:
    starts = [0, *(k + 1 for k, b in enumerate(data) if b == ord("\n"))]
    if where == "mid last row":
        return len(data) - 12
    if where == "mid a middle row":
        return starts[3] + 25
    if where == "just after a comma":  # the row so far parses, but it is not whole
        return [k for k in range(starts[4], len(data)) if data[k] == ord(",")][8] + 1
    if where == "only the final newline":
        return len(data) - 1
    if where == "inside the header":
        return 7
    raise AssertionError(where)


@pytest.mark.parametrize("where", ["mid last row", "mid a middle row", "just after a comma",
                                   "only the final newline", "inside the header"])
def test_a_cut_csv_resumes_to_the_bytes_of_an_uninterrupted_run(tmp_path, capsys, monkeypatch,
                                                               reference, where):
    target = tmp_path / "cut"
    shutil.copytree(reference, target)
    data = (reference / EPISODES).read_bytes()
    cut = _cut_at(data, where)
    (target / EPISODES).write_bytes(data[:cut])
    whole_rows = max(data[:cut].count(b"\n") - 1, 0)
    ran = _count_episodes(monkeypatch)
    assert main(["evaluate", *TINY, "--out", str(target), "--resume"]) == 0
    assert (target / EPISODES).read_bytes() == data
    assert len(ran) == TINY_JOBS - whole_rows  # the cut row ran again, the whole ones did not
    assert not (target / WORKING).exists()
    assert (target / "report.md").read_bytes() == (reference / "report.md").read_bytes()


def test_a_cut_working_file_of_a_killed_run_resumes_to_the_same_bytes(tmp_path, capsys,
                                                                     reference):
    """What a killed run leaves: rows in arrival order, the last one cut, no episodes.csv."""
    target = tmp_path / "killed"
    shutil.copytree(reference, target)
    header, *rows = (reference / EPISODES).read_text().splitlines(keepends=True)
    random.Random(0).shuffle(rows)
    text = header + "".join(rows)
    (target / WORKING).write_text(text[:len(text) - 30])
    (target / EPISODES).unlink()
    assert main(["evaluate", *TINY, "--out", str(target), "--resume"]) == 0
    assert (target / EPISODES).read_bytes() == (reference / EPISODES).read_bytes()
    assert not (target / WORKING).exists()


def test_a_malformed_last_row_is_run_again(tmp_path, capsys, monkeypatch, reference):
    target = tmp_path / "bad-last"
    shutil.copytree(reference, target)
    lines = (reference / EPISODES).read_text().splitlines(keepends=True)
    lines[-1] = lines[-1].replace(",0,", ",7,", 1)  # success 7: whole, but not a row of ours
    assert ",7," in lines[-1]
    (target / EPISODES).write_text("".join(lines))
    ran = _count_episodes(monkeypatch)
    assert main(["evaluate", *TINY, "--out", str(target), "--resume"]) == 0
    assert len(ran) == 1
    assert (target / EPISODES).read_bytes() == (reference / EPISODES).read_bytes()


@pytest.mark.parametrize("damage, problem", [
    (lambda line: line.replace(line.split(",")[6], "abc", 1), "not a number"),
    (lambda line: line.rsplit(",", 2)[0] + "\n",
     f"expected {len(evaluation.COLUMNS)} fields, got {len(evaluation.COLUMNS) - 2}"),
    (lambda line: re.sub(r"seed=\d+", "seed=9", line), "is not in this sweep"),
])
def test_a_malformed_row_before_the_last_is_an_error_naming_file_and_line(
        tmp_path, capsys, reference, damage, problem):
    target = tmp_path / "bad-middle"
    shutil.copytree(reference, target)
    lines = (reference / EPISODES).read_text().splitlines(keepends=True)
    lines[2] = damage(lines[2])
    (target / EPISODES).write_text("".join(lines))
    before = _files(target)
    assert main(["evaluate", *TINY, "--out", str(target), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{target / EPISODES}, line 3: malformed row" in err and problem in err
    assert err.count("\n") == 1
    assert _files(target) == before


def test_the_manifest_records_the_sweep(reference):
    import auv_formation_env

    manifest = json.loads((reference / MANIFEST).read_text())
    assert manifest["version"] == auv_formation_env.__version__
    assert manifest["sweep"] == {"policies": ["paper-consensus", "zero"],
                                 "scenarios": ["paper-homogeneous"], "delays": [0.0],
                                 "topologies": ["paper"], "seeds": [0, 1, 2], "duration": 2.0,
                                 "overrides": {}, "simulator": "numpy"}
    assert manifest["columns"] == list(evaluation.COLUMNS)
    assert manifest["scenarios"]["paper-homogeneous"]["dt"] > 0
    assert manifest["models"] == {}


def test_the_manifest_records_overrides_and_model_digests(tmp_path, capsys):
    import hashlib

    from auv_formation_env.app.policies import SHIPPED

    pytest.importorskip("stable_baselines3", reason="ppo-paper needs the train extra")

    out = tmp_path / "velocity"
    assert main(["evaluate", "--policies", "ppo-paper", "--delays", "0", "--topologies", "paper",
                 "--seeds", "1", "--duration", "1", "--no-progress", "--workers", "1",
                 "--action-level", "velocity", "--out", str(out)]) == 0
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["sweep"]["overrides"] == {"action_level": "velocity"}
    assert manifest["scenarios"]["paper-homogeneous"]["action_level"] == "velocity"
    digest = hashlib.sha256(SHIPPED["ppo-paper"].read_bytes()).hexdigest()
    assert manifest["models"]["ppo-paper"]["model.zip"] == digest


@pytest.mark.parametrize("change, named", [
    (["--duration", "3"], "duration (recorded 2.0, given 3.0)"),
    (["--seeds", "4"], "seeds (recorded [0, 1, 2], given [0, 1, 2, 3])"),
    (["--policies", "zero", "paper-consensus"], "policies"),
    (["--action-level", "velocity"], "overrides (recorded {}, given {\"action_level\""),
])
def test_resume_with_other_settings_is_refused_naming_them(tmp_path, capsys, reference, change,
                                                          named):
    target = tmp_path / "other"
    shutil.copytree(reference, target)
    before = _files(target)
    args = _with(TINY, change[0], *change[1:])
    assert main(["evaluate", *args, "--out", str(target), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "--resume: the sweep in" in err and named in err and err.count("\n") == 1
    assert _files(target) == before


def test_resume_ignores_workers_and_backend_which_do_not_change_rows(tmp_path, capsys,
                                                                      reference):
    target = tmp_path / "same"
    shutil.copytree(reference, target)
    args = [a for a in TINY if a not in ("--workers", "1")]
    assert main(["evaluate", *args, "--workers", "2", "--out", str(target), "--resume"]) == 0
    assert (target / EPISODES).read_bytes() == (reference / EPISODES).read_bytes()


def test_resume_without_a_manifest_is_refused(tmp_path, capsys, reference):
    target = tmp_path / "old"
    shutil.copytree(reference, target)
    (target / MANIFEST).unlink()
    before = _files(target)
    assert main(["evaluate", *TINY, "--out", str(target), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "manifest.json: missing" in err and err.count("\n") == 1
    assert _files(target) == before


def test_the_csv_is_written_once_and_rows_are_appended(tmp_path, monkeypatch):
    written: list[str] = []
    real = runner.atomic_write_text

    def recording(path, text):
        written.append(Path(path).name)
        real(path, text)

    for module in (runner, store, report):
        monkeypatch.setattr(module, "atomic_write_text", recording)
    sweep = Sweep(scenarios=HOMOGENEOUS,
                  policies=("zero", "random"), delays=(0.0, 0.5), topologies=("paper",),
                  seeds=(0, 1, 2), duration=1.0)
    evaluate(sweep, tmp_path / "o1", workers=1, progress=False)
    # 12 episodes: the working file is started once (its header), the CSV written once.
    assert written.count(EPISODES) == 1 and written.count(WORKING) == 1


def test_the_unit_of_work_is_one_policy_and_scenario(tmp_path, monkeypatch):
    calls: list[list[dict]] = []
    real = runner.run_unit

    def recording(jobs, duration, overrides):
        calls.append(jobs)
        return real(jobs, duration, overrides)

    monkeypatch.setattr(runner, "run_unit", recording)
    sweep = Sweep(scenarios=HOMOGENEOUS,
                  policies=("zero", "random"), delays=(0.0, 0.5), topologies=("paper", "ring"),
                  seeds=(3, 1, 2), duration=1.0)
    evaluate(sweep, tmp_path / "cells", workers=1, progress=False)
    assert len(calls) == 2  # one batch per policy: 2 delays x 2 graphs x 3 seeds worlds each
    for jobs in calls:
        assert len({(job["policy"], job["scenario"]) for job in jobs}) == 1
        assert len({cell_key(job) for job in jobs}) == 4 and len(jobs) == 12
        assert [job["seed"] for job in jobs][:3] == [3, 1, 2]
    assert sorted(j["job"] for jobs in calls for j in jobs) == sorted(j["job"]
                                                                       for j in sweep.jobs())
    with pytest.raises(ValueError, match="allowed: the jobs of one"):
        run_unit(sweep.jobs()[:3], 1.0, {})  # seeds x policies: two policies


def test_fewer_cells_than_workers_are_cut_into_parts_of_one_cell():
    sweep = Sweep(scenarios=HOMOGENEOUS,
                  policies=("zero",), delays=(0.0,), topologies=("paper",), seeds=tuple(range(5)))
    todo = evaluation.units(sweep.jobs())
    assert evaluation.work_units(todo, 1) == todo
    units = evaluation.work_units(todo, 2)
    assert [[job["seed"] for job in unit] for unit in units] == [[0, 1], [2, 3, 4]]
    two = Sweep(scenarios=HOMOGENEOUS,
                policies=("zero", "random"), delays=(0.0,), topologies=("paper",),
                seeds=tuple(range(5)))
    units = evaluation.work_units(evaluation.units(two.jobs()), 8)
    assert len(units) == 2 * 4 and all(len({cell_key(j) for j in u}) == 1 for u in units)
    assert sorted(j["job"] for u in units for j in u) == sorted(j["job"] for j in two.jobs())


# --- bad input: one line, exit status 2, nothing written ------------------------------------

@pytest.mark.parametrize("extra, fragment", [
    (["--seed-list", "-1", "2"], "seeds: got [-1]; allowed: integers in 0..2**63 - 1"),
    (["--seed-list", "1", "2", "1"], "seeds: got 1 more than once"),
    (["--policies", "zero", "zero"], "policies: got zero more than once"),
    (["--delays", "0.1234567", "0.1234568"], "delays: got 0.1234568 more than once"),
    (["--topologies", "ring", "ring"], "topologies: got ring more than once"),
    (["--seeds", "3", "--seed-list", "1", "2"], "not allowed with argument"),
    (["--seeds", "0"], "seeds: got 0; allowed: --seeds N with N >= 1"),
    (["--workers", "0"], "workers: got 0; allowed: 1 to"),
    (["--workers", str(max_workers() + 1)], f"allowed: 1 to {max_workers()}"),
    (["--workers", "10000"], f"allowed: 1 to {max_workers()}"),
])
def test_bad_input_before_any_work(tmp_path, capsys, monkeypatch, extra, fragment):
    ran = _count_episodes(monkeypatch)
    args = [a for a in TINY if a not in ("--workers", "1")]
    if "--seed-list" in extra or extra[0] == "--seeds":
        args = [a for a in args if a not in ("--seeds", "3")]
    for flag in ("--policies", "--delays", "--topologies"):
        if flag in extra:
            args = _with(args, flag)[:-1]  # the flag and its values removed
    assert main(["evaluate", *args, *extra, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert fragment in err, err
    assert err.count("\n") == 1
    assert not (tmp_path / "x").exists() and ran == []


def test_help_states_the_worker_cap(capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"1 to {max_workers()} (4 per core here)" in text


def test_a_ppo_model_trained_on_another_k_is_refused_before_work(tmp_path, capsys, monkeypatch):
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    class Other(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (10,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (3,), np.float32)

    path = tmp_path / "other-k" / "model.zip"
    path.parent.mkdir()
    sb3.PPO("MlpPolicy", Other(), n_steps=8, batch_size=8, device="cpu").save(str(path))
    ran = _count_episodes(monkeypatch)
    args = _with(TINY, "--policies", "zero", f"ppo:{path}")
    assert main(["evaluate", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert f"ppo:{path} observes 10 values, but scenario paper-homogeneous on the paper graph " \
           "gives 107" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists() and ran == []


def test_the_shipped_model_is_refused_on_a_scenario_with_other_slots(tmp_path):
    sweep = Sweep(scenarios=HOMOGENEOUS,
                  policies=("ppo-paper",), delays=(0.0,), topologies=("ring",), seeds=(0,),
                  duration=1.0, overrides={"neighbour_slots": 2})
    with pytest.raises(ValueError, match="ppo-paper observes 107 values, but scenario "
                                         "paper-homogeneous on the ring graph gives 63"):
        evaluate(sweep, tmp_path / "x", workers=1, progress=False)
    assert not (tmp_path / "x").exists()


def test_a_ray_task_run_in_this_process_puts_the_ctrl_c_handler_back(monkeypatch):
    """Ray may run a task in the calling process: the worker set-up ignores Ctrl-C there, and the
    task puts the caller's handler back afterwards, whatever it was (else the user's Ctrl-C would
    be ignored from then on, and so would it be in every process started later)."""
    sweep = Sweep(scenarios=HOMOGENEOUS, policies=("zero",), delays=(0.0,),
                  topologies=("paper",), seeds=(0, 1), duration=1.0)
    (unit,) = runner.units(sweep.jobs())
    monkeypatch.setenv("OMP_NUM_THREADS", os.environ.get("OMP_NUM_THREADS", "1"))
    try:
        import torch

        threads = torch.get_num_threads()  # the worker set-up makes it 1: put back below
    except ImportError:
        torch = None

    def handler(signum, frame):
        raise AssertionError("not called")

    previous = signal.signal(signal.SIGINT, handler)
    try:
        rows = runner._unit_in_worker(unit, sweep.duration, sweep.overrides)
        assert signal.getsignal(signal.SIGINT) is handler
    finally:
        signal.signal(signal.SIGINT, previous)
        if torch is not None:
            torch.set_num_threads(threads)
    assert rows == run_unit(unit, sweep.duration, sweep.overrides)


@pytest.mark.slow
def test_ctrl_c_prints_one_line_and_resume_continues(tmp_path):
    # Six 6-DoF units of 300 steps (about a second each), polled every 5 ms, so the interrupt
    # lands while units still run: 3 s kinematic units took milliseconds, and on an idle
    # machine the whole sweep could end between two polls.
    sweep = ["--scenarios", "paper-remus", "--policies", "paper-consensus", "predictor", "zero",
             "random", "leader-follower", "paper-consensus:symmetric", "--delays", "0", "0.5",
             "--topologies", "paper", "--seeds", "2", "--duration", "30", "--no-progress"]
    reference = tmp_path / "reference"
    assert main(["evaluate", *sweep, "--workers", "1", "--out", str(reference)]) == 0
    target = tmp_path / "interrupted"
    args = [sys.executable, "-m", "auv_formation_env.app.cli", "evaluate", *sweep, "--workers", "2",
            "--out", str(target)]
    # SIGINT's default action in the child whatever the test process's (an ignored signal is
    # inherited across exec, and another test or library may have left it ignored here).
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    working = target / WORKING
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if working.exists() and len(working.read_text().splitlines()) >= 3:
            break
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal sends to the whole process group
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == 130, err
    assert err.count("\n") == 1 and "--resume continues" in err and "Traceback" not in err
    assert not (target / EPISODES).exists()
    assert main(["evaluate", *sweep, "--workers", "2", "--out", str(target), "--resume"]) == 0
    assert (target / EPISODES).read_bytes() == (reference / EPISODES).read_bytes()


# --- statistics -------------------------------------------------------------------------------

def test_success_interval_is_clopper_pearson():
    from scipy import stats

    # All 20 of 20: the lower bound p solves p**20 = 0.025 (the binomial tail has one term).
    assert proportion_interval(20, 20) == pytest.approx((0.025 ** (1 / 20), 1.0), abs=1e-12)
    assert proportion_interval(0, 20) == pytest.approx((0.0, 1 - 0.025 ** (1 / 20)), abs=1e-12)
    # Otherwise the beta quantiles that define it (Clopper & Pearson 1934).
    for k, n in ((1, 20), (7, 20), (17, 20), (3, 5)):
        low = stats.beta.ppf(0.025, k, n - k + 1)
        high = stats.beta.ppf(0.975, k + 1, n - k)
        assert proportion_interval(k, n) == pytest.approx((low, high), rel=1e-9)


def test_collision_interval_stays_above_zero_where_student_t_does_not():
    counts = np.array([0.0] * 19 + [50.0])
    mean, low, high = count_interval(counts)
    assert mean == 2.5 and 0.0 <= low <= mean <= high <= 50.0
    assert mean_interval(counts)[1] < 0  # what the report printed before
    assert count_interval(np.zeros(20)) == (0.0, 0.0, 0.0)
    assert count_interval(counts) == (mean, low, high)  # a fixed resampling seed


def _synthetic_rows(cells: dict[tuple[str, float], list[tuple[int, float]]],
                    topology: str = "paper") -> dict:
    """Rows as read back from a CSV; collision steps 1 in every third seed, else 0."""
    rows = {}
    for (policy, delay), episodes in cells.items():
        for seed, (success, error) in enumerate(episodes):
            job = f"{policy}|paper-homogeneous|{topology}|tau={delay:g}|seed={seed}"
            rows[job] = {"job": job, "policy": policy, "scenario": "paper-homogeneous",
                         "delay": repr(float(delay)), "topology": topology, "seed": str(seed),
                         "formation_error": repr(error), "final_formation_error": repr(error / 2),
                         "max_formation_error": repr(error), "settling_time": "1.0",
                         "success": str(success), "control_energy": "1.0",
                         "min_separation": "5.0", "collision_steps": str(int(seed % 3 == 0)),
                         "ended_by": "horizon", "end_time": "20.0", "steps": "400",
                         "delay_kind": "constant", "delay_bound": repr(float(delay)),
                         "loss_rate": "0.0", "graph": topology,
                         "margin": {"paper": "0.139", "ring": "0.12", "star": "0.32"}[topology]}
    return rows


def test_report_summary_names_the_best_policy_per_band(tmp_path):
    n = 20
    rows = _synthetic_rows({
        ("paper-consensus", 0.0): [(1, 0.3)] * n,
        ("predictor", 0.0): [(1, 0.4)] * n,
        ("paper-consensus", 0.1): [(0, 2.0)] * n,
        ("predictor", 0.1): [(1, 0.45)] * 19 + [(0, 2.0)],
        ("paper-consensus", 0.5): [(0, 9.0)] * n,
        ("predictor", 0.5): [(1, 0.5)] * 10 + [(0, 3.0)] * 10,
        ("paper-consensus", 1.0): [(0, 19.0)] * n,
        ("predictor", 1.0): [(0, 3.0)] * n,
    })
    sweep = Sweep(scenarios=HOMOGENEOUS,
                  policies=("paper-consensus", "predictor"), delays=(0.0, 0.1, 0.5, 1.0),
                  topologies=("paper",), seeds=tuple(range(n)))
    tmp_path.mkdir(exist_ok=True)
    text = evaluation.write_report(sweep, rows, tmp_path).read_text()
    summary = text[text.index("## Summary"):text.index("## Every cell")]
    lines = [line for line in summary.splitlines() if line.startswith("| paper |")]
    assert lines[0].startswith("| paper | no delay | 0 | paper-consensus | 20/20 [0.83, 1.00] | "
                               "0.30 ± 0.00 | predictor (20/20, 0.40 ± 0.00 m) |")
    assert lines[1].startswith("| paper | within the margin | 0.1 | predictor | 19/20 [0.75, "
                               "1.00] |")
    assert lines[2].startswith("| paper | beyond the margin | 0.5, 1 | predictor | 10/40 "
                               "[0.13, 0.41] |")
    assert len(lines) == 3
    assert text.index("## Summary") < text.index("| scenario | topology | delay (s) |")
    # The long table: an all-success cell shows its interval, not "1.00 ± 0.00".
    # (each row names its scenario: two scenarios' rows of one graph are told apart)
    # the final error is its own column (the synthetic rows' final is half the last quarter's)
    assert "| paper-homogeneous | paper | 0 | paper-consensus | 0.30 ± 0.00 | 0.15 ± 0.00 |" in text
    assert "| final (m) |" in text
    assert "| 0.30 ± 0.00 | 0.15 ± 0.00 | 1.00 [0.83, 1.00] |" in text
    success_column = [line.split(" | ")[6] for line in text.splitlines()
                      if line.startswith("| paper-homogeneous | paper |")]
    assert success_column and not any("±" in cell for cell in success_column)
    # Collision steps 1 in seeds 0, 3, ..., 18 (7 of 20): mean 0.35, interval within [0, 1].
    cell = re.search(r"\| paper-homogeneous \| paper \| 0 \| paper-consensus \|.*"
                     r"\| ([\d.]+) \[([\d.]+), ([\d.]+)\] \(7/20\) \| 0 \(0, 0\) \|$", text,
                     re.MULTILINE)
    assert cell is not None
    low, high = float(cell.group(2)), float(cell.group(3))
    assert 0.0 <= low < 0.35 < high <= 1.0


def _boxes_overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_robustness_figure_has_no_overlapping_panels_and_one_legend_for_all():
    n = 5
    cells = {}
    for policy, error in (("paper-consensus", 0.4), ("predictor", 0.5), ("zero", 11.0)):
        for delay in (0.0, 0.1, 0.5, 1.0):
            cells[policy, delay] = [(int(error < 1), error * (1 + delay))] * n
    rows = {}
    for topology in ("paper", "ring", "star"):
        rows.update(_synthetic_rows(cells, topology))
    table = evaluation.aggregate(rows)
    margins = {"paper": 0.139, "ring": 0.164, "star": 0.127}
    fig = robustness_figure(table, margins)
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        axes = fig.axes
        boxes = [ax.get_tightbbox(renderer) for ax in axes]
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                assert not _boxes_overlap(boxes[i], boxes[j]), (axes[i].get_title(),
                                                               axes[j].get_title())
        assert len(fig.legends) == 1
        legend = fig.legends[0]
        labels = [t.get_text() for t in legend.get_texts()]
        assert set(labels) == {"paper-consensus", "predictor", "zero", "exact margin"}
        box = legend.get_window_extent(renderer)
        assert not any(_boxes_overlap(box, b) for b in boxes)
        # rows of formation error over success rate, one column per graph
        success_panels = axes[3:6]
        assert len(axes) == 6 and [ax.get_ylabel() for ax in success_panels] == [
            "success rate", "", ""]
        for ax in success_panels:
            assert set(ax.get_legend_handles_labels()[1]) <= set(labels)
        # the formation-error panels share one log range, so their ticks are the same
        assert len({ax.get_ylim() for ax in axes[:3]}) == 1
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_resume_on_the_other_simulator_backend_is_refused(tmp_path, capsys, reference,
                                                          monkeypatch):
    """numba's 6-DoF rows differ from numpy's in the last digits: one sweep, one backend."""
    monkeypatch.setenv("AUV_FORMATION_BACKEND", "numpy")  # restored after the command sets it
    target = tmp_path / "other"
    shutil.copytree(reference, target)
    before = _files(target)
    assert main(["evaluate", *TINY, "--simulator", "numba", "--out", str(target),
                 "--resume"]) == 2
    err = capsys.readouterr().err
    assert 'simulator (recorded "numpy", given "numba")' in err and err.count("\n") == 1
    assert _files(target) == before
