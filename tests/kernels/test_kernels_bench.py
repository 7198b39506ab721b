"""``auv-formation bench --peers``: every case prints a measured figure, MPE2 and VMAS are
timed when they are installed and reported missing otherwise, and ratios are to their figures."""

import json

import pytest

from auv_formation_env.app.cli import main

pytest.importorskip("numba")


def installed(name):
    try:
        __import__(name)
    except ImportError:
        return False
    return True


def test_bench_peers_quick_prints_measured_figures(capsys):
    assert main(["bench", "--peers", "--quick", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["peers"]
    assert rows[0]["case"].startswith("mpe2") and rows[1]["case"].startswith("vmas")
    assert len(rows) == 9
    for row in rows[2:]:
        assert row["agent_steps_per_s"] > 0 and row["setup_and_first_step_s"] > 0
    for k, (peer, key) in enumerate((("mpe2", "ratio_to_mpe2"), ("vmas", "ratio_to_vmas"))):
        if not installed(peer):
            assert "missing" in rows[k] and all(key not in r for r in rows)
            continue
        assert rows[k][key] == pytest.approx(1.0)
        for row in rows[2:]:
            assert row[key] == pytest.approx(row["agent_steps_per_s"] /
                                             rows[k]["agent_steps_per_s"])
