"""The ``make`` rules cannot go stale: each step's prerequisites are derived from its imports (``handarm deps``),
and every rule that runs a command lists them."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from handarm.core.deps import closure, variable, write_makefile
from handarm.steps.deps import command_modules

ROOT = Path(__file__).resolve().parents[1]


def rules(makefile: str) -> list[tuple[str, str, list[str]]]:
    """``(targets, prerequisites, recipe lines)`` of every explicit rule (continuation lines joined)."""
    text = makefile.replace("\\\n", " ")
    out, current = [], None
    for line in text.splitlines():
        if line.startswith("\t") and current is not None:
            current[2].append(line.strip())
            continue
        m = re.match(r"^([^\s#=:][^=:]*?):(?!=)\s*(.*)$", line)
        current = (m.group(1).strip(), m.group(2).strip(), []) if m and not line.startswith(".PHONY") else None
        if current is not None:
            out.append(current)
    return out


def commands_run(recipe: list[str]) -> list[str]:
    return [m.group(1) for line in recipe for m in re.finditer(r"\$\(HANDARM\) ([a-z0-9-]+)", line)]


def missing_prerequisites(makefile: str) -> list[str]:
    """Each rule that runs ``handarm <command>`` without listing ``$(STEP_<command>)``."""
    return [f"{t}: {cmd}" for t, pre, recipe in rules(makefile) for cmd in commands_run(recipe)
            if cmd != "deps" and f"$({variable(cmd)})" not in pre]


def test_every_rule_that_runs_a_command_lists_its_derived_prerequisites():
    makefile = (ROOT / "Makefile").read_text()
    assert len([r for r in rules(makefile) if commands_run(r[2])]) >= 15
    assert not missing_prerequisites(makefile)


def test_a_rule_that_drops_its_prerequisites_is_caught():
    makefile = (ROOT / "Makefile").read_text()
    broken = makefile.replace("$(P): $(M) $(STEP_calibrate)", "$(P): $(M)")
    assert broken != makefile
    assert missing_prerequisites(broken) == ["$(P): calibrate"]


def test_every_command_runs_a_step_module():
    mods = command_modules()
    assert set(mods) >= {"mesh", "calibrate", "fidelity-loop", "glove", "impedance", "report", "deps"}
    assert all(m for m in mods.values()), {c: m for c, m in mods.items() if not m}
    assert mods["glove"] == ["handarm.steps.glove"]  # `from handarm.steps import glove` names the module


def test_the_closure_follows_imports_inside_functions_and_package_inits():
    """The loop's step reaches the hypotheses (imported inside ``run_loop``), the report modules and the
    measurement side the rules used to miss; package ``__init__`` files count (importing a module runs them)."""
    files = closure("handarm.steps.fidelity_loop", ROOT)
    for f in ("analysis/fidelity/hypotheses.py", "handarm/steps/fidelity_hypotheses_report.py",
              "analysis/fidelity/candidates.py", "fem/reduced_basis.py", "geometry/layout.py", "core/io.py",
              "analysis/fidelity/__init__.py", "analysis/__init__.py"):
        assert f in files, f
    assert "lab/dataset.py" not in files  # the blind side's loop never reaches the laboratory
    mesh = closure("handarm.steps.mesh", ROOT)
    assert "geometry/arm.py" in mesh and not any(f.startswith("fem/") for f in mesh)


@pytest.mark.parametrize("command", ["fidelity-loop", "mesh"])
def test_the_written_variables_are_the_closures(tmp_path, command):
    out = write_makefile(tmp_path / "deps.mk", command_modules(), ROOT).read_text()
    line = next(x for x in out.splitlines() if x.startswith(variable(command) + " := "))
    files = line.split(" := ", 1)[1].split()
    assert files == sorted({f for m in command_modules()[command] for f in closure(m, ROOT)})
    assert all((ROOT / f).is_file() for f in files)
