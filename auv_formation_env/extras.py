"""The one message for an optional dependency that is not installed, right for both installs.

From a checkout (an editable install, or running in the source tree) the fix is
``pip install -e '.[extra]'`` in that checkout; from a wheel it is
``pip install 'auv-formation-env[extra]'``. Bottom layer: imports nothing from the package.
"""

from __future__ import annotations

from pathlib import Path

DISTRIBUTION = "auv-formation-env"


def is_checkout() -> bool:
    """The package is imported from a source tree: its parent folder holds our pyproject.toml."""
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    try:
        return f'name = "{DISTRIBUTION}"' in pyproject.read_text(encoding="utf-8")
    except OSError:
        return False


def install_command(extra: str) -> str:
    """The pip command that installs ``extra`` for this install of the package."""
    if is_checkout():
        root = Path(__file__).resolve().parents[1]
        return f"pip install -e '{root}[{extra}]'"
    return f"pip install '{DISTRIBUTION}[{extra}]'"


def missing_extra(what: str, extra: str) -> str:
    """``"<what> needs the '<extra>' extra: pip install ..."``, for an ``ImportError``."""
    return f"{what} needs the {extra!r} extra: {install_command(extra)}"
