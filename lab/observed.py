"""A model observed as the subjects were: OMA-ARMA on a variant's virtual-laboratory records.

The first paper's Table 5 OMA column is what OMA-ARMA found in the subjects' measured accelerations (its section
2.2), not natural frequencies a model computes. A model variant is compared with it on equal terms by measuring
the variant in the virtual laboratory (handle-driven, sensor noise, :func:`handarm.lab.experiment.measure`) and
running the same identification on its six response channels (:func:`handarm.analysis.measurement.oma.identify`,
the project's order rule). One record's identification depends on its random excitation and noise, so several
records (seeds) are observed and each is scored.

Assumptions, stated where they are made: the mean subject (the paper's model is of the mean anthropometry);
60 s per record (the paper does not give its record length); 40 dB sensor signal-to-noise ratio (the virtual
laboratory's default); modes in 2-500 Hz (the measured band of Table 5).
"""

from __future__ import annotations

import numpy as np

from handarm.analysis.measurement.oma import OMASettings, identify
from handarm.analysis.scoring import BAND_HZ
from handarm.fem.reduced_basis import F_BASIS_HZ
from handarm.fem.variant import Variant, variant_subject_model
from handarm.geometry.arm import STUDY_MESH_SIZE
from handarm.lab.dataset import check_lab_variant, variant_lab_arm
from handarm.lab.experiment import measure

#: Records observed per variant (their seeds), their length (s) and the sensors' signal-to-noise ratio (dB).
SEEDS = (1, 2, 3, 4, 5)
DURATION_S = 60.0
SNR_DB = 40.0


def observed_modes(v: Variant, subj, *, mesh_size: float = STUDY_MESH_SIZE, seeds=SEEDS,
                   duration_s: float = DURATION_S, snr_db: float = SNR_DB, f_modes: float = F_BASIS_HZ,
                   settings: OMASettings | None = None) -> list[list[float]]:
    """The OMA-ARMA modes (Hz, in the measured band) of one record per seed of the variant's arm for subject
    ``subj``; ``settings``: the identification's (default: ARMA, the order rule, the band's top as ``fmax``)."""
    check_lab_variant(v)
    settings = settings or OMASettings(method="arma", fmax=BAND_HZ[1])
    pr = variant_lab_arm(variant_subject_model(v, subj, mesh_size=mesh_size), v, f_modes=f_modes)
    out = []
    for seed in seeds:
        m = measure(pr, duration_s=duration_s, snr_db=snr_db, seed=seed, method="periodic")
        r = identify(np.column_stack([m.channels[c] for c in pr.outputs]), m.fs_hz, settings)
        out.append(sorted(float(x["frequency_hz"]) for x in r.modes
                          if BAND_HZ[0] <= x["frequency_hz"] <= BAND_HZ[1]))
    return out
