"""The two boundary conditions of the first paper (section 2.1): the one owner of their names.

- ``fixed_shoulder`` (section 2.1.1): the trunk is clamped, the arm rotates about a fixed shoulder;
- ``shoulder_motion`` (section 2.1.2): only the pelvis edge is clamped, so the shoulder moves with the trunk.

What each clamps is :meth:`handarm.fem.model.ArmModel.clamped_dofs`.
"""

from __future__ import annotations

from handarm.core.errors import ParameterError

CONDITIONS = ("fixed_shoulder", "shoulder_motion")


def check_condition(condition: str) -> str:
    """Return ``condition`` if it is one of :data:`CONDITIONS`, else raise :class:`ParameterError`."""
    if condition not in CONDITIONS:
        raise ParameterError("condition", f"unknown condition {condition!r}; known: {', '.join(CONDITIONS)}")
    return condition
