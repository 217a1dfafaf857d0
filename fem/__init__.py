"""Finite elements and lumped models, from the layout's mesh to modes and responses.

The FE arm:

- :mod:`~handarm.fem.materials` (documented ranges, named parameter sets), :mod:`~handarm.fem.conditions` (the two
  boundary conditions), :mod:`~handarm.fem.model` (unit region matrices, sensors, loads), :mod:`~handarm.fem.system`
  (one linear second-order system type);
- :mod:`~handarm.fem.modal` (eigsh and what each mode is), :mod:`~handarm.fem.solutions` (one stored
  eigensolution per system, shared by every step and run), :mod:`~handarm.fem.harmonic` (Rayleigh damping, direct
  and modal FRFs), :mod:`~handarm.fem.base_excitation` (the handle moving the palm);
- the hand, body and sensors beyond the paper: :mod:`~handarm.fem.contact` (the palm on compliant tissue),
  :mod:`~handarm.fem.finger` (the fingers around the handle), :mod:`~handarm.fem.support` (the pelvis on a
  compliant foundation), :mod:`~handarm.fem.mount` (masses on springs coupled by receptance),
  :mod:`~handarm.fem.plate` (the slab's out-of-plane motion);
- the reduced arm: :mod:`~handarm.fem.reduced` (a fixed Ritz basis evaluating a modification),
  :mod:`~handarm.fem.reduced_basis` (its solved base model), :mod:`~handarm.fem.reduced_points` (its reading
  and loading off the sensor nodes), :mod:`~handarm.fem.reduced_modal` (natural frequencies on the basis);
- :mod:`~handarm.fem.driving_point` (impedance, apparent mass and absorbed power per region; a hysteretic loss
  per region), :mod:`~handarm.fem.quadratic` (a damped pencil's frequency sweep by one eigensolution),
  :mod:`~handarm.fem.hand_interface` (the skin, palm and finger tissue between handle and arm),
  :mod:`~handarm.fem.variant` (a model variant's file), :mod:`~handarm.fem.probes` (corresponding points between
  arms), :mod:`~handarm.fem.beam` (reference beam theory for verification).

The second paper's glove-hand-arm model: :mod:`~handarm.fem.lumped` (topology as data) and
:mod:`~handarm.fem.glove_arm`.
"""
