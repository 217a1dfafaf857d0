"""A sensor on a mount with mass (:mod:`handarm.fem.mount`): the reduced arm's receptance coupling against the
virtual laboratory's augmented FE system, and the two limits of the form (massless = strap filter, rigid = point
mass)."""

from __future__ import annotations

import numpy as np
import pytest

from handarm.fem.mount import Mount

F = np.linspace(20.0, 400.0, 300)


@pytest.fixture(scope="module")
def arm(arm_model, params):
    from handarm.fem.harmonic import default_damping
    from handarm.fem.reduced import ReducedArm
    from handarm.fem.reduced_basis import BasisData

    return ReducedArm(BasisData(arm_model, params, "shoulder_motion", f_basis=1200.0), default_damping())


def _peak_error(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_mount_in_the_reduced_arm_is_the_augmented_fe_system(arm, arm_model, params):
    """25 g on a 150 Hz, 8 % mount at the elbow: the receptance-coupled reduced arm against the lab's FE arm with
    the mount's two DOFs (an independent route: modes of the augmented system, non-proportional dashpot)."""
    from handarm.fem.reduced import Modification
    from handarm.lab.effects import Effect
    from handarm.lab.fe import fe_base_model

    mount = Mount(0.025, 150.0, 0.08)
    lab = fe_base_model(arm_model, params, effects=[Effect("mount", "elbow", 0.025, f_hz=150.0, zeta=0.08)],
                        f_modes=1200.0).frf(F)
    red = arm.transmissibility(Modification(mounts={"elbow": mount}), F)
    bare = arm.transmissibility(Modification(), F)
    assert _peak_error(red, lab) < 1e-3  # 1.1e-4 measured (15 mm mesh)
    # the mount matters far beyond that tolerance: the elbow channels change by a sizeable share of their peak
    elbow = [i for i, ch in enumerate(arm.outputs) if ch.startswith("elbow.")]
    assert _peak_error(bare[:, elbow], lab[:, elbow]) > 0.1


def test_a_massless_mount_is_the_strap_filter_and_a_rigid_one_a_point_mass(arm):
    from handarm.fem.reduced import Modification
    from handarm.fem.system import Rayleigh

    bare = arm.transmissibility(Modification(), F)
    light = arm.transmissibility(Modification(mounts={"wrist": Mount(1e-7, 120.0, 0.1)}), F)
    strap = bare.copy()
    wrist = [i for i, ch in enumerate(arm.outputs) if ch.startswith("wrist.")]
    strap[:, wrist] *= Mount(1.0, 120.0, 0.1).transmissibility(F)[:, None]
    assert _peak_error(light, strap) < 1e-5
    # a point mass in the pencil takes Rayleigh's mass-proportional damping, the mount's mass only its dashpot:
    # compare them with stiffness-proportional damping alone
    d = Rayleigh(0.0, arm.damping.beta)
    rigid = arm.transmissibility(Modification(mounts={"shoulder": Mount(0.05, 1e5, 0.0)}, damping=d), F)
    mass = arm.transmissibility(Modification(masses={"shoulder": 0.05}, damping=d), F)
    assert _peak_error(rigid, mass) < 1e-5


def test_mount_rejects_unphysical_values_by_name():
    from handarm.core.errors import ParameterError

    with pytest.raises(ParameterError, match="mount.f_hz"):
        Mount(0.01, 0.0, 0.1)
    with pytest.raises(ParameterError, match="mount.mass_kg"):
        Mount(-0.01, 100.0, 0.1)


def _clamped_frequencies(model, K, M, n: int) -> np.ndarray:
    from handarm.fem.modal import modal_analysis
    from handarm.fem.system import LinearSystem

    free = np.setdiff1d(model.free_dofs("shoulder_motion"), model.basis.get_dofs("palm_contact").flatten())
    return modal_analysis(LinearSystem(M=M[free][:, free].tocsc(), K=K[free][:, free].tocsc()), n).frequencies_hz


def test_a_mass_anywhere_on_the_forearm_matches_the_full_fe_model(arm, arm_model, params):
    """80 g at 37 % of the forearm (between two stations of the basis): the reduced arm's natural frequencies
    against a full FE eigensolution with the consistent point mass ``m P^T P`` there."""
    import scipy.sparse as sp

    from handarm.fem.reduced import Modification, ReducedArm
    from handarm.geometry.segments import segment_points

    arm = ReducedArm(arm.data, arm.damping, segments=("forearm",))
    K, M = arm_model.matrices(params)
    P = sp.csr_matrix(arm_model.basis.probes(segment_points(arm_model.layout, "forearm", [0.37]).T))
    n = 12
    full = _clamped_frequencies(arm_model, K, M + 0.08 * (P.T @ P), n)
    red = arm.modes(Modification(segment_masses=(("forearm", 0.37, 0.08),)))[0][:n]
    bare = _clamped_frequencies(arm_model, K, M, n)
    np.testing.assert_allclose(red, full, rtol=3e-4)  # 2.5e-5 measured
    assert np.max(np.abs(full / bare - 1)) > 0.01  # the mass moves some mode by far more than that tolerance


def test_a_mount_on_a_segment_is_the_fe_arm_with_a_sprung_mass_there(arm, arm_model, params):
    """300 g on a 60 Hz, 15 % spring at 60 % of the forearm (soft tissue wobbling on the bone): the reduced arm's
    receptance coupling at a point between two stations against a direct frequency-domain solve of the FE arm
    with the mass's two DOFs on springs and a dashpot to the point's interpolated motion (an independent route);
    in the limits, a massless one changes nothing and a rigid one is the same point mass in the pencil."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from handarm.fem.base_excitation import palm_partition
    from handarm.fem.reduced import Modification, ReducedArm
    from handarm.fem.system import Rayleigh
    from handarm.geometry.segments import segment_points
    from handarm.geometry.sensors import CHANNEL_PROBES

    arm = ReducedArm(arm.data, arm.damping, segments=("forearm",))
    mount, f = Mount(0.3, 60.0, 0.15), np.geomspace(20.0, 400.0, 16)
    red = arm.transmissibility(Modification(segment_mounts=(("forearm", 0.6, mount),)), f)
    K, M = arm_model.matrices(params)
    P = sp.csr_matrix(arm_model.basis.probes(segment_points(arm_model.layout, "forearm", [0.6]).T))
    n, k, d = K.shape[0], mount.stiffness, arm.damping
    spring = sp.bmat([[P.T @ P, -P.T], [-P, sp.eye(2)]])  # strains by the mass's motion less the point's
    grow = lambda A: sp.block_diag([A, sp.csr_matrix((2, 2))])  # noqa: E731
    Ka, Ma = grow(K) + k * spring, sp.block_diag([M, mount.mass_kg * sp.eye(2)])
    Ca = grow(d.alpha * M + d.beta * K) + mount.dashpot * spring
    part = palm_partition(arm_model, "shoulder_motion")
    free = np.r_[part.free, n, n + 1]
    rows = np.searchsorted(part.free, [arm_model.sensor_dofs[p][c] for p, c in CHANNEL_PROBES.values()])
    (Kf, Kb), (Cf, Cb), (Mf, Mb) = ((A.tocsr()[free][:, free].tocsc(), A.tocsr()[free][:, part.palm] @ part.r)
                                    for A in (Ka, Ca, Ma))
    full = [spla.spsolve(Kf + 1j * w * Cf - w**2 * Mf, -(Kb + 1j * w * Cb - w**2 * Mb))[rows] for w in 2 * np.pi * f]
    assert _peak_error(red, np.array(full)) < 2e-3  # 1.9e-4 measured
    bare = arm.transmissibility(Modification(), f)
    assert _peak_error(bare, np.array(full)) > 0.05  # 0.39: the tissue matters far beyond that tolerance
    light = arm.transmissibility(Modification(segment_mounts=(("forearm", 0.6, Mount(1e-7, 60.0, 0.15)),)), f)
    assert _peak_error(light, bare) < 1e-6
    b = Modification(damping=Rayleigh(0.0, d.beta))  # a mount's mass takes no mass-proportional damping
    rigid = arm.transmissibility(Modification(segment_mounts=(("forearm", 0.6, Mount(0.3, 1e5, 0.0)),),
                                              damping=b.damping), f)
    mass = arm.transmissibility(Modification(segment_masses=(("forearm", 0.6, 0.3),), damping=b.damping), f)
    assert _peak_error(rigid, mass) < 1e-5


def test_a_wobbling_share_of_a_segments_muscle_keeps_the_arms_mass(arm, arm_model, params):
    """``wobble@forearm``: a quarter of the forearm's muscle leaves the muscle for a sprung mass at mid-segment, so
    the arm's mass (a rigid translation's, full FE matrices of the variant's parameters, plus the sprung mass) is
    the base model's; an arm without the forearm's station vectors has no such candidate."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.fem.reduced import Modification, ReducedArm

    seg = ReducedArm(arm.data, arm.damping, segments=("forearm",))
    kg = lc.muscle_kg(seg)
    assert set(kg) == {"forearm"} and not lc.muscle_kg(arm)
    lib = {c.name: c for c in lc.candidates(seg.regions, seg.E0, kg)}
    c = lib["wobble@forearm"]
    mod = c.apply(Modification(), 40.0)
    ((where, at, mount),) = mod.segment_mounts
    assert (where, at, mount.f_hz, mount.zeta) == ("forearm", lc.WOBBLE_AT, 40.0, lc.WOBBLE_ZETA)
    assert mount.mass_kg == pytest.approx(lc.WOBBLE_SHARE * kg["forearm"]) and 0.05 < mount.mass_kg < 0.5
    ex = np.zeros(arm_model.basis.N)
    ex[arm_model.components[0]] = 1.0
    base = ex @ (arm_model.matrices(params)[1] @ ex)
    moved = ex @ (arm_model.matrices(seg.scaled_parameters({}, rho_factor=mod.rho_factor))[1] @ ex)
    assert moved + mount.mass_kg == pytest.approx(base, rel=1e-10) and moved < base - 0.05
    assert not any(x.kind == "wobble" for x in lc.candidates(arm.regions, arm.E0, lc.muscle_kg(arm)))


def test_segment_positions_run_from_the_distal_joint():
    from handarm.geometry.anthropometry import subject
    from handarm.geometry.layout import build_layout
    from handarm.geometry.segments import from_nearest_joint, segment_axis

    lay = build_layout(subject("mean"))
    a, b = segment_axis(lay, "forearm")
    assert a[0] > b[0]  # distal end (wrist) towards the hand, +x in the extended arm
    assert abs(np.linalg.norm(b - a) - subject("mean").forearm_length) < 0.08
    assert from_nearest_joint(lay, "forearm", 0.2)[0] == "wrist"
    joint, d = from_nearest_joint(lay, "upper_arm", 0.9)
    assert joint == "shoulder" and abs(d - 0.1 * np.linalg.norm(np.subtract(*segment_axis(lay, "upper_arm")))) < 1e-12


def test_the_loops_sensor_mount_adds_the_measuring_chains_resonance_at_its_location(arm):
    """``sensor_mount@wrist`` at 180 Hz: the sensor's mass (the prior centre of the strapped-sensor range) on the
    tissue; the wrist channels gain a resonance near 180 Hz that the bare arm does not have; elsewhere the
    curves barely move."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.analysis.fidelity import loop as fl
    from handarm.fem.reduced import Modification

    c = next(c for c in lc.candidates(arm.regions, arm.E0) if c.name == "sensor_mount@wrist")
    mod = c.apply(Modification(), 180.0)
    assert mod.mounts["wrist"].mass_kg == pytest.approx(np.sqrt(np.prod(lc.SENSOR_MASS_KG)))
    bare, mounted = fl.model_rows(arm, Modification()), fl.model_rows(arm, mod)
    new = [f for ch in ("wrist.z", "wrist.y") for f in mounted[ch] if min(abs(np.subtract(bare[ch], f))) > 5]
    assert any(abs(f / 180.0 - 1) < 0.15 for f in new), (bare, mounted)
    # elsewhere only the 9.5 g reaction on the wrist acts: the curves move by a few % of their peak at most
    others = [i for i, ch in enumerate(arm.outputs) if not ch.startswith("wrist.")]
    T0, T1 = (arm.transmissibility(m, F)[:, others] for m in (Modification(), mod))
    assert _peak_error(T1, T0) < 0.05


def test_the_tissue_under_the_strap_loads_the_arm_where_the_sensor_alone_does_not(arm):
    """``tissue@elbow`` at 40 Hz: 0.15 kg of soft tissue wobbling on the bone with the sensor on it. The elbow
    channels read the tissue; unlike the 9.5 g sensor mount at the same frequency, the tissue's reaction moves the
    other locations' curves by more than a few % of their peak; a sensor mount and the tissue at one location share
    its one support (the later replaces the earlier), and the loop's cache tells them apart."""
    from handarm.analysis.fidelity import candidates as lc
    from handarm.analysis.fidelity import loop as fl
    from handarm.fem.reduced import Modification

    lib = {c.name: c for c in lc.candidates(arm.regions, arm.E0)}
    tissue, sensor = lib["tissue@elbow"], lib["sensor_mount@elbow"]
    mod = tissue.apply(Modification(), 40.0)
    assert mod.mounts["elbow"].mass_kg == lc.TISSUE_MASS_KG and mod.mounts["elbow"].zeta == lc.TISSUE_ZETA
    assert tissue.apply(sensor.apply(Modification(), 40.0), 40.0).mounts == mod.mounts
    others = [i for i, ch in enumerate(arm.outputs) if not ch.startswith("elbow.")]
    T0, T_t, T_s = (arm.transmissibility(m, F)[:, others] for m in (Modification(), mod, sensor.apply(
        Modification(), 40.0)))
    assert _peak_error(T_t, T0) > 0.05 > _peak_error(T_s, T0)
    cache: dict = {}
    a, b = fl.cached_rows(arm, mod, cache), fl.cached_rows(arm, sensor.apply(Modification(), 40.0), cache)
    assert len(cache) == 2 and a != b


def test_the_labs_two_mass_path_is_newtons_law_with_rubber_springs():
    """The lab's form-mismatched excitation path (:func:`handarm.lab.pole_residue.chain`) against the two-mass
    equations with complex (hysteretic) stiffness solved directly at each frequency; its massless-sleeve limit is
    two hysteretic oscillators, which differ from the library's viscous ones above resonance (1/f^2 against 1/f)."""
    from handarm.fem.lumped import mount_transmissibility
    from handarm.lab.pole_residue import chain, oscillator

    f = np.linspace(2.0, 600.0, 400)
    f0, ratio, zeta, mu = 150.0, 1.6, 0.1, 0.5
    m1, m2 = 1.0, mu
    k1, k2 = m1 * (2 * np.pi * f0) ** 2 * (1 + 2j * zeta), m2 * (2 * np.pi * f0 * ratio) ** 2 * (1 + 2j * zeta)
    direct = []
    for w in 2 * np.pi * f:
        A = np.array([[k1 + k2 - m1 * w**2, -k2], [-k2, k2 - m2 * w**2]])
        direct.append(np.linalg.solve(A, [k1, 0.0])[1])
    np.testing.assert_allclose(chain(f, f0, ratio, zeta, mu), direct, rtol=1e-9)
    one = lambda f0_: (2 * np.pi * f0_) ** 2 * (1 + 2j * zeta) / (  # noqa: E731
        (2 * np.pi * f0_) ** 2 * (1 + 2j * zeta) - (2 * np.pi * f) ** 2)
    np.testing.assert_allclose(chain(f, f0, ratio, zeta, 0.0), one(f0) * one(f0 * ratio), rtol=1e-9)
    np.testing.assert_allclose(oscillator(f0, zeta).frf(f)[:, 0], mount_transmissibility(f, f0, zeta), rtol=1e-12)
    # above resonance the rubber path falls faster than the viscous oscillator of the same loss
    hi = f > 3 * f0 * ratio
    assert np.all(np.abs(chain(f, f0, ratio, zeta, 0.0))[hi] <
                  np.abs(mount_transmissibility(f, f0, zeta) * mount_transmissibility(f, f0 * ratio, zeta))[hi])
