"""The command line: manoeuvre figures, files, and one-line errors for bad input."""

import csv
import json
import subprocess
import sys

import pytest

from auv_formation_env.app.cli import main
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


@pytest.mark.slow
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
        [sys.executable, "-m", "auv_formation_env.app.cli", "maneuver", "--rpm", "1000",
         "--duration", "5", "--dt", "0.1", "--json"],
        capture_output=True, text=True, check=True,
    )
    assert json.loads(result.stdout)["vehicle"] == "remus100"


def test_importing_the_package_does_not_import_matplotlib():
    code = "import sys, auv_formation_env.app.cli, auv_formation_env.dynamics.maneuver; " \
           "print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_dynamics_benchmark_prints_figures():
    out = subprocess.run(
        [sys.executable, "-m", "auv_formation_env.app.benchmarks.dynamics", "--sizes", "2",
         "--json"],
        capture_output=True, text=True, check=True,
    )
    rows = json.loads(out.stdout)["results"]
    assert {r["model"] for r in rows} == {"double_integrator", "kinematic", "fossen6dof"}
    assert all(r["vehicle_steps_per_second"] > 0 for r in rows)


def test_topology_json_has_the_documented_keys(capsys):
    code, out, _ = run_cli(capsys, "topology", "--kind", "paper", "--json")
    assert code == 0
    result = json.loads(out)
    for key in ("nodes", "edges", "connected", "eigenvalues", "algebraic_connectivity"):
        assert key in result
    assert result["nodes"] == 5 and result["connected"] is True
    assert len(result["edges"]) == 10
    assert result["algebraic_connectivity"] == pytest.approx(0.8299135, abs=1e-6)


def test_topology_hybrid_reaches_every_node_and_draws_a_picture(capsys, tmp_path):
    picture = tmp_path / "graph.png"
    code, out, _ = run_cli(capsys, "topology", "--kind", "hybrid", "--clusters", "4",
                           "--cluster-size", "12", "--plot", str(picture), "--json")
    assert code == 0
    result = json.loads(out)
    assert result["nodes"] == 49 and result["connected"] is True and result["cut_off"] == []
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_topology_reads_an_adjacency_file(capsys, tmp_path):
    path = tmp_path / "a.csv"
    path.write_text("0,1,0\n1,0,0\n0,0,0\n")
    code, out, _ = run_cli(capsys, "topology", "--adjacency", str(path), "--json")
    assert code == 0
    assert json.loads(out)["connected"] is False


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--kind", "torus"], "invalid choice"),
        (["--kind", "ring", "--n", "2"], "n: got 2"),
        (["--kind", "random", "--p", "1.5"], "p: got 1.5"),
        (["--kind", "proximity", "--range", "-1"], "comm_range"),
        (["--kind", "hybrid", "--clusters", "0"], "clusters"),
        (["--kind", "knn", "--n", "5", "--k", "9"], "k: got 9"),
    ],
)
def test_topology_bad_input_one_line(capsys, args, fragment):
    code, out, err = run_cli(capsys, "topology", *args)
    assert code != 0 and out == ""
    assert err.count("\n") == 1 and fragment in err


def test_topology_rejects_a_bad_adjacency_file(capsys, tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("0 -1\n-1 0\n")
    code, _, err = run_cli(capsys, "topology", "--adjacency", str(path))
    assert code != 0 and "negative" in err and err.count("\n") == 1


def test_channel_benchmark_prints_figures():
    out = subprocess.run(
        [sys.executable, "-m", "auv_formation_env.app.benchmarks.channel", "--links", "10", "100",
         "--json"], capture_output=True, text=True, check=True,
    )
    rows = json.loads(out.stdout)
    assert [r["links"] for r in rows] == [10, 100]


def test_bench_quick_prints_figures(capsys):
    code, out, _ = run_cli(capsys, "bench", "--quick", "--json")
    assert code == 0
    result = json.loads(out)
    assert {r["model"] for r in result["parallel_env"]} == {
        "double_integrator", "kinematic", "fossen6dof", "delayed_nonlinear"}
    assert all(r["env_steps_per_s"] > 0 for r in result["parallel_env"])
    assert result["hybrid"][0]["links"] > 0


def test_simulate_takes_a_toml_scenario_and_an_action_level(capsys, tmp_path):
    from auv_formation_env.task.scenario import get_scenario, save_toml

    path = tmp_path / "remus.toml"
    save_toml(get_scenario("remus-hybrid", duration=5.0), path)
    code, out, _ = run_cli(capsys, "simulate", "--scenario", str(path), "--policy", "predictor",
                           "--action-level", "actuator", "--json")
    assert code == 0 and json.loads(out)["scenario"] == "remus-hybrid"
    code, _, err = run_cli(capsys, "simulate", "--action-level", "actuator")
    assert code == 2 and "actuator only with fossen6dof" in err


def test_bad_input_exits_2_but_a_bug_keeps_its_traceback(monkeypatch, capsys):
    from auv_formation_env.app.cli import parser
    from auv_formation_env.validation import InputError

    def bug(args):
        raise ValueError("shapes (3,) and (4,) not aligned")  # what a numpy bug raises

    monkeypatch.setattr(parser, "cmd_topology", bug)
    with pytest.raises(ValueError, match="not aligned"):
        main(["topology", "--kind", "ring", "--n", "4"])

    def bad_input(args):
        raise InputError("n: got -1; allowed: at least 2")

    monkeypatch.setattr(parser, "cmd_topology", bad_input)
    assert main(["topology", "--kind", "ring", "--n", "4"]) == 2
    assert capsys.readouterr().err.strip() == "auv-formation: error: n: got -1; allowed: at least 2"
