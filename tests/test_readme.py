"""The README's first example runs as printed, and the README stays a quick start."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_the_first_example_runs(capsys):
    block = re.search(r"```python\n(.*?)```", README, re.S).group(1)
    exec(compile(block, "README.md", "exec"), {})
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 7  # six modes and the wrist's z_h resonances
    first = float(lines[0].split()[0])
    assert 2.0 < first < 15.0  # the rigid rotation about the shoulder (the paper's Table 3: 5.3 Hz)
    assert lines[-1].startswith("[") and len(eval(lines[-1])) >= 2


def test_the_readme_is_a_quick_start_with_two_commands():
    assert len(README.splitlines()) <= 150
    commands = re.search(r"## Two commands for a fresh machine\n\n```bash\n(.*?)```", README, re.S).group(1)
    assert [line.split()[:2] for line in commands.strip().splitlines()] == [["make", "results"], ["make", "test"]]
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_every_file_the_readme_links_exists():
    links = re.findall(r"\]\(([^)#]+)\)", README)
    assert links and all((ROOT / link).exists() for link in links), [x for x in links if not (ROOT / x).exists()]
    for doc in (ROOT / "docs").glob("*.md"):
        for link in re.findall(r"\]\(([^)#]+)\)", doc.read_text()):
            if not link.startswith("http"):
                assert (doc.parent / link).exists(), f"{doc.name}: {link}"
