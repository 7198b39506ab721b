"""The README is the front door: its set-up commands stay what CI runs, its Python example runs,
and every page it links to exists."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

MAIN_JOB = ("python3 -m venv .venv && .venv/bin/python -m pip install torch==2.13.0 && "
            ".venv/bin/python -m pip install -e '.[train]' && .venv/bin/auv-formation evaluate")
TESTS = ("python3 -m venv .venv && .venv/bin/python -m pip install torch==2.13.0 && "
         ".venv/bin/python -m pip install -e '.[dev,train,ray]' && .venv/bin/python -m pytest")


def blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, flags=re.M | re.S)


def test_readme_leads_with_the_two_set_up_commands():
    first, second = blocks("bash")[:2]
    assert first.strip() == MAIN_JOB
    assert second.strip() == TESTS
    assert README.index(MAIN_JOB) < README.index("## What this is")


def test_ci_runs_the_readme_test_command():
    ci = ROOT / ".ci" / "run"
    if not ci.exists():
        pytest.skip("no .ci/run (an sdist)")
    steps = [step.strip() for step in TESTS.split("&&")]
    lines = ci.read_text(encoding="utf-8").splitlines()
    for step in steps:
        assert any(step.replace(" --quiet", "") == line.replace(" --quiet", "").strip()
                   for line in lines), step


def test_readme_python_example_runs(tmp_path):
    example = blocks("python")[0]  # "A first episode"; the add-your-own lines are the guide's
    assert len(example.strip().splitlines()) <= 12
    out = subprocess.run([sys.executable, "-c", example], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300,
                         env={"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1",
                              "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == blocks("text")[0].strip()  # the output the README shows
    start, end = (float(x) for x in re.findall(r"error ([0-9.]+) m", out.stdout))
    assert start > 5.0 and end < 0.01  # the predictor forms the formation from afar


def test_readme_is_short_and_its_links_resolve():
    assert len(README.splitlines()) <= 150
    if not (ROOT / "docs" / "conf.py").exists():
        pytest.skip("no docs/ (an sdist)")
    targets = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README)
    assert targets
    missing = [t for t in targets if "://" not in t and not (ROOT / t).exists()]
    assert not missing


def test_readme_add_your_own_lines_are_the_guides_tested_calls():
    """The README's registry lines are shorthand for the guide's examples, which
    tests/test_registries.py runs: each registered name must be one the guide registers."""
    guide = (ROOT / "docs" / "reference" / "add-your-own.md").read_text()
    snippet = blocks("python")[1]
    for name in ("modem_slot", "match-reference", "remus100-long"):
        assert name in snippet and name in guide
