"""Inverse problems: model parameters from measurements. The FE arm's calibration to measured natural frequencies
(:mod:`~handarm.analysis.inverse.calibration`) and the glove-hand-arm model's identification from transmissibility
curves by particle swarm optimisation (:mod:`~handarm.analysis.inverse.glove_fit`).
"""
