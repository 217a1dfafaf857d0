"""Finite elements: materials, unit region matrices, linear systems and modal analysis."""
