"""The command line: manoeuvre figures, files, and one-line errors for bad input."""

import csv
import json
import subprocess
import sys

import pytest

from auv_formation_env.cli import main
from auv_formation_env.dynamics.maneuver import MANEUVER_COLUMNS


def run_cli(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_maneuver_reproduces_the_published_top_speed(capsys, tmp_path):
    path = tmp_path / "out.csv"
    code, out, _ = run_cli(capsys, "maneuver", "--vehicle", "remus100", "--rpm", "1525",
                           "--duration", "100", "--dt", "0.05", "--csv", str(path), "--json")
    assert code == 0
    result = json.loads(out)
    assert result["steady_surge_speed"] == pytest.approx(2.5, rel=0.03)
    assert result["turning_radius"] is None
    for key in ("steady_yaw_rate", "steady_pitch", "steady_dive_rate"):
        assert abs(result[key]) < 1e-3
    with path.open() as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == MANEUVER_COLUMNS
    assert len(rows) == 1 + 2001


def test_turning_circle_radius_is_consistent_with_speed_and_yaw_rate(capsys):
    code, out, _ = run_cli(capsys, "maneuver", "--rudder", "15", "--duration", "150",
                           "--dt", "0.05", "--json")
    assert code == 0
    result = json.loads(out)
    assert result["steady_yaw_rate"] > 0
    # In a steady turn the radius is U / r (sway makes U slightly larger than u).
    implied = result["steady_surge_speed"] / (result["steady_yaw_rate"] * 3.141592653589793 / 180)
    assert result["turning_radius"] == pytest.approx(implied, rel=0.03)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--vehicle", "nautilus"], "remus100, remus600-scaled"),
        (["--rpm", "2000"], "rpm"),
        (["--rpm", "-5"], "rpm"),
        (["--duration", "-3"], "duration"),
        (["--dt", "0"], "dt"),
        (["--rudder", "abc"], "not a number"),
        (["--rpm", "nan"], "not a finite number"),
        (["--rudder", "40"], "rudder"),
    ],
)
def test_bad_input_gives_one_line_and_nonzero_exit(capsys, args, fragment):
    code, out, err = run_cli(capsys, "maneuver", *args)
    assert code != 0
    assert out == ""
    assert err.count("\n") == 1 and fragment in err


def test_console_script_entry_point_runs():
    result = subprocess.run(
        [sys.executable, "-m", "auv_formation_env.cli", "maneuver", "--rpm", "1000",
         "--duration", "5", "--dt", "0.1", "--json"],
        capture_output=True, text=True, check=True,
    )
    assert json.loads(result.stdout)["vehicle"] == "remus100"


def test_importing_the_package_does_not_import_matplotlib():
    code = "import sys, auv_formation_env.cli, auv_formation_env.dynamics.maneuver; " \
           "print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_dynamics_benchmark_prints_figures():
    out = subprocess.run(
        [sys.executable, "-m", "auv_formation_env.benchmarks.dynamics", "--sizes", "2", "--json"],
        capture_output=True, text=True, check=True,
    )
    rows = json.loads(out.stdout)["results"]
    assert {r["model"] for r in rows} == {"double_integrator", "kinematic", "fossen6dof"}
    assert all(r["vehicle_steps_per_second"] > 0 for r in rows)
