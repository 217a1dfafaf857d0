"""The blind side: what a user does with a model and with measurements, without any ground truth.

- :mod:`~handarm.analysis.measurement`: measured files, transmissibility, OMA-ARMA and SSI-cov (imports no model code);
- :mod:`~handarm.analysis.resonances`: peaks, half-power damping and the one matching metric;
- :mod:`~handarm.analysis.scoring`: the one honest score (recall, precision, chance level, shifted chance level);
- :mod:`~handarm.analysis.weighting`: ISO 5349-1 Wh;
- :mod:`~handarm.analysis.harmonic`: the FE arm's responses at X1-X4 and their resonances;
- :mod:`~handarm.analysis.biodynamics`: driving-point impedance against a reference, one-third octaves, absorbed
  power's derived weightings and daily exposure;
- :mod:`~handarm.analysis.inverse`: calibration and the glove-hand-arm identification;
- :mod:`~handarm.analysis.fidelity`: the model against the measured tables, and the closed loop on them;
- :mod:`~handarm.analysis.diagnosis`: residual -> the effect a model lacks;
- :mod:`~handarm.analysis.study`: sensitivity, uncertainty and population studies on dask.distributed;
- :mod:`~handarm.analysis.plots` and :mod:`~handarm.analysis.render`: figures and mode-shape images.
"""
