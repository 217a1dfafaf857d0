# # The arm out of its plane
#
# This demo illustrates how to:
#
# - build a subject's arm and its out-of-plane motion on the same mesh (x_h bending and twisting, which the first
#   paper's 2D plane-stress model leaves out),
# - compute its modes with the shoulder fixed and free, and name what each moves,
# - compute the transmissibility along x_h from the handle to the wrist, elbow and shoulder sensors, and pick its
#   peaks as a measured curve's are picked.
#
# ## Problem
#
# The first paper (*Modal parameters of the human hand-arm using finite element and operational modal analysis*,
# Adewusi et al.) models the arm in the z_h-y_h plane. A real arm also bends along x_h (perpendicular to the palm)
# and twists about its long axis. ``handarm.fem.plate`` bends the same slab as a Reissner-Mindlin plate: the same
# regions, Young's moduli, densities and out-of-plane thicknesses, the grip holding the palm along x_h.

import numpy as np

from handarm.analysis.measurement.transmissibility import TransmissibilityCurve, resonances
from handarm.fem.harmonic import default_damping
from handarm.fem.materials import default_parameters
from handarm.fem.model import ArmModel
from handarm.fem.plate import PlateArm
from handarm.geometry.anthropometry import subject

model = ArmModel.of_subject(subject("mean"), mesh_size=0.02)
plate = PlateArm(model)
params = default_parameters()

# ## Assemble and solve
#
# The plate's region matrices are assembled once and recombined with the parameter set's moduli and densities,
# as the in-plane model's are; ``modes`` solves the eigenproblem and names each mode by the segment with the
# largest share of its kinetic energy, bending or twisting.

for condition in ("fixed_shoulder", "shoulder_motion"):
    modes = plate.modes(params, condition, 6)
    print(condition)
    for f, label in zip(modes.frequencies_hz, modes.labels):
        print(f"  {f:7.1f} Hz  {label}")

# ## Post-process
#
# The handle moves the grip along x_h; each sensor's acceleration over the handle's is the transmissibility the
# experiment would measure along x_h. Its peaks are picked by the rule that picks a measured curve's.

f = np.geomspace(2.0, 500.0, 2000)
T = plate.transmissibility(params, "fixed_shoulder", f, default_damping())
PEAKS = {loc: [round(r["frequency_hz"], 1) for r in resonances(TransmissibilityCurve(f, T[loc], np.ones(f.size), loc))]
         for loc in ("wrist", "elbow", "shoulder")}
print(PEAKS)

# ## Sanity check
#
# The plate is the same body as the in-plane arm: moved rigidly along x_h, it carries the in-plane model's mass
# (the sum over regions of density x area x thickness), and such a motion strains nothing.

units = plate.unit_matrices(params)
E, rho = model.weights(params)
w = np.zeros(plate.basis.N)
w[plate.basis.nodal_dofs[0]] = 1.0
w[plate.basis.facet_dofs[0]] = 1.0
MASS_KG = float(w @ (units.combine(E, rho)[1] @ w))
areas = model.region_areas()
TABLE_MASS_KG = sum(r * areas[n] * model.regions[n].thickness for n, r in zip(model.region_names, rho) if n in areas)
print(f"mass moved along x_h {MASS_KG:.3f} kg, regions' density x area x thickness {TABLE_MASS_KG:.3f} kg")
assert abs(MASS_KG / TABLE_MASS_KG - 1) < 1e-9
FIRST_FIXED_HZ = float(plate.modes(params, "fixed_shoulder", 1).frequencies_hz[0])
assert PEAKS["wrist"] and abs(PEAKS["wrist"][0] / FIRST_FIXED_HZ - 1) < 0.05
