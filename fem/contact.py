"""The hand-handle contact: the palm rests on the handle through compliant tissue instead of moving with it.

Why: the first paper drives the hand through a handle gripped with 30 N and pushed with 50 N (section 2.2). Between
the handle and the palm's bones lies the palm's soft tissue, which every lumped hand-arm model of the field puts
in as a spring: the second paper's bare-hand parameters (after Dong) link the palm skin to the palm with
``k8 = 5.7e4 N/m`` along z_h (Table 3; ``core/data/glove_arm_table3_identified_parameters.csv``), and ISO
10068:2012 Model 2 (Annex C) has its contact springs at 4.4e4-1.7e5 N/m along z_h and 4.9e3-1.8e4 N/m along y_h
(``k3``, ``k4``). A clamped palm (:mod:`handarm.fem.base_excitation`, grips ``held`` and ``free_y``) hides every
mode in which the body moves against the hand: with a compliant contact they show in the transmissibility.

The contact is a Winkler layer on the palm-contact edge between the handle and the arm (grip ``contact``), one
spring along z_h and one along y_h (the hand axes, :meth:`~handarm.geometry.layout.Layout.hand_axes`), each
normalised so that a rigid translation of the palm meets its **total stiffness** ``k`` (N/m). The handle moves
the springs' far ends, ``h`` per unit handle displacement along the drive, so the arm is loaded by
``K_c (h - u)``: its strain energy is ``(u - h)^T K_c (u - h) / 2``. In the FE model each spring is one more unit
region (:data:`CONTACT_REGIONS`; materials ``contact_z`` and ``contact_y``, documented ranges in
:data:`handarm.fem.materials.EXTRA_RANGES`), assembled by :func:`handarm.fem.support.winkler_data` like the
pelvis support, massless, and damped like the tissue (stiffness-proportional Rayleigh). Assumption: the tissue
is linear and uniform along the edge; the grip force only sets ``k`` (the fit finds it within the range).
"""

from __future__ import annotations

import numpy as np

from handarm.geometry.layout import Layout, Region

#: Contact region -> (material, hand axis its spring acts along).
CONTACT_REGIONS = {"handle_contact_z": ("contact_z", "z"), "handle_contact_y": ("contact_y", "y")}


def contact_regions(layout: Layout) -> dict[str, Region]:
    """The contact springs as regions (segment ``contact``) along the layout's palm-contact edge."""
    edge = np.asarray(layout.palm_edge, float)
    return {name: Region(name, mat, "contact", edge, 1.0) for name, (mat, _) in CONTACT_REGIONS.items()}


def contact_direction(layout: Layout, region: str) -> np.ndarray:
    """The unit vector (model coordinates) along which a contact region's spring acts."""
    return layout.hand_axes()[CONTACT_REGIONS[region][1]]


def handle_motion(model, direction) -> np.ndarray:
    """``h``: the springs' far ends per unit handle displacement along ``direction`` (full DOF vector)."""
    h = np.zeros(model.basis.N)
    palm = model.basis.get_dofs("palm_contact").flatten()
    comp = np.isin(palm, model.components[1]).astype(int)
    h[palm] = np.asarray(direction, float)[comp]
    return h


def contact_stiffness(model, params):
    """``K_c``: the contact springs' stiffness under ``params`` (sparse, full DOFs)."""
    unit = model.unit_matrices(params)
    E, _ = model.weights(params)
    idx = [model.region_names.index(r) for r in CONTACT_REGIONS]
    return unit.matrix(E[idx] @ unit.K_data[idx])
