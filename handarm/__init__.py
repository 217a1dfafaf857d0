"""handarm: hand-arm vibration biodynamics.

Sub-packages follow the data flow: :mod:`handarm.geometry` (anthropometry -> layout -> gmsh mesh),
:mod:`handarm.fem` (unit region matrices, materials, linear systems, modal analysis) and
:mod:`handarm.analysis` (tables, images, comparisons with measurements).
"""

__version__ = "0.1.0"
