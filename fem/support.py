"""The body's support: the pelvis edge on a compliant foundation instead of a clamp.

Why: the first paper clamps the pelvis edge in its shoulder-motion model (section 2.1.2), but its subjects were
held by nothing but their own body: they gripped the handle with 30 N and pushed it with 50 N (section 2.2, Fig.
2), the trunk resting on the legs (or a seat), not on a rigid ground. The lumped hand-arm models the paper cites
put their first natural frequencies at 2.2-4.6 Hz along z_h (its ref. 6, quoted in section 3.1), and Table 4 lists
a resonance at 2.3-3.9 Hz on every channel, which no clamped-pelvis model has. A Winkler foundation on the pelvis
edge is the simplest support that lets the body move as a whole: distributed springs along the model's x (fore-aft,
z_h with the elbow straight) and y (vertical), each normalised so that a rigid translation of the edge meets the
support's **total stiffness** ``k`` (N/m) in its direction. The vertical springs also resist rocking, with the
stiffness ``k_v L^2 / 12`` of springs spread over the (horizontal) edge's length ``L``.

Why two springs: a body resting on its legs or a seat is much stiffer in compression than in fore-aft shear. The
seated body's vertical apparent mass peaks near 4-6 Hz (Griffin, *Handbook of Human Vibration*, 1990, chapter 5;
the ISO 5982:2001 reference curves), its fore-aft apparent mass near 0.7 and 2.5 Hz (Fairley & Griffin, J.
Biomech. 23, 1990), and a standing body sways fore-aft at well below 1 Hz. Both springs start at the same value,
which is exactly the isotropic layer ``int u . v ds / L`` (``u . v = u_x v_x + u_y v_y``); the closed loop
(:mod:`handarm.analysis.fidelity.loop`) varies them together and apart.

In the FE model each spring is one more unit region (:data:`SUPPORT_REGIONS`, material :data:`SUPPORT_MATERIAL`):
its unit stiffness is the edge matrix ``int_pelvis (u . d)(v . d) ds / L`` and its unit mass is zero, so
``K = sum E_r K_r`` carries it with ``E = k`` and every tool that varies a region's modulus (calibration, the
reduced arm, studies) varies the support's stiffness too. Its documented range is in
:data:`handarm.fem.materials.EXTRA_RANGES`.
"""

from __future__ import annotations

import numpy as np
from skfem import BilinearForm, FacetBasis, asm

from handarm.geometry.layout import Layout, Region

#: The support's springs: region -> the unit vector (model coordinates) it acts along.
SUPPORT_REGIONS = {"pelvis_support_h": (1.0, 0.0), "pelvis_support_v": (0.0, 1.0)}
SUPPORT_MATERIAL = "support"


def support_regions(layout: Layout) -> dict[str, Region]:
    """The support's springs as regions (segment ``support``) along the layout's pelvis edge."""
    edge = np.asarray(layout.pelvis_edge, float)
    return {name: Region(name, SUPPORT_MATERIAL, "support", edge, 1.0) for name in SUPPORT_REGIONS}


def winkler_data(assembler, mesh, basis, boundary: str, direction) -> np.ndarray:
    """Unit stiffness of a Winkler layer on a named boundary, on the assembler's common pattern.

    ``int_edge (u . d)(v . d) ds / L``, a spring along the unit vector ``d``, ``L`` the edge's length: a rigid
    translation of the edge along the spring meets a stiffness of exactly 1 N/m, so the region's "modulus" is its
    total stiffness. Used by the pelvis support (module docstring) and the hand-handle contact
    (:mod:`handarm.fem.contact`).
    """
    facets = mesh.boundaries[boundary]
    fb = FacetBasis(mesh, basis.elem, facets=facets)
    d0, d1 = (float(x) for x in direction)
    form = BilinearForm(lambda u, v, w: (u[0] * d0 + u[1] * d1) * (v[0] * d0 + v[1] * d1))
    S = asm(form, fb).tocoo()
    ends = mesh.p[:, mesh.facets[:, facets]]
    length = float(np.linalg.norm(ends[:, 1] - ends[:, 0], axis=0).sum())
    pos = np.asarray(assembler.position[S.row, S.col]).ravel().astype(np.int64) - 1
    out = np.zeros(assembler.full.nnz)
    np.add.at(out, pos, S.data / length)
    return out
