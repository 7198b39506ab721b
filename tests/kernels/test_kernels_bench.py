"""``auv-formation bench --peers``: every case prints a measured figure, MPE2 is timed when it is
installed (the bench extra) and reported missing otherwise, and ratios are to MPE2's figure."""

import json

import pytest

from auv_formation_env.app.cli import main

pytest.importorskip("numba")


def test_bench_peers_quick_prints_measured_figures(capsys):
    assert main(["bench", "--peers", "--quick", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["peers"]
    assert rows[0]["case"].startswith("mpe2") and len(rows) == 8
    for row in rows[1:]:
        assert row["agent_steps_per_s"] > 0 and row["setup_and_first_step_s"] > 0
    try:
        import mpe2  # noqa: F401
    except ImportError:
        assert "missing" in rows[0] and all("ratio_to_mpe2" not in r for r in rows)
    else:
        assert rows[0]["ratio_to_mpe2"] == pytest.approx(1.0)
        mpe = rows[0]["agent_steps_per_s"]
        for row in rows[1:]:
            assert row["ratio_to_mpe2"] == pytest.approx(row["agent_steps_per_s"] / mpe)
