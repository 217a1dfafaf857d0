# # Modes of a subject's arm
#
# This demo illustrates how to:
#
# - build the 2D hand-arm-trunk model of one person from a few body measurements (the first paper's Table 1 keys),
# - mesh it with gmsh and assemble its plane-stress matrices once,
# - compute its first modes with the shoulder fixed and with the shoulder free to move with the trunk,
# - read what each mode is (which segment moves, along which axis, where it deforms).
#
# It follows *Modal parameters of the human hand-arm using finite element and operational modal analysis*
# (Adewusi, Thomas, Vu & Li), section 3.1 and Table 3.
#
# ## Problem
#
# A subject with a longer forearm and upper arm than the mean of Table 1; every other measurement is the mean.
# Measurements are in SI units (m, kg).

from handarm.fem.conditions import CONDITIONS
from handarm.fem.materials import default_parameters
from handarm.fem.modal import describe_modes, modal_analysis
from handarm.fem.model import ArmModel
from handarm.geometry.anthropometry import subject
from handarm.geometry.layout import build_layout

person = subject("mean").replace(name="demo subject", forearm_length=0.28, upper_arm_length=0.30)

# ## Geometry and mesh
#
# The layout turns the measurements into named regions (cortical and trabecular bone inside muscle/tissue, joint
# bands, the trunk block) and sensor points X1-X4; gmsh meshes it. A coarse 15 mm mesh keeps the demo fast (the
# pipeline uses 6 mm; ``results/verification/mesh_convergence.md`` shows what that changes).

layout = build_layout(person, elbow_angle_deg=180.0)
model = ArmModel.of_layout(layout, mesh_size=0.015)
print(f"{len(model.region_names)} regions, {model.basis.N} DOFs")

# ## Assemble
#
# The unit region matrices were assembled when the model was built; a parameter set (Table 2's lower bone modulus
# and higher density, as the paper did) only recombines them, ``K = sum E_r K_r``, ``M = sum rho_r M_r``.

params = default_parameters()

# ## Solve
#
# Ten modes per boundary condition by shift-invert Lanczos (``eigsh``).

modes = {c: modal_analysis(model.system(params, c), 10) for c in CONDITIONS}

# ## Post-process
#
# Each mode's kinetic-energy shares name the segment that moves, the dominant axis, and whether the arm moves as a
# rigid body rotating about the shoulder.

descriptions = {c: describe_modes(model, params, c, modes[c]) for c in CONDITIONS}
for c in CONDITIONS:
    print(c)
    for k, (f, d) in enumerate(zip(modes[c].frequencies_hz, descriptions[c]), 1):
        print(f"  mode {k:2d}: {f:7.1f} Hz  {d.remark}")

# ## Sanity check
#
# Clamping the trunk restricts the admissible motions, so no fixed-shoulder frequency lies below the same-index
# shoulder-motion one; mode 1 is the rigid rotation about the shoulder in both conditions (paper, Table 3); and a
# z_h mode near 12 Hz appears only when the shoulder can move (the paper's main finding, section 3.1).

assert all(ff >= fm * (1 - 1e-9) for ff, fm in zip(modes["fixed_shoulder"].frequencies_hz,
                                                    modes["shoulder_motion"].frequencies_hz))
assert all(descriptions[c][0].rigid_rotation for c in CONDITIONS)
sway = [f for f, d in zip(modes["shoulder_motion"].frequencies_hz, descriptions["shoulder_motion"])
        if d.axis == "z_h" and 8.0 <= f <= 18.0]
assert sway and not [f for f, d in zip(modes["fixed_shoulder"].frequencies_hz, descriptions["fixed_shoulder"])
                     if d.axis == "z_h" and f < 20.0]
FIRST_MODE_HZ = {c: float(modes[c].frequencies_hz[0]) for c in CONDITIONS}
SWAY_MODE_HZ = float(sway[0])
print(f"first mode: {FIRST_MODE_HZ}; z_h sway with shoulder motion: {SWAY_MODE_HZ:.1f} Hz")
