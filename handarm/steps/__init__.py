"""The pipeline's steps: each reads its inputs, calls the library, and writes its files and markdown atomically.

One module per stage, in pipeline order; each step is one CLI subcommand (:mod:`handarm.cli`) and one ``make``
target:

- :mod:`~handarm.steps.modal`: ``mesh``, ``modal``, ``images`` (anthropometry -> mesh -> modes -> pictures);
- :mod:`~handarm.steps.mesh`: ``convergence`` (the mesh-convergence table);
- :mod:`~handarm.steps.calibrate`: ``calibrate``;
- :mod:`~handarm.steps.harmonic`: ``harmonic`` (X1-X4 responses, Tables 4 and 5);
- :mod:`~handarm.steps.glove`: ``glove model|fit|assess`` (the second paper);
- :mod:`~handarm.steps.measurement`: ``transmissibility``, ``oma`` (any measured files);
- :mod:`~handarm.steps.diagnose`: ``diagnose``, ``diagnose-table5``;
- :mod:`~handarm.steps.lab`: ``simulate``, ``oma-check``, ``diagnose-study`` (the side that knows a truth);
- :mod:`~handarm.steps.report`: ``report`` (``results/REPORT.md``).
"""
