"""The pipeline's steps: each reads its inputs, calls the library, and writes its files and markdown atomically.

One module per stage, in pipeline order; each step is one CLI subcommand (:mod:`handarm.cli`) and one ``make``
target:

- :mod:`~handarm.steps.mesh`: ``mesh`` (anthropometry -> gmsh mesh);
- :mod:`~handarm.steps.convergence`: ``convergence`` (the mesh-convergence table);
- :mod:`~handarm.steps.calibrate`: ``calibrate``;
- :mod:`~handarm.steps.modal`: ``modal``, ``images`` (modes -> pictures);
- :mod:`~handarm.steps.harmonic`: ``harmonic`` (X1-X4 responses, Tables 4 and 5);
- :mod:`~handarm.steps.biodynamics`: ``impedance``, ``power`` (driving point, absorbed power, weightings);
- :mod:`~handarm.steps.glove`: ``glove model|fit|assess`` (the second paper);
- :mod:`~handarm.steps.measurement`: ``transmissibility``, ``oma`` (any measured files);
- :mod:`~handarm.steps.diagnose`: ``diagnose``, ``diagnose-table5``;
- :mod:`~handarm.steps.fidelity`: ``fidelity`` (every variant scored against Tables 4 and 5);
- :mod:`~handarm.steps.fidelity_loop`: ``fidelity-loop`` (the closed loop's protocol, written out), its report in
  :mod:`~handarm.steps.fidelity_loop_report` and :mod:`~handarm.steps.fidelity_hypotheses_report`;
- :mod:`~handarm.steps.fidelity_observed`: ``fidelity-observed`` (variants observed through OMA-ARMA);
- :mod:`~handarm.steps.impedance_fit`: ``impedance-fit`` (the FE arm through the hand-handle interface on ISO 10068
  and Table 4, cross-validated; the ``biodynamic`` set);
- :mod:`~handarm.steps.lab`: ``simulate``, ``oma-check``, ``diagnose-study`` (the side that knows a truth);
- :mod:`~handarm.steps.study`: ``study`` (studies on dask);
- :mod:`~handarm.steps.deps`: ``deps`` (the make prerequisites of every command, from its imports);
- :mod:`~handarm.steps.report`: ``report`` (``results/REPORT.md``), its later sections in
  :mod:`~handarm.steps.report_sections`.
"""
