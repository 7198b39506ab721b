"""The ``auv-formation`` command line.

Every subcommand turns bad input into a one-line message on stderr and exit status 2, and writes
its files atomically (a temporary file renamed into place), so nothing already written is damaged.
Modules: ``parser`` (the subcommands and their flags), ``common`` (errors, argument types, output
checks), and one module per group of commands: ``vehicles``, ``graphs``, ``episodes``, ``sweeps``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ...validation import InputError
from .common import CliError, check_environment
from .parser import build_parser


def main(argv: Sequence[str] | None = None) -> int:
    from ...util.runtime import keep_freed_memory

    keep_freed_memory()
    try:
        args = build_parser().parse_args(argv)
        check_environment(args)
        return int(args.func(args) or 0)
    except BrokenPipeError:  # the reader left (`auv-formation ... | head`): end quietly
        _silence_stdout()
        return 141  # 128 + SIGPIPE, what a command-line tool ended by the closed pipe gives
    except CliError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except (InputError, OSError) as exc:  # bad input; any other error is a bug: its traceback
        print(f"auv-formation: error: {exc}", file=sys.stderr)
        return 2
    except MemoryError:  # a size no check foresaw: still one line, not a traceback
        print("auv-formation: error: out of memory; allowed: smaller sizes (see "
              "docs/bad-inputs.md for the bounds)", file=sys.stderr)
        return 2


def _silence_stdout() -> None:
    """Point stdout at the null device, so the interpreter's flush at exit raises nothing more
    (the Python documentation's recipe for SIGPIPE)."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real stdout (captured in tests)
        pass
