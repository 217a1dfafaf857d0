"""The measurement side, blind to every model: the data format (:mod:`~handarm.analysis.measurement.format`),
H1 transmissibility (:mod:`~handarm.analysis.measurement.transmissibility`), OMA-ARMA
(:mod:`~handarm.analysis.measurement.oma`) and modes over repetitions and subjects
(:mod:`~handarm.analysis.measurement.modes`). Nothing here imports the FE code or the laboratory.
"""
