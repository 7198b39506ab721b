"""Packaging: licence, one version, typed, the sdist carries what the tests need; TOML written by
tomli-w; ``--help`` and ``--version``."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

import auv_formation_env
from auv_formation_env.app.cli import main
from auv_formation_env.task.scenario import PRESETS, get_scenario, load_toml, save_toml

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_license_is_mit_as_an_spdx_string_with_its_file():
    project = PYPROJECT["project"]
    assert project["license"] == "MIT"
    assert project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text
    # PEP 639: a licence classifier beside an SPDX expression is an error for setuptools.
    assert not [c for c in project["classifiers"] if c.startswith("License ::")]
    # setuptools reads SPDX strings and license-files from 77 on.
    assert "setuptools>=77" in PYPROJECT["build-system"]["requires"]


def test_the_version_has_one_home():
    assert "version" not in PYPROJECT["project"]
    assert "version" in PYPROJECT["project"]["dynamic"]
    attr = PYPROJECT["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "auv_formation_env.__version__"
    assert auv_formation_env.__version__.count(".") == 2


def test_cli_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"auv-formation {auv_formation_env.__version__}\n"


def test_help_lists_every_scenario_and_policy(capsys):
    from auv_formation_env.baselines import POLICIES

    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for name in [*PRESETS, *POLICIES, "ppo-paper", "ppo:PATH"]:
        assert name in out, name
    assert "--overwrite" in out and "--version" in out


def test_py_typed_ships_with_the_package(tmp_path):
    assert (ROOT / "auv_formation_env" / "py.typed").is_file()
    assert "py.typed" in PYPROJECT["tool"]["setuptools"]["package-data"]["auv_formation_env"]
    source = copy_source(tmp_path / "source")
    code = f"from setuptools import build_meta; print(build_meta.build_wheel({str(tmp_path)!r}))"
    out = subprocess.run([sys.executable, "-c", code], cwd=source, capture_output=True,
                         text=True, check=True)
    with zipfile.ZipFile(tmp_path / out.stdout.strip().splitlines()[-1]) as wheel:
        names = set(wheel.namelist())
    assert "auv_formation_env/py.typed" in names
    assert "auv_formation_env/shipped/ppo-paper/model.zip" in names
    # one top-level package: no `baselines/` beside it (another distribution installs that name)
    assert {name.split("/")[0] for name in names if not name.split("/")[0].endswith(
        (".dist-info", ".data"))} == {"auv_formation_env"}
    assert "auv_formation_env/baselines/__init__.py" in names


def copy_source(target: Path) -> Path:
    """The project tree without VCS and build leftovers, so building never touches ROOT."""
    shutil.copytree(ROOT, target, ignore=shutil.ignore_patterns(
        ".git", "__pycache__", "*.egg-info", ".pytest_cache", ".ruff_cache", ".venv", "dist",
        "build", "runs"))
    return target


def test_tomli_is_declared_for_python_before_3_11_and_used_there(tmp_path):
    deps = PYPROJECT["project"]["dependencies"]
    assert "tomli>=1.1; python_version < '3.11'" in deps
    assert any(d.startswith("tomli-w") for d in deps)
    # load_toml on a Python without tomllib imports tomli (here: tomllib standing in for it).
    probe = tmp_path / "probe.toml"
    probe.write_text("n_followers = 4\n")
    code = ("import sys, tomllib; sys.modules['tomli'] = tomllib; sys.modules['tomllib'] = None; "
            "sys.version_info = (3, 10, 0, 'final', 0); "
            "from auv_formation_env.task.scenario import load_toml; "
            f"print(load_toml({str(probe)!r}).n_followers)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "4"


def test_sdist_contains_what_the_tests_import(tmp_path):
    source = copy_source(tmp_path / "source")
    dist = tmp_path / "dist"
    code = f"from setuptools import build_meta; print(build_meta.build_sdist({str(dist)!r}))"
    out = subprocess.run([sys.executable, "-c", code], cwd=source, capture_output=True,
                         text=True, check=True)
    name = out.stdout.strip().splitlines()[-1]
    with tarfile.open(dist / name) as sdist:
        members = {m.split("/", 1)[1] for m in sdist.getnames() if "/" in m}
        pkg_info = sdist.extractfile(f"{name.removesuffix('.tar.gz')}/PKG-INFO").read().decode()
    for needed in ("tests/conftest.py", "tests/reference_fossen.py", "train/ppo.py", "LICENSE",
                   "auv_formation_env/py.typed", "docs/bad-inputs.md",
                   "auv_formation_env/shipped/ppo-paper/model.zip"):
        assert needed in members, needed
    assert f"\nVersion: {auv_formation_env.__version__}\n" in pkg_info
    assert "\nLicense-Expression: MIT\n" in pkg_info
    assert "Requires-Dist: tomli>=1.1; python_version < \"3.11\"" in pkg_info


# --- the TOML writer ------------------------------------------------------------------------


@pytest.mark.parametrize("description", [
    "two lines\nof text",
    'quotes " and \\ backslashes, a tab\tand a bell \x07',
    "déjà vu: 水中 ✓",
    "'''triple''' \"\"\"quotes\"\"\"",
])
def test_any_description_round_trips_through_toml(tmp_path, description):
    scenario = get_scenario("remus-hybrid", description=description)
    path = tmp_path / "s.toml"
    save_toml(scenario, path)
    tomllib.loads(path.read_text())  # valid TOML
    assert load_toml(path) == scenario
    assert load_toml(path).description == description


def test_toml_writer_takes_numpy_numbers(tmp_path):
    scenario = get_scenario("paper-homogeneous", dt=np.float64(0.1), n_followers=np.int64(4),
                            lambda_v=(np.float64(0.5), 1.0, 1.5, 2.0))
    save_toml(scenario, tmp_path / "s.toml")
    assert load_toml(tmp_path / "s.toml") == scenario
