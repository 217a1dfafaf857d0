"""Finite elements and lumped models: materials, the FE arm (unit region matrices, boundary conditions, enforced
palm motion), one linear-system type, modal and harmonic solvers, the reduced arm, and the lumped glove-hand-arm
model of the second paper.
"""
