"""Fidelity: the model scored against the measured tables, and the closed loop that asks what it lacks.

- :mod:`~handarm.analysis.fidelity.tables`: where a model resonates, counted as the experiment counted, and its
  score against the first paper's Table 4 (ranges per location and axis) and Table 5 (both columns);
- :mod:`~handarm.analysis.fidelity.candidates`: the loop's candidate library (material, mass, damping, tissue,
  wobble, fingers), each with its documented range and prior;
- :mod:`~handarm.analysis.fidelity.loop`: the closed loop on one fit set (a greedy step per accepted candidate under
  the evidence rule), its log posterior and identifiability, and the splits (fit on one table, score on another);
- :mod:`~handarm.analysis.fidelity.protocol`: the loop's protocol over every split and starting structure, typed
  (``LoopSettings`` in, ``LoopResult`` out): the structure choice, the pooling of the leave-one-out folds, the
  in-sample scans and the hypotheses tested on what the loop leaves;
- :mod:`~handarm.analysis.fidelity.posture`: the posture hypothesis (elbow angles, chosen on two locations and
  scored on the third);
- :mod:`~handarm.analysis.fidelity.out_of_plane`: the out-of-plane (x_h) hypothesis, as an upper bound;
- :mod:`~handarm.analysis.fidelity.pooling`: the splits' held-out scores, pooled and by location;
- :mod:`~handarm.analysis.fidelity.hypotheses`: the hypotheses and in-sample scans run around the loop;
- :mod:`~handarm.analysis.fidelity.result`: the protocol's typed settings and result;
- :mod:`~handarm.analysis.fidelity.impedance`: the FE arm through the hand-handle interface, scored on ISO 10068's
  impedance and on Table 4; :mod:`~handarm.analysis.fidelity.population`: the population ISO 10068's curve is a
  mean over; :mod:`~handarm.analysis.fidelity.biodynamic`: its cross-validation and the set it ships.
"""
