"""Types that hold for users: tests/typing/usage.py (the package used as the README and the docs
use it) has zero errors under mypy and pyright, and the stub of the versioned modules, which
are built at import time, names each of them."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from auv_formation_env.envs import ENVIRONMENTS

ROOT = Path(__file__).resolve().parents[1]
USAGE = ROOT / "tests" / "typing" / "usage.py"
STUB = ROOT / "auv_formation_env" / "envs" / "__init__.pyi"


def test_the_envs_stub_names_every_versioned_module():
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    annotated = {node.target.id: ast.unparse(node.annotation) for node in tree.body
                 if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)}
    modules = {name for name, kind in annotated.items() if kind == "VersionedEnvModule"}
    assert modules == set(ENVIRONMENTS)
    import auv_formation_env.envs as envs

    assert set(envs.__all__) == modules | {"ENVIRONMENTS", "VERSION"}


#: mypy reads the package (errors reported only for the usage file) and skips the heavy
#: third-party packages behind it, which the usage file does not touch: 8 s of CPU, not 35.
MYPY_CONFIG = """\
[mypy]
follow_imports = silent
ignore_missing_imports = True
[mypy-torch.*,stable_baselines3.*,scipy.*,matplotlib.*,numba.*,tensordict.*,torchrl.*,ray.*]
follow_imports = skip
"""


def test_the_usage_file_has_no_mypy_errors(tmp_path):
    pytest.importorskip("mypy", reason="mypy is not installed (the dev extra)")
    config = tmp_path / "mypy.ini"
    config.write_text(MYPY_CONFIG)
    out = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(config),
                          "--cache-dir", str(tmp_path / "cache"), str(USAGE)],
                         cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_usage_file_has_no_pyright_errors():
    pytest.importorskip("pyright", reason="pyright is not installed (the dev extra)")
    if shutil.which("node") is None:
        pytest.skip("pyright needs node, which is not on PATH")
    out = subprocess.run([sys.executable, "-m", "pyright", "--pythonpath", sys.executable,
                          str(USAGE)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and "0 errors" in out.stdout, out.stdout + out.stderr
