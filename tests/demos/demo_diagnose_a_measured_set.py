# # Diagnose a measured set
#
# This demo illustrates how to:
#
# - read a folder of measurement files (repetitions of one subject: handle and sensor accelerations),
# - estimate the transmissibility, its noise and the estimator's bias,
# - ask which physical effect the model lacks: fit the base model, try every candidate of the library, add the one
#   the evidence (BIC) asks for, and claim it only if what is left is noise,
# - report the error before and after.
#
# The model is the glove-hand-arm lumped model of the second paper (*Biodynamic modelling of the glove-arm system*,
# Ji), bare hand; the FE arm is diagnosed the same way (``handarm diagnose DATA --model fe``).
#
# ## Problem
#
# Someone measured three repetitions of a subject wearing a 40 g watch at the wrist and did not say so. Here the
# virtual laboratory plays that someone: it writes the measurement files and, in a separate file, what it did.
# The diagnosis is given the folder of measurements only.

import shutil
import tempfile
from pathlib import Path

from handarm.analysis.diagnosis import DiagnosisSettings
from handarm.analysis.diagnosis.session import diagnose_set
from handarm.lab.blind_study import Lab
from handarm.lab.effects import Effect

folder = Path(tempfile.mkdtemp(prefix="handarm_demo_"))
measurements = Lab("glove", duration_s=15.0).simulate_case(folder / "subject", [Effect("point_mass", "wrist", 0.04)],
                                                           seed=3)
print(sorted(p.name for p in measurements.iterdir()))

# ## Observe and solve
#
# ``diagnose_set`` reads the files, builds the model family and runs the loop: the base fit (stiffness and damping
# factors, sensor gain), then each candidate alone, the best three refitted jointly, the best one kept when it
# lowers BIC by more than 10, until the residual passes the noise test (F test at 1 %).

diagnosis, family = diagnose_set(measurements, "glove", settings=DiagnosisSettings(nperseg=4096), progress=False)

# ## Post-process
#
# The verdict, each step's evidence, and the relative transmissibility error before and after.

print(diagnosis.verdict)
for step in diagnosis.steps:
    verdict = "accepted" if step["accepted"] else "not enough evidence"
    print(f"  {step['candidate']}: delta BIC {step['delta_bic']:.0f} ({verdict})")
print(f"error before {100 * diagnosis.error_before['all']:.2f} %, after {100 * diagnosis.error_after['all']:.2f} % "
      f"(noise {100 * diagnosis.error_after['noise']:.2f} %)")

# ## Sanity check
#
# The claimed effect is the watch, at the wrist, with its mass; after it the model explains the data to the noise.

CLAIMED = [c["effect"] for c in diagnosis.claimed]
MASS_KG = diagnosis.claimed[0]["mass_kg"] if diagnosis.claimed else float("nan")
assert CLAIMED == ["point_mass@wrist"], diagnosis.verdict
assert abs(MASS_KG / 0.04 - 1) < 0.2
assert diagnosis.error_after["all_excess"] < 0.5 * diagnosis.error_before["all_excess"]
shutil.rmtree(folder)  # the demo's files were temporary
