"""What guards a sweep folder: workers that end with their parent whatever signal ends it, one
sweep per folder (a lock naming its holder, a dead holder's lock taken over), the output rules,
rows checked against their recorded digests on resume, and a quiet exit on a closed pipe."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auv_formation_env.app.cli import main
from auv_formation_env.app.evaluation import EPISODES, WORKING, runner
from auv_formation_env.app.evaluation.sweep import DIGESTS
from auv_formation_env.util.lock import LOCK_NAME, folder_lock

TINY = ["--scenarios", "paper-homogeneous", "--policies", "zero", "--delays", "0",
        "--topologies", "paper", "--seeds", "2", "--duration", "1", "--no-progress",
        "--workers", "1"]


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.exists() else {}


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(condition, limit: float = 60.0) -> bool:
    """Poll ``condition`` until it holds or ``limit`` seconds pass (a bound, not a timing)."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.2)
    return condition()


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_workers_end_when_the_main_process_alone_is_killed(tmp_path):
    """SIGTERM and SIGKILL to the evaluate process only (as `timeout`, `kill PID` and the OOM
    killer send them), not to its group: no worker is left behind."""
    args = [sys.executable, "-m", "auv_formation_env", "evaluate", "--scenarios",
            "paper-homogeneous", "--policies", "zero", "paper-consensus", "--delays", "0",
            "--topologies", "paper", "ring", "--seeds", "2", "--duration", "600",
            "--no-progress", "--workers", "2"]
    runs = {sig: subprocess.Popen([*args, "--out", str(tmp_path / sig.name)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for sig in (signal.SIGTERM, signal.SIGKILL)}
    try:
        workers = {}
        for sig, run in runs.items():
            assert _wait_for(lambda run=run: len(_children(run.pid)) >= 2), "no workers started"
            # the workers are past their set-up once they have written their first rows or
            # opened the numerics: give them the working file as the sign
            assert _wait_for(lambda sig=sig: (tmp_path / sig.name / WORKING).exists())
            workers[sig] = _children(run.pid)
        for sig, run in runs.items():
            os.kill(run.pid, sig)
            run.wait()
        for sig, pids in workers.items():
            assert _wait_for(lambda pids=pids: not any(map(_alive, pids)), 20), (sig, pids)
    finally:
        for run in runs.values():
            if run.poll() is None:
                run.kill()
                run.wait()


def test_a_held_folder_is_refused_naming_it_and_its_holder(tmp_path, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    with folder_lock(out):
        before = _files(out)
        assert main(["evaluate", *TINY, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"--out: {out} is in use by another sweep (pid {os.getpid()}" in err
        assert err.count("\n") == 1
        assert _files(out) == before
    assert not (out / LOCK_NAME).exists()  # released with the holder


def test_a_dead_holders_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "stale"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (out / LOCK_NAME).write_text(f"{dead}\n")  # what a killed run leaves
    assert main(["evaluate", *TINY, "--out", str(out)]) == 0
    assert (out / EPISODES).exists() and not (out / LOCK_NAME).exists()


@pytest.mark.parametrize(("out", "fragment"), [
    ("afile", "--out: got '{root}/afile', which is a file; allowed: a folder"),
    ("", "--out: got ''; allowed: a folder path ('.' for the current folder)"),
])
def test_output_rules(tmp_path, capsys, monkeypatch, out, fragment):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x\n")
    before = _files(tmp_path)
    target = str(tmp_path / out) if out else out
    assert main(["evaluate", *TINY, "--out", target]) == 2
    err = capsys.readouterr().err
    assert fragment.format(root=tmp_path) in err and err.count("\n") == 1
    assert _files(tmp_path) == before


def test_minus_zero_is_the_same_delay_as_zero(tmp_path, capsys):
    args = [a for a in TINY if a not in ("--delays", "0")]
    assert main(["evaluate", *args, "--delays", "0", "-0", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "delays: got 0.0 more than once; allowed: distinct delays" in err
    assert not (tmp_path / "x").exists()


@pytest.fixture
def finished(tmp_path, capsys) -> Path:
    out = tmp_path / "done"
    assert main(["evaluate", *TINY, "--out", str(out)]) == 0
    capsys.readouterr()
    return out


def test_resume_refuses_a_row_edited_since_it_was_written(finished, capsys, monkeypatch):
    lines = (finished / EPISODES).read_text().splitlines(keepends=True)
    fields = lines[1].split(",")
    fields[6] = repr(float(fields[6]) * 0.5)  # formation_error halved: still a whole row
    lines[1] = ",".join(fields)
    (finished / EPISODES).write_text("".join(lines))
    before = _files(finished)
    assert main(["evaluate", *TINY, "--out", str(finished), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{finished / EPISODES}, line 2: the row of " in err
    assert f"does not match the digest evaluate recorded for it in {DIGESTS}" in err
    assert err.count("\n") == 1 and _files(finished) == before


def test_resume_reruns_a_row_whose_digest_was_never_appended(finished, capsys, monkeypatch):
    reference = (finished / EPISODES).read_bytes()
    digests = (finished / DIGESTS).read_text().splitlines(keepends=True)
    (finished / DIGESTS).write_text("".join(digests[:-1]))  # killed between the two appends
    ran: list = []
    real = runner.run_unit
    monkeypatch.setattr(runner, "run_unit", lambda jobs, *a: (ran.extend(jobs), real(jobs, *a))[1])
    assert main(["evaluate", *TINY, "--out", str(finished), "--resume"]) == 0
    assert len(ran) == 1 and (finished / EPISODES).read_bytes() == reference


def test_resume_on_a_csv_that_is_not_utf8_is_one_line(finished, capsys):
    data = (finished / EPISODES).read_bytes()
    (finished / EPISODES).write_bytes(data[:40] + b"\xff" + data[41:])
    before = _files(finished)
    assert main(["evaluate", *TINY, "--out", str(finished), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{finished / EPISODES}: byte 0xff at offset 40 is not UTF-8" in err
    assert err.count("\n") == 1 and _files(finished) == before


class _ClosedPipe(io.TextIOBase):
    """A stdout whose reader has gone (`auv-formation ... | head`)."""

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    def fileno(self) -> int:  # not a real file: nothing to point at the null device
        raise io.UnsupportedOperation("fileno")


@pytest.mark.parametrize("argv", [
    ["topology", "--kind", "ring", "--n", "50"],
    ["margin", "--no-simulate"],
    ["demo", "--duration", "0.5"],
    ["maneuver", "--duration", "0.5"],
    ["autopilot", "--duration", "0.5"],
    ["simulate", "--duration", "0.5"],
    ["evaluate", *TINY],
], ids=lambda argv: argv[0])
def test_a_closed_pipe_ends_quietly(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if argv[0] == "evaluate":
        argv = [*argv, "--out", "x"]
    if argv[0] == "simulate":
        argv = [*argv, "--out", "run"]
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    assert main(argv) == 141
    assert capsys.readouterr().err == ""
