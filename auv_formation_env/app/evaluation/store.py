"""The sweep's files: the CSV rows (one formatting rule, so a resumed sweep writes the same
bytes), the working file, the manifest that says what the sweep is, and the rows a resume keeps.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from pathlib import Path

from ...core.task import ENDINGS
from ...util.atomic import atomic_write_text
from ...validation import InputError
from .sweep import (
    COLUMNS,
    DIGESTS,
    EPISODES,
    MANIFEST,
    MANIFEST_FORMAT,
    SCENARIO_DELAY,
    WORKING,
    Sweep,
    scenario_base,
)

# --- rows: the CSV, the working file, the manifest -------------------------------------------

def _format(value) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _csv_line(values) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(values)
    return buffer.getvalue()


HEADER = _csv_line(COLUMNS)


def row_line(row: dict) -> str:
    return _csv_line([_format(row[c]) for c in COLUMNS])


def _row_problem(row: dict, jobs: dict[str, dict]) -> str | None:
    """Why a parsed row is not a whole row of this sweep, or None."""
    job = jobs.get(row["job"])
    if job is None:
        return f"job {row['job']!r} is not in this sweep"
    for column in ("policy", "scenario", "topology"):
        if row[column] != job[column]:
            return f"{column} {row[column]!r} does not match job {row['job']!r}"
    if row["delay"] != _format(job["delay"]) or row["seed"] != str(job["seed"]):
        return f"delay or seed does not match job {row['job']!r}"
    try:
        for column in ("formation_error", "final_formation_error", "max_formation_error",
                       "control_energy", "min_separation"):
            float(row[column])
        if row["settling_time"] != "":
            float(row["settling_time"])
        for column in ("end_time", "delay_bound", "loss_rate", "margin"):
            float(row[column])
        if int(row["collision_steps"]) < 0:
            return f"collision_steps {row['collision_steps']!r} is negative"
        if int(row["steps"]) < 1:
            return f"steps {row['steps']!r} is not a positive count"
    except ValueError as exc:
        return f"not a number ({exc})"
    if row["success"] not in ("0", "1"):
        return f"success {row['success']!r} is not 0 or 1"
    if row["ended_by"] not in ENDINGS[1:]:
        return f"ended_by {row['ended_by']!r} is not one of {', '.join(ENDINGS[1:])}"
    if not row["graph"] or not row["delay_kind"]:
        return "graph or delay_kind is empty"
    return None


def row_digest(line: str) -> str:
    """The digest of one CSV row as written (its line, newline included)."""
    return hashlib.sha256(line.encode("utf-8")).hexdigest()[:16]


def digest_lines(rows) -> str:
    """The :data:`DIGESTS` lines of ``rows`` (``job digest``, one a row)."""
    return "".join(f"{row['job']} {row_digest(row_line(row))}\n" for row in rows)


def read_digests(path: Path) -> dict[str, str]:
    """The recorded digests by job; a cut last line (an interrupted append) is left out."""
    if not path.exists():
        return {}
    out = {}
    for line in _text(path).split("\n")[:-1]:
        job, _, digest = line.rpartition(" ")
        if job:
            out[job] = digest
    return out


def _text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: byte {exc.object[exc.start]:#04x} at offset {exc.start} is "
                         "not UTF-8, so not as evaluate wrote it; allowed: the file evaluate "
                         "wrote (delete it to run its rows again), or another --out") from None


def read_rows(path: Path, jobs: dict[str, dict] | None = None,
              digests: dict[str, str] | None = None) -> dict[str, dict]:
    """The whole rows of an episodes file, by job. A cut or malformed last row (an interrupted
    write) is dropped, to be run again; a malformed row before it is an error naming the line.
    With ``jobs`` (id -> job), every row must be one of them and match it. With ``digests`` (job
    -> :func:`row_digest`), a row without one is left to run again (its digest was never
    appended), and a row whose line differs from its digest is an error (edited since)."""
    if not path.exists():
        return {}
    text = _text(path)
    lines = text.split("\n")
    complete = lines[:-1]  # the last piece is "" after a final newline, else a cut row
    if not complete:
        return {}  # cut inside the header
    if complete[0] + "\n" != HEADER:
        raise InputError(f"{path}: not an episodes file of this version (columns differ); "
                         "allowed: resume only into a folder written by this evaluate")
    rows: dict[str, dict] = {}
    for number, line in enumerate(complete[1:], start=2):
        values = next(csv.reader([line]), [])
        row = dict(zip(COLUMNS, values, strict=True)) if len(values) == len(COLUMNS) else None
        if row is None:
            problem = f"expected {len(COLUMNS)} fields, got {len(values)}"
        else:
            problem = _row_problem(row, jobs) if jobs is not None else None
        if problem is None and row["job"] in rows:
            problem = f"job {row['job']!r} appears twice"
        if problem is not None:
            if number == len(complete) and lines[-1] == "":
                break  # the last row: an interrupted write, run it again
            raise InputError(f"{path}, line {number}: malformed row ({problem}); allowed: whole "
                             "rows written by evaluate (delete the line to run it again)")
        if digests is not None:
            recorded = digests.get(row["job"])
            if recorded is None:
                continue  # finished but its digest not yet appended: run it again
            if recorded != row_digest(line + "\n"):
                raise InputError(f"{path}, line {number}: the row of {row['job']} does not match "
                                 f"the digest evaluate recorded for it in {DIGESTS} (edited "
                                 "since it was written?); allowed: rows as evaluate wrote them "
                                 "(delete the line to run it again)")
        rows[row["job"]] = row
    return rows


def write_rows(path: Path, rows: dict[str, dict], order) -> None:
    """The episodes file, atomically, with ``rows`` in the canonical ``order``."""
    atomic_write_text(path, HEADER + "".join(row_line(rows[j]) for j in order if j in rows))


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _model_files(policies: tuple[str, ...]) -> dict[str, dict[str, str]]:
    """SHA-256 of every trained model's files, so a retrained model under the same name is seen."""
    from ..policies import SHIPPED

    out = {}
    for name in policies:
        if not (name.startswith("ppo:") or name in SHIPPED):
            continue
        path = Path(name[4:]) if name.startswith("ppo:") else SHIPPED[name]
        path = path / "model.zip" if path.is_dir() else path
        out[name] = {f.name: _digest(f) for f in (path, path.with_suffix(".pkl")) if f.exists()}
    return out


def sweep_manifest(sweep: Sweep) -> dict:
    """What the sweep is, as JSON data: its settings, the package version, the scenario overrides
    and the resolved presets they apply to, the CSV's columns, the trained models' digests and the
    simulator backend (numba's 6-DoF rows differ from numpy's in the last digits, so a sweep is
    never resumed on the other one). Workers and the executor (processes or Ray) are left out:
    they do not change a row."""
    from ... import __version__
    from ...backend import resolve_backend
    from ...task.scenario import get_scenario, scenario_to_dict

    data = {
        "format": MANIFEST_FORMAT, "package": "auv-formation-env", "version": __version__,
        "columns": list(COLUMNS),
        "sweep": {"policies": list(sweep.policies), "scenarios": list(sweep.scenarios),
                  "delays": [d if d == SCENARIO_DELAY else float(d) for d in sweep.delays],
                  "topologies": list(sweep.topologies), "seeds": [int(s) for s in sweep.seeds],
                  "duration": float(sweep.duration), "overrides": sweep.overrides,
                  "simulator": resolve_backend()},
        "scenarios": {name: scenario_to_dict(get_scenario(scenario_base(name),
                                                          **sweep.overrides))
                      for name in sweep.scenarios},
        "models": _model_files(sweep.policies),
        "row_digests": DIGESTS,
    }
    return json.loads(json.dumps(data))  # tuples as lists: what reading the file gives back


def _same(a, b) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def _short(value) -> str:
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _current_form(data):
    """A recorded scenario in today's serialised form (a manifest written before the [vehicle],
    [delay] and [loss] sections changed shape still matches), or as recorded if it does not
    load."""
    from ...task.scenario import scenario_from_dict, scenario_to_dict

    try:
        return json.loads(json.dumps(scenario_to_dict(scenario_from_dict(data))))
    except (ValueError, TypeError):
        return data


def manifest_differences(recorded: dict, given: dict) -> list[str]:
    """What differs between two manifests, one phrase per setting."""
    out = []
    for key in ("format", "version", "columns"):
        if not _same(recorded.get(key), given[key]):
            out.append(f"{key} (recorded {_short(recorded.get(key))}, given {_short(given[key])})")
    old = recorded.get("sweep") or {}
    for key, value in given["sweep"].items():
        # a manifest from before the compiled backend existed was written by the numpy one
        recorded_value = old.get(key, "numpy" if key == "simulator" else None)
        if not _same(recorded_value, value):
            out.append(f"{key} (recorded {_short(recorded_value)}, given {_short(value)})")
    old = {name: _current_form(value) for name, value in (recorded.get("scenarios") or {}).items()}
    for name, value in given["scenarios"].items():
        if name in old and not _same(old[name], value):
            keys = sorted(k for k in set(old[name]) | set(value)
                          if not _same(old[name].get(k), value.get(k)))
            out.append(f"scenario {name} (fields {', '.join(keys)} differ from the recorded)")
    old = recorded.get("models") or {}
    for name, value in given["models"].items():
        if name in old and not _same(old[name], value):
            out.append(f"model {name} (its files changed since the sweep started)")
    return out


def prior_rows(sweep: Sweep, out: Path, manifest: dict) -> dict[str, dict]:
    """The rows a sweep folder already holds, after checking it is this sweep (``--resume``)."""
    files = (out / EPISODES, out / WORKING)
    path = out / MANIFEST
    if not path.exists():
        if any(f.exists() for f in files):
            raise InputError(f"{path}: missing, so the sweep in {out} cannot be checked; "
                             "allowed: --resume a folder written by this evaluate, or another "
                             "--out")
        return {}
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(recorded, dict):
            raise InputError("not a JSON object")
    except ValueError as exc:
        raise InputError(f"{path}: not a manifest written by evaluate ({exc}); allowed: "
                         "another --out") from None
    differences = manifest_differences(recorded, manifest)
    if differences:
        raise InputError(f"--resume: the sweep in {out} differs from the one given: "
                         f"{'; '.join(differences)}; allowed: the recorded settings "
                         f"(see {path}), or another --out")
    jobs = {job["job"]: job for job in sweep.jobs()}
    # A manifest that names the digests (every one written since they exist) has every kept row
    # checked against them; an older sweep's rows are kept as they parse.
    digests = read_digests(out / DIGESTS) if recorded.get("row_digests") == DIGESTS else None
    rows = read_rows(files[0], jobs, digests)
    for job, row in read_rows(files[1], jobs, digests).items():
        if job in rows and rows[job] != row:
            raise InputError(f"{files[1]}: the row of {job} differs from the one in {files[0]}; "
                             "allowed: rows of one sweep (another --out)")
        rows[job] = row
    return rows
