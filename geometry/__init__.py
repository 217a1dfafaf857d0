"""Geometry: anthropometry (Table 1) -> anatomy -> the 2D layout of the hand-arm with its sensors -> gmsh mesh."""
