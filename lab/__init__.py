"""The laboratory side: everything that knows a ground truth.

The virtual laboratory (:mod:`~handarm.lab.experiment`, :mod:`~handarm.lab.fe`, :mod:`~handarm.lab.lumped`, on the
exact discrete-time engine of :mod:`~handarm.lab.pole_residue`) simulates the first paper's experiment on a model
with effects the analysis is not told about (:mod:`~handarm.lab.effects`) and writes measurement files plus a
separate ground-truth file (:mod:`~handarm.lab.dataset`); :mod:`~handarm.lab.ambient` makes output-only records of
systems with known modes, and :mod:`~handarm.lab.observed` observes a model variant as the subjects were. The OMA
check (:mod:`~handarm.lab.oma_check`) and the blind diagnosis study (:mod:`~handarm.lab.blind_study`, scored by
:mod:`~handarm.lab.scoring`) score the blind side's answers against that truth.

Nothing on the blind side (:mod:`handarm.analysis`, :mod:`handarm.fem`, :mod:`handarm.geometry`) imports this
package; ``tests/test_architecture.py`` enforces the rule from the package structure.
"""
