"""The evaluation page's tables are the main job's: the page holds exactly the tables that
docs/evaluation/tables.py makes from docs/evaluation/report.md (a copy of what
``auv-formation evaluate`` writes), and cells of the main job run again give that copy's
figures."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "docs" / "evaluation"
if not (HERE / "report.md").exists():
    pytest.skip("no docs/ (an sdist)", allow_module_level=True)
sys.path.insert(0, str(HERE))
import tables  # noqa: E402

REPORT = (HERE / "report.md").read_text(encoding="utf-8")
PAGE = (ROOT / "docs" / "reference" / "evaluation.md").read_text(encoding="utf-8")


def test_the_page_holds_the_tables_made_from_the_main_jobs_report():
    assert tables.tables_in(PAGE) == tables.page_tables(REPORT)


def test_the_report_is_of_the_default_suite():
    from auv_formation_env.app.evaluation import Sweep

    sweep = Sweep()
    header = REPORT.splitlines()[2]
    assert header.startswith(f"{sweep.size} episodes: policies {', '.join(sweep.policies)}; "
                             f"scenarios {', '.join(sweep.scenarios)};")
    assert f"seeds 0..{len(sweep.seeds) - 1} ({len(sweep.seeds)}); {sweep.duration:g} s" in header


@pytest.mark.parametrize("policy, scenario, topology, delay", [
    pytest.param("ppo-generalist", "paper-homogeneous", "ring", 0.5,  # the shipped learned one
                 marks=pytest.mark.slow),
    ("predictor", "paper-remus", "star", 1.0),  # the 6-DoF fleet
])
def test_cells_run_again_give_the_reports_figures(policy, scenario, topology, delay):
    from auv_formation_env.app.evaluation import Sweep
    from auv_formation_env.app.evaluation.report import _interval, _range
    from auv_formation_env.app.evaluation.runner import run_unit
    from auv_formation_env.app.evaluation.stats import aggregate

    if policy.startswith("ppo"):
        pytest.importorskip("stable_baselines3", reason="learned policies need the train extra")
    sweep = Sweep(policies=(policy,), scenarios=(scenario,), delays=(delay,),
                  topologies=(topology,))
    rows = run_unit(sweep.jobs(), sweep.duration, sweep.overrides)
    (cell,) = aggregate({row["job"]: row for row in rows})
    expected = tables.cells(REPORT)[scenario, topology, f"{delay:g}", policy]
    assert _interval(cell["formation_error"], 2) == expected["error"]
    assert _range(cell["success"], 2) == expected["success"]
