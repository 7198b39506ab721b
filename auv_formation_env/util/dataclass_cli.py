"""A command line from a dataclass, in the manner of CleanRL's ``Args``: each field becomes a
``--kebab-case`` option with its default, and the string under the field is its ``--help``."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools


def parse_dataclass(cls, argv: list[str] | None, description: str):
    """``cls(**options)`` from ``argv`` (booleans get ``--no-`` forms, lists take ints)."""
    parser = argparse.ArgumentParser(description=description)
    docs = field_docs(cls)
    defaults = cls()
    for f in dataclasses.fields(cls):
        default = getattr(defaults, f.name)
        flag = "--" + f.name.replace("_", "-")
        if isinstance(default, bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=default,
                                help=docs.get(f.name))
        elif isinstance(default, list):
            parser.add_argument(flag, type=int, nargs="+", default=default, help=docs.get(f.name))
        else:
            parser.add_argument(flag, type=type(default), default=default, help=docs.get(f.name))
    return cls(**vars(parser.parse_args(argv)))


def field_docs(cls) -> dict[str, str]:
    """The string under each field of ``cls``."""
    definition = ast.parse(inspect.getsource(cls)).body[0]
    assert isinstance(definition, ast.ClassDef)
    docs = {}
    for node, nxt in itertools.pairwise(definition.body):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)):
            docs[node.target.id] = nxt.value.value
    return docs
