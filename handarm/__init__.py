"""handarm: hand-arm vibration biodynamics.

Sub-packages follow the data flow: :mod:`handarm.geometry` (anthropometry -> layout -> gmsh mesh),
:mod:`handarm.fem` (unit region matrices, materials, linear systems, modal and harmonic analysis, lumped models),
:mod:`handarm.analysis` (the blind side: measurements, resonances, calibration, diagnosis, figures) and
:mod:`handarm.lab` (the virtual laboratory and everything that knows a ground truth). The pipeline's steps are
:mod:`handarm.steps`, the console script :mod:`handarm.cli`; the papers' tables are :mod:`handarm.core.reference`.
"""

__version__ = "0.1.0"
