"""The measurement side, blind to every model: the data format with units per channel
(:mod:`~handarm.analysis.measurement.format`), which channels are responses
(:mod:`~handarm.analysis.measurement.channels`), H1 transmissibility
(:mod:`~handarm.analysis.measurement.transmissibility`), operational modal analysis of any structure
(:mod:`~handarm.analysis.measurement.oma`: band, decimation, order; estimators
:mod:`~handarm.analysis.measurement.arma` and :mod:`~handarm.analysis.measurement.ssi`; the shared
:mod:`~handarm.analysis.measurement.stability` rule) and modes over repetitions and subjects
(:mod:`~handarm.analysis.measurement.modes`), a set of files identified by every estimator
(:mod:`~handarm.analysis.measurement.batch`). Nothing here imports the FE code or the laboratory.
"""
