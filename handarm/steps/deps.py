"""Step ``handarm deps``: the ``make`` prerequisites of every command, derived from its step modules' imports.

Writes ``.deps.mk`` (:func:`handarm.core.deps.write_makefile`), which the ``Makefile`` includes and remakes when any
source file changes, so no hand-kept rule can miss a module a step runs.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from pathlib import Path

from handarm.core.deps import write_makefile


def command_modules() -> dict[str, list[str]]:
    """Each CLI command's step modules: the ``handarm.steps`` modules its handler in :mod:`handarm.cli` imports
    (``from handarm.steps import glove`` names the module ``handarm.steps.glove``)."""
    from handarm.cli import COMMANDS

    out = {}
    for c in COMMANDS:
        tree = ast.parse(textwrap.dedent(inspect.getsource(c.run)))
        names = {m for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module
                 for m in (n.module, *(f"{n.module}.{a.name}" for a in n.names))}
        out[c.name] = sorted(m for m in names if m.startswith("handarm.steps."))
    return out


def deps_step(out: str | Path = ".deps.mk", root: str | Path = ".") -> Path:
    """Write the ``STEP_<command>`` variables of every command into ``out``."""
    return write_makefile(out, command_modules(), root)
