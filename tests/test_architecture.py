"""The architecture, enforced from the package structure: layers import only downwards, the blind side never
reaches the laboratory, and each concept has one owner.

Layers, bottom to top: the shared base (``handarm.core``: errors, io, reference tables, settings) -> ``geometry``
-> ``fem`` -> ``analysis`` (the blind side) -> ``lab`` (knows a ground truth) -> ``steps`` and ``cli``. The
measurement side (``analysis.measurement``) sees no model at all: only the base, the sensor names and the peak
finder.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"handarm": "handarm", "core": "handarm.core", "geometry": "handarm.geometry", "fem": "handarm.fem",
           "analysis": "handarm.analysis", "lab": "handarm.lab"}
BASE = ("handarm.core",)
ALLOWED = {
    "handarm.geometry": BASE + ("handarm.geometry",),
    "handarm.fem": BASE + ("handarm.geometry", "handarm.fem"),
    "handarm.analysis.measurement": BASE + ("handarm.geometry.sensors", "handarm.analysis.resonances",
                                            "handarm.analysis.measurement"),
    "handarm.analysis": BASE + ("handarm.geometry", "handarm.fem", "handarm.analysis"),
    "handarm.lab": BASE + ("handarm.geometry", "handarm.fem", "handarm.analysis", "handarm.lab"),
    "handarm.steps": ("handarm",),
    "handarm.cli": ("handarm",),
}


def modules() -> dict[str, Path]:
    out = {}
    for folder, package in FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = path
    return out


def imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    names = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
    names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    return [n for n in names if n == "handarm" or n.startswith("handarm.")]


def layer(module: str) -> str | None:
    """The most specific layer a module belongs to (the base modules have none: they import no layer)."""
    best = None
    for key in ALLOWED:
        if (module == key or module.startswith(key + ".")) and (best is None or len(key) > len(best)):
            best = key
    return best


def within(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


MODULES = modules()


def test_every_package_module_is_in_a_layer_or_the_base():
    stray = [m for m in MODULES if layer(m) is None and not within(m, BASE) and m != "handarm"]
    assert not stray, stray


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_only_downwards(module):
    lay = layer(module)
    allowed = ALLOWED[lay] if lay else BASE
    bad = [n for n in imports(MODULES[module]) if not within(n, allowed)]
    assert not bad, f"{module} ({lay or 'base'}) imports {bad}"


def test_the_blind_side_never_names_a_truth_file():
    """Code, not prose, of every blind-side module: no truth-file name and no ``"truth"`` key."""
    for module, path in MODULES.items():
        if within(module, ("handarm.geometry", "handarm.fem", "handarm.analysis")):
            code = "\n".join(line for line in path.read_text().splitlines() if not line.lstrip().startswith("#"))
            assert not re.search(r"truth\.json|[\'\"]truth[\'\"]", code), module


def test_one_place_selects_the_matplotlib_backend():
    hits = [(m, line) for m, p in MODULES.items() for line in p.read_text().splitlines() if "matplotlib.use(" in line]
    assert [m for m, _ in hits] == ["handarm.core.io"], hits


def test_rooms_stay_small():
    """No module over 400 lines, no function over 80: a reader finds each step in one short place."""
    big = []
    for module, path in MODULES.items():
        src = path.read_text()
        if len(src.splitlines()) > 400:
            big.append(f"{module}: {len(src.splitlines())} lines")
        for f in ast.walk(ast.parse(src)):
            if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef) and f.end_lineno - f.lineno + 1 > 80:
                big.append(f"{module}.{f.name}: {f.end_lineno - f.lineno + 1} lines")
    assert not big, big


def test_file_errors_name_files():
    """``DataFileError`` names a file; an error about something that is not a file is a ``ParameterError`` (a
    string literal as its first argument would be a name, not a path)."""
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "DataFileError" and node.args:
                assert not isinstance(node.args[0], ast.Constant), (module, node.lineno)


def test_the_pipeline_folder_holds_only_the_cli_and_the_steps():
    """``handarm/`` is the top of the pipeline: the base every layer uses lives in ``core/``."""
    top = sorted(m for m in MODULES if m.startswith("handarm.") and not within(m, ("handarm.core", "handarm.geometry",
                 "handarm.fem", "handarm.analysis", "handarm.lab", "handarm.steps")))
    assert top == ["handarm.cli"], top


def private_imports(path: Path, prefix: str) -> list[str]:
    """``from <prefix>... import _name`` in ``path``: a private name of a module under ``prefix``."""
    tree = ast.parse(path.read_text())
    return [f"{n.module}.{a.name}" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module
            and within(n.module, (prefix,)) for a in n.names if a.name.startswith("_")]


def test_steps_import_no_private_name():
    """A step calls the library's public API; private helpers stay with their module."""
    bad = [x for m, p in MODULES.items() if within(m, ("handarm.steps", "handarm.cli"))
           for x in private_imports(p, "handarm")]
    assert not bad, bad


def test_tests_import_no_private_name_of_a_step():
    """Tests call the library's API, not a step's private functions (a step only reads, calls and writes)."""
    bad = [f"{p.name}: {x}" for p in (ROOT / "tests").rglob("*.py") for x in private_imports(p, "handarm.steps")]
    assert not bad, bad


@pytest.mark.parametrize("package", sorted(m for m, p in MODULES.items() if p.name == "__init__.py"))
def test_package_docstrings_name_every_module(package):
    """A package's docstring is its map: it names each of its modules and sub-packages."""
    folder = MODULES[package].parent
    doc = ast.get_docstring(ast.parse(MODULES[package].read_text())) or ""
    names = [p.stem for p in folder.glob("*.py") if p.stem != "__init__"]
    names += [p.name for p in folder.iterdir() if (p / "__init__.py").exists()]
    missing = [n for n in names if not re.search(rf"\b{n}\b", doc)]
    assert not missing, f"{package}'s docstring does not name {missing}"


def test_no_docstring_carries_a_dated_measurement():
    """Measured history lives in commit messages and closing notes, not in the code's documentation."""
    dated = re.compile(r"\b20\d\d-[01]\d-[0-3]\d\b|; before, |\(was [0-9]")
    bad = []
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
                doc = ast.get_docstring(node) or ""
                if dated.search(doc):
                    bad.append(f"{module}.{getattr(node, 'name', '')}")
    assert not bad, bad


def test_a_step_function_reads_calls_and_writes_in_forty_lines():
    """Each pipeline step (``handarm.steps.*_step``) stays a short read -> call the library -> write: protocol
    belongs to the library, report prose to the step's markdown helpers."""
    long = [f"{m}.{f.name}: {f.end_lineno - f.lineno + 1} lines" for m, p in MODULES.items()
            if within(m, ("handarm.steps",)) for f in ast.walk(ast.parse(p.read_text()))
            if isinstance(f, ast.FunctionDef) and f.name.endswith("_step") and f.end_lineno - f.lineno + 1 > 40]
    assert not long, long
