"""What every subcommand shares: the one-line error, argument types that reject NaN and
out-of-range values, and output checks made before anything is computed.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import os
from collections.abc import Sequence
from pathlib import Path

from ...util.atomic import atomic_write_text


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (argparse prints the whole usage by default)."""

    def error(self, message: str):  # type: ignore[override]
        raise CliError(f"{self.prog}: error: {message}")


def check_environment(args: argparse.Namespace) -> None:
    """The package's environment variables are input too: checked before any command runs
    (``evaluate --simulator`` replaces ``$AUV_FORMATION_BACKEND``, so it is not read then)."""
    from ...backend import resolve_backend, threads

    if not getattr(args, "simulator", None):
        resolve_backend()
    threads()


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def positive_float(text: str) -> float:
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"got {text}; allowed: a number > 0")
    return value


def seed(text: str) -> int:
    """A seed for numpy's generators: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"got {text!r}; allowed: an integer >= 0") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"got {value}; allowed: an integer >= 0")
    return value


def delay_setting(text: str):
    return text if text == "scenario" else finite_float(text)


def check_output_file(flag: str, path: Path, overwrite: bool) -> None:
    """Before any work: ``path`` can be written, and does not exist unless ``--overwrite``."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise CliError(f"auv-formation: error: {flag}: {path} is a directory; allowed: a file "
                       "path")
    if not parent.is_dir():
        raise CliError(f"auv-formation: error: {flag}: folder {parent} does not exist; allowed: "
                       "a file in an existing folder")
    if not os.access(parent, os.W_OK):
        raise CliError(f"auv-formation: error: {flag}: folder {parent} is not writable")
    if path.exists() and not overwrite:
        raise CliError(f"auv-formation: error: {flag}: {path} exists; allowed: --overwrite to "
                       f"replace it, or another {flag}")


def check_output_dir(flag: str, out: Path, files: Sequence[str], overwrite: bool) -> None:
    """Before any work: the folder ``out`` can be made or written, and holds none of ``files``
    (what the command writes) unless ``--overwrite``."""
    if out.exists() and not out.is_dir():
        raise CliError(f"auv-formation: error: {flag}: {out} is a file; allowed: a folder")
    existing = out if out.exists() else next(p for p in out.absolute().parents if p.exists())
    if not os.access(existing, os.W_OK):
        raise CliError(f"auv-formation: error: {flag}: folder {existing} is not writable")
    found = [name for name in files if (out / name).exists()]
    if found and not overwrite:
        raise CliError(f"auv-formation: error: {flag}: {out / found[0]} exists; allowed: "
                       f"--overwrite to replace the files in {out}, or another {flag}")


def write_csv(path: Path, header: Sequence[str], rows) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([[f"{v:.9g}" for v in row] for row in rows])
    atomic_write_text(path, buffer.getvalue())


# --- maneuver ------------------------------------------------------------------------------
