"""Model-discrepancy diagnosis: residual -> the effect the model lacks -> add it -> error before and after.

The measured quantity is the transmissibility (H1, :mod:`handarm.analysis.measurement.transmissibility`) of every
response channel over the repetitions of one measurement set; the model families
(:mod:`~handarm.analysis.diagnosis.family`) predict it. This package is family-agnostic and never reads a
ground-truth file: it sees measurements only.

Statistics
----------
- **Noise from the data.** Each record's H1 has the random error ``E|dT|^2 = |T|^2 (1 - g^2) / (n_d g^2)``
  (coherence g, n_d Welch averages; Bendat & Piersol, *Random Data*, 4th ed., sec. 9.2.4); averaged over the R
  records and divided by R for the mean curve. The repetitions are independent records, so their scatter
  ``sum_r |T_r - T_mean|^2 / (R (R - 1))`` (smoothed over ``2 w + 1`` bins) checks it: the larger of the two
  is used (scatter beyond noise, e.g. re-positioning between records, is then not mistaken for model error;
  the ratio is reported). Adjacent Welch bins are correlated (Hann window); the correlation of the repetition
  deviations across frequency gives an inflation factor ``kappa = 1 + 2 sum_l rho_l^2`` (lags 1..3), and every
  count of independent data is divided by it.
- **Estimator bias in the model.** H1 with a Hann window of ``n`` samples estimates ``H`` convolved with the
  window's spectral power ``|W(f)|^2`` (flat input spectrum; Bendat & Piersol sec. 11.5). Model curves are
  evaluated on a grid ``oversample`` times finer and convolved with that kernel before comparison, so sharp
  resonances are not mistaken for model error.
- **Residual test.** ``chi2 = sum |T_model - T_mean|^2 / var``; under "model + noise" the mean square
  ``chi2 / (N - k)`` follows an F distribution with ``((N - k) / kappa, N (R - 1) / kappa)`` degrees of
  freedom (N real data, k fitted parameters). The residual is *more than noise* when its p-value is below
  ``alpha`` (1 %). The same test is reported per channel and frequency band.
- **Evidence.** Candidates are ranked by the Bayesian information criterion
  ``BIC = chi2 / kappa + k ln(N / kappa)`` (Schwarz 1978); an effect is added only when it lowers BIC by more
  than 10 ("very strong" evidence, Kass & Raftery 1995), and the loop stops when none does or the residual
  passes the noise test.
- **Model accuracy.** A family may declare ``model_accuracy`` (relative): the FE family's reduced arm matches
  full FE solutions to about 1-2e-3 of the curve (``tests/test_diagnosis.py``, ``results/bench/diagnosis.json``),
  and ``(model_accuracy |T|)^2`` is added to the noise variance, so model-numerics error is not mistaken for a
  physical effect. The glove model is evaluated exactly (0).
- **Verdict.** Graded (:func:`~handarm.analysis.diagnosis.verdict.verdict`): "explained" when the residual after
  the accepted effects passes the noise test; "mostly explained" when the first accepted effects, each removing
  at least 10 % of the base model's error in excess of noise, remove the family's share of it together (the
  FE family's 0.8, the glove family's 0.5, set on blind studies): those are claimed and what is left is stated;
  else "unexplained" (the candidates and what they would have reduced are shown, nothing is attributed) or "no
  effect" when the base model's residual is noise.
- **Localisation.** Before the steps, the base model is fitted without each sensor location in turn
  (:mod:`~handarm.analysis.diagnosis.localise`): the residual is *at* a location when leaving it out brings the
  other channels to noise while its own fail; the first step then screens on the base fitted to the agreeing
  channels. A fault of the measurement's description (``orientation``) is named in the verdict as a bench check.
- **Stopping.** No step is taken when the base model's residual passes the noise test (a candidate could then
  only fit the model's own numerical error). The stepping ends when the residual passes the noise test, when no
  candidate has the evidence, or once later steps can no longer change the claims
  (:func:`~handarm.analysis.diagnosis.verdict.settled`); the report says which.

Where each part lives
---------------------
- :mod:`~handarm.analysis.diagnosis.observation`: the measured quantity, its noise, the window bias, the tests;
- :mod:`~handarm.analysis.diagnosis.family`: what a diagnosis fits (:class:`Family`, :class:`Candidate`);
  the FE family in :mod:`~handarm.analysis.diagnosis.fe_family`, the glove-hand-arm family in
  :mod:`~handarm.analysis.diagnosis.glove_family`;
- :mod:`~handarm.analysis.diagnosis.loop`: the fits and the evidence, step by step (:func:`diagnose`), in this
  process or in forked workers;
- :mod:`~handarm.analysis.diagnosis.localise`: where the base model's residual is (leave one location out);
- :mod:`~handarm.analysis.diagnosis.verdict`: the graded verdict and the rule that ends the stepping;
- :mod:`~handarm.analysis.diagnosis.frequencies`: the same loop on published frequency lists;
- :mod:`~handarm.analysis.diagnosis.summary`: the result as a JSON-ready summary;
- :mod:`~handarm.analysis.diagnosis.next_step`: what a diagnosis that stops short asks for next;
- :mod:`~handarm.analysis.diagnosis.session`: a measured set diagnosed end to end (files -> family -> loop).
"""

from handarm.analysis.diagnosis.family import Candidate, Family
from handarm.analysis.diagnosis.frequencies import FrequencyDiagnosis, diagnose_frequencies
from handarm.analysis.diagnosis.loop import Diagnosis, DiagnosisSettings, diagnose
from handarm.analysis.diagnosis.observation import Observation, observe

__all__ = ["Candidate", "Diagnosis", "DiagnosisSettings", "Family", "FrequencyDiagnosis", "Observation",
           "diagnose", "diagnose_frequencies", "observe"]
