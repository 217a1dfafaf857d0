"""The source files a module depends on, found from its imports: the ``make`` prerequisites that cannot go stale.

A pipeline step's outputs depend on every module its code can run, so a step's ``make`` rule lists the transitive
closure of the ``handarm.*`` imports of its step module (imports inside functions included: they run too).
:func:`write_makefile` writes them as one variable per CLI command (``STEP_<command>``; the commands' step modules
come from :func:`handarm.cli.command_modules`), which the ``Makefile`` includes; ``tests/test_architecture.py``
checks that every rule that runs a command lists all of them.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

from handarm.core.io import write_text

#: The installed sub-packages and the repository folders they come from (``pyproject.toml``'s ``package-dir``).
PACKAGE_DIRS = {"handarm.core": "core", "handarm.geometry": "geometry", "handarm.fem": "fem",
                "handarm.analysis": "analysis", "handarm.lab": "lab", "handarm": "handarm"}


def module_file(module: str, root: Path) -> Path | None:
    """The source file of ``handarm.*`` module ``module`` under the repository ``root`` (None if there is none)."""
    for package, folder in PACKAGE_DIRS.items():
        if module == package or module.startswith(package + "."):
            rest = module[len(package):].lstrip(".").split(".") if module != package else []
            base = root.joinpath(folder, *rest)
            for path in (base.with_suffix(".py") if rest else None, base / "__init__.py"):
                if path is not None and path.is_file():
                    return path
            return None
    return None


@functools.cache
def imported_modules(path: Path) -> frozenset[str]:
    """The ``handarm.*`` modules ``path`` imports, anywhere in its code (``from a import b`` counts ``a.b`` too, as
    ``b`` may be a module); cached per path for one process (a build reads each file once)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return frozenset(m for m in out if m == "handarm" or m.startswith("handarm."))


def closure(module: str, root: Path) -> list[str]:
    """The repository-relative source files of ``module`` and everything it imports, transitively, sorted.

    A module's package ``__init__.py`` files are included: importing a module runs them."""
    seen: set[Path] = set()
    todo = [module]
    while todo:
        m = todo.pop()
        parts = m.split(".")
        for i in range(1, len(parts) + 1):
            path = module_file(".".join(parts[:i]), root)
            if path is not None and path not in seen:
                seen.add(path)
                todo += sorted(imported_modules(path))
    return sorted(str(p.relative_to(root)) for p in seen)


def variable(command: str) -> str:
    """The make variable of a command's prerequisites: ``STEP_<command>`` with ``-`` as ``_``."""
    return "STEP_" + command.replace("-", "_")


def step_prerequisites(commands: dict[str, list[str]], root: Path) -> dict[str, list[str]]:
    """Each command's source files: the :func:`closure` of its step modules (``commands``: command -> modules)."""
    return {cmd: sorted({f for m in mods for f in closure(m, root)}) for cmd, mods in commands.items()}


def write_makefile(out: str | Path, commands: dict[str, list[str]], root: str | Path = ".") -> Path:
    """Write the ``STEP_<command> := files...`` variables for ``make`` (atomically)."""
    root = Path(root).resolve()
    lines = ["# Written by `handarm deps` (core/deps.py) from the step modules' imports; do not edit.", ""]
    for cmd, files in step_prerequisites(commands, root).items():
        lines.append(f"{variable(cmd)} := " + " ".join(files))
    return write_text(out, "\n".join(lines) + "\n")
