"""Studies at scale: sensitivity, uncertainty and populations over the model's inputs, run on dask.distributed.

The flow, one owner per step: a study file (:mod:`.spec`) -> its design on the unit cube mapped through each
input's distribution (:mod:`.design`) -> the model's heavy part prepared once and scattered to every worker, each
sample a task (:mod:`.evaluators`, :mod:`.executor`) -> rows streamed to a resumable Parquet store (:mod:`.store`)
-> modes paired with the reference sample's by MAC (:mod:`.tracking`) -> bands and Sobol' indices
(:mod:`.analyse`) -> figures (:mod:`.plots`); :mod:`.run` ties them together. The step ``handarm study``
(:mod:`handarm.steps.study`) writes them.
"""
