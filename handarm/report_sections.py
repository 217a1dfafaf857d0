"""Report sections of the later pipeline steps (each returns nothing when its step has not run)."""

from __future__ import annotations

from pathlib import Path


def extra_sections(results: Path) -> list[list[str]]:
    """Sections for steps beyond the modal analysis, in pipeline order."""
    return []
