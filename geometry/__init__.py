"""Geometry: anthropometry, the 2D layout of the hand-arm and its gmsh mesh."""
