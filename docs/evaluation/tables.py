"""The tables of docs/reference/evaluation.md, made from the main job's ``report.md`` (a copy of
``auv-formation evaluate``'s, beside this file): ``tests/test_docs_evaluation.py`` checks that the
page holds exactly these tables, and re-runs cells of the main job to check the copy.

After a new main job: ``cp evaluation/report.md evaluation/robustness.png docs/evaluation/`` and
``python docs/evaluation/tables.py`` prints the tables to paste into the page.
"""

from __future__ import annotations

import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPORT = HERE / "report.md"
DELAYS = ("0", "0.1", "0.2", "0.5", "1")
#: Rows of the per-scenario tables (paper graph, every delay, with intervals), in this order.
PAPER_POLICIES = ("random", "zero", "leader-follower", "paper-consensus", "ppo-generalist",
                  "paper-consensus:symmetric", "predictor")
#: Rows of the ring-and-star tables (the means and success rates only).
GRAPH_POLICIES = ("leader-follower", "paper-consensus", "ppo-generalist",
                  "paper-consensus:symmetric", "predictor")
GRAPH_DELAYS = ("0", "0.2", "0.5", "1")


def cells(text: str) -> dict[tuple[str, str, str, str], dict[str, str]]:
    """The report's "Every cell" rows by (scenario, topology, delay, policy): the formation error
    (``mean ± half-width``) and the success rate with its interval, as the report prints them."""
    out = {}
    for line in text.split("## Every cell", 1)[1].splitlines():
        parts = [p.strip() for p in line.strip().strip("|").split("|")]
        if len(parts) < 7 or parts[0] in ("scenario", "---"):
            continue
        scenario, topology, delay, policy, error, _final, success = parts[:7]
        out[scenario, topology, delay, policy] = {"error": error, "success": success}
    return out


def _percent(success: str) -> str:
    return f"{round(100 * float(success.split()[0]))} %"


def _mean(error: str) -> str:
    return error.split(" ± ")[0]


def paper_table(table: dict, scenario: str) -> list[str]:
    lines = ["| policy | " + " | ".join("τ = 0" if d == "0" else f"τ = {d} s" for d in DELAYS)
             + " |", "|---" * (len(DELAYS) + 1) + "|"]
    for policy in PAPER_POLICIES:
        row = [table[scenario, "paper", d, policy] for d in DELAYS]
        lines.append(f"| {policy} | " + " | ".join(
            f"{c['error']} ({_percent(c['success'])})" for c in row) + " |")
    return lines


def graph_table(table: dict, scenario: str) -> list[str]:
    heads = [f"{g} τ = 0" if d == "0" else f"{g} {d} s" for g in ("ring", "star")
             for d in GRAPH_DELAYS]
    lines = ["| policy | " + " | ".join(heads) + " |", "|---" * (len(heads) + 1) + "|"]
    for policy in GRAPH_POLICIES:
        row = [table[scenario, g, d, policy] for g in ("ring", "star") for d in GRAPH_DELAYS]
        lines.append(f"| {policy} | " + " | ".join(
            f"{_mean(c['error'])} ({_percent(c['success'])})" for c in row) + " |")
    return lines


def page_tables(text: str) -> list[list[str]]:
    """The page's four tables, in page order."""
    table = cells(text)
    return [paper_table(table, "paper-homogeneous"), graph_table(table, "paper-homogeneous"),
            paper_table(table, "paper-remus"), graph_table(table, "paper-remus")]


def tables_in(page: str) -> list[list[str]]:
    """The Markdown tables of ``page`` whose header starts ``| policy |``, as lists of lines."""
    blocks = re.findall(r"^(\| policy \|.*?)(?:\n\n|\Z)", page, flags=re.M | re.S)
    return [block.strip().splitlines() for block in blocks]


if __name__ == "__main__":
    for lines in page_tables(REPORT.read_text(encoding="utf-8")):
        print("\n".join(lines), end="\n\n")
