"""Every Python snippet of docs/reference/use-it-with.md runs as written, in a fresh process; a
snippet whose first line (``# needs: module ...``) names a module that is not installed is
skipped with that reason."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "reference" / "use-it-with.md"
SNIPPETS = (re.findall(r"^```python\n(.*?)^```", PAGE.read_text(encoding="utf-8"),
                       flags=re.M | re.S) if PAGE.exists() else [])


def _needs(snippet: str) -> list[str]:
    first = snippet.splitlines()[0]
    match = re.fullmatch(r"# needs: (.+)", first.strip())
    assert match, f"a snippet must open with '# needs: ...': {first!r}"
    return match.group(1).split()


def _installed(module: str) -> bool:
    """Whether ``module`` imports: found is not enough (plain ``ray`` carries ``ray.rllib``'s
    source without its dependencies, which only ``ray[rllib]`` installs)."""
    try:
        if importlib.util.find_spec(module) is None:
            return False
    except ModuleNotFoundError:  # a parent package is missing (ray for ray.rllib)
        return False
    probe = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True,
                           timeout=300)  # in a fresh process: nothing is left imported here
    return probe.returncode == 0


def test_the_page_has_a_snippet_for_each_library():
    if not PAGE.exists():
        pytest.skip("no docs/ (an sdist)")
    needs = {module for snippet in SNIPPETS for module in _needs(snippet)}
    assert {"torchrl", "benchmarl", "ray.rllib", "supersuit", "stable_baselines3"} <= needs


@pytest.mark.parametrize("snippet", SNIPPETS, ids=lambda s: _needs(s)[0] + "-" + str(len(s)))
def test_snippet_runs(snippet, tmp_path):
    missing = [module for module in _needs(snippet) if not _installed(module)]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", snippet], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    printed = out.stdout.strip().splitlines()
    assert printed, "every snippet prints what it shows"
    comment = re.search(r"# (True|torch\.Size\(\[[0-9, ]+\]\))\s*$", snippet.strip())
    if comment:  # the value the page says the last print shows
        assert printed[-1] == comment.group(1)
