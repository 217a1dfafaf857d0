"""Virtual laboratory: simulates the paper's experiment (section 2.2) on any model handarm builds.

The handle is driven by band-limited random acceleration (2.5-2500 Hz, 5.25 m/s^2 rms, fs = 6400 Hz, as in the
paper); the sensors' accelerations follow from the model's base-excitation transfer functions written in
pole-residue form, ``H(s) = D + sum_k R_k / (s - mu_k)``:

- **FE arm** (:func:`fe_base_model`): enforced motion of the palm contact edge (z_h = handle motion, y_h = 0, the
  hand clamped in the handle). With constraint modes ``Psi = -K_FF^-1 K_Fb r`` the relative motion obeys
  ``M_FF y'' + C_FF y' + K_FF y = -(M_FF Psi + M_Fb r)(a + alpha v)`` for Rayleigh damping (the beta term
  cancels since ``K_FF Psi + K_Fb r = 0``); each mode's acceleration is ``-Gamma_k s (s + alpha) /
  (s^2 + 2 zeta w s + w^2)`` times the handle acceleration, and the sensor reads ``Psi + sum phi_k (...)``.
  Modes up to ``f_modes`` (default 1500 Hz) are kept; the analysis band is below 600 Hz.
- **lumped glove-arm model** (:func:`lumped_base_model`): its state-space eigenvectors give the poles and residues
  directly (non-proportional damping included).

Discrete-time recursion: each first-order section ``r / (s - mu)`` is discretised *exactly* for an input that is
linear between samples (first-order hold), ``x[n+1] = e^{mu T} x[n] + r (g0 u[n] + g1 u[n+1])``, and run with
``scipy.signal.lfilter``. The discrete poles are exactly ``e^{mu T}``, so frequencies and damping seen by OMA carry
no discretisation error; magnitudes differ from the continuous transfer function only by the hold, by at most
``1 - sinc^2(f T)``: 0.1 % at 100 Hz, 2 % at 500 Hz at 6400 Hz sampling.

Effects the analysis model may lack (:class:`Effect`): ``point_mass`` (kg at a sensor location), ``spring``
(``value`` N/m between ``location`` and ``to``, or to ground when ``to`` is empty, on both axes), ``dashpot``
(``value`` N s/m, the same ends: non-proportional damping, see :func:`fe_base_model`), ``region`` (factor on one
region's modulus or density), ``strap`` (the sensor on a compliant mount: a base-excited oscillator of frequency
``f_hz`` and damping ``zeta`` between the skin and the accelerometer), ``damping`` (an added constant loss factor
``value`` = eta on every mode, zeta_k += eta / 2: hysteretic tissue damping instead of pure Rayleigh),
``misaligned`` (the accelerometer at a location rotated by ``value`` degrees in the y_h-z_h plane: its channels
mix), ``absorber`` (lumped models only: a mass ``value`` kg on a spring-dashpot of natural frequency ``f_hz`` and
damping ``zeta`` attached at a DOF, e.g. a loose tool part or a vibrating strap buckle), ``glove`` (lumped only: the
Air1 glove's elements, stiffness and damping times ``value``). The effects applied are written to a separate
ground-truth file, never read by analysis code.

Two ways to run the recursion: ``method="recursion"`` (above; any input) and ``method="periodic"``: the handle
signal built by :func:`handle_signal` is periodic over the record and band-limited, so the steady-state periodic
response is exactly ``irfft(H(f_k) U_k)``: no hold error at all (used where transmissibility magnitudes matter,
as in the diagnosis study).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal as ss
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from handarm.analysis.measurement import Measurement, write
from handarm.errors import ParameterError
from handarm.fem.reduced import CHANNEL_PROBES, LOCATION_PROBES  # sensor channel / location -> FE probe
from handarm.io import write_json

FS = 6400.0
BAND = (2.5, 2500.0)
RMS = 5.25
EFFECT_KINDS = ("point_mass", "spring", "dashpot", "region", "strap", "damping", "misaligned", "absorber", "glove")


@dataclass(frozen=True)
class Effect:
    """A physical effect added to the simulated experiment; see the module docstring for the kinds."""

    kind: str
    location: str = ""
    value: float = 0.0
    region: str = ""
    property: str = "E"
    f_hz: float = 0.0
    zeta: float = 0.0
    to: str = ""  # spring / dashpot: the other end ("" = ground)

    def __post_init__(self) -> None:
        if self.kind not in EFFECT_KINDS:
            raise ParameterError("effect.kind", f"unknown effect {self.kind!r}; known: {EFFECT_KINDS}")
        if self.kind in ("spring", "dashpot") and not (np.isfinite(self.value) and self.value > 0):
            raise ParameterError("effect.value", f"a {self.kind} needs a positive finite coefficient, "
                                 f"got {self.value!r}")
        if self.to and self.to == self.location:
            raise ParameterError("effect.to", f"both ends of the {self.kind} are at {self.location!r}")


@dataclass(frozen=True)
class PoleResidue:
    """``H(s) = D + sum_k R[k] / (s - mu[k])`` per output (poles with both signs of Im are included)."""

    mu: np.ndarray
    R: np.ndarray  # (K, n_out)
    D: np.ndarray  # (n_out,)
    outputs: tuple[str, ...]
    #: quasi-static residual of the truncated modes (FE): adds ``-S s (s + alpha) / (1 + beta s)``; improper, so
    #: only the frequency-domain (periodic) simulation uses it.
    S: np.ndarray | None = None
    alpha: float = 0.0
    beta: float = 0.0
    #: the same residual for the forces of discrete dashpots on the quasi-static motion: ``-Sv s / (1 + beta s)``
    Sv: np.ndarray | None = None

    def frf(self, f_hz, *, residual: bool = True) -> np.ndarray:
        s = 2j * np.pi * np.asarray(f_hz, float)[:, None]
        H = self.D[None, :] + (1 / (s - self.mu[None, :])) @ self.R
        if residual and self.S is not None:
            H = H - self.S[None, :] * s * (s + self.alpha) / (1 + self.beta * s)
        if residual and self.Sv is not None:
            H = H - self.Sv[None, :] * s / (1 + self.beta * s)
        return H


def fe_base_model(model, params, condition: str = "shoulder_motion", damping=None, effects=(),
                  f_modes: float = 1500.0) -> PoleResidue:
    """Pole-residue base-excitation model of the FE arm (handle acceleration -> sensor absolute accelerations).

    Rayleigh damping (plus an optional loss factor) keeps the modes uncoupled: closed-form residues per mode.
    Discrete dashpots (``Effect("dashpot", ...)``) make the damping non-proportional: the kept modes, augmented
    with the dashpots' static attachment vectors, are then coupled in a first-order state space
    (:func:`_nonproportional`; within 3e-6 of direct complex solves in the tests).
    """
    from handarm.fem.harmonic import default_damping
    from handarm.fem.modal import modes_up_to
    from handarm.fem.system import LinearSystem

    damping = damping or default_damping()
    eta = sum(e.value for e in effects if e.kind == "damping")
    for e in effects:
        if e.kind == "region":
            if e.region not in model.regions:
                raise ParameterError("effect.region", f"unknown region {e.region!r}")
            base = params.material_of(e.region, model.regions[e.region]["material"])
            new = dataclasses.replace(base, **{e.property: getattr(base, e.property) * e.value})
            params = dataclasses.replace(params, overrides={**params.overrides, e.region: new},
                                         allow_out_of_range=True)
    K, M = model.matrices(params)
    K, M = K.tolil(), M.tolil()
    Cx = sp.lil_matrix(K.shape)  # discrete dashpots (non-proportional damping)
    for e in effects:
        if e.kind == "point_mass":
            for dof in model.sensor_dofs[_probe(e.location)]:
                M[dof, dof] += e.value
        elif e.kind in ("spring", "dashpot"):
            target = K if e.kind == "spring" else Cx
            a = model.sensor_dofs[_probe(e.location)]
            b = model.sensor_dofs[_probe(e.to)] if e.to else [None] * len(a)
            for da, db in zip(a, b):  # one element per axis: +v on the diagonal, -v between the ends
                target[da, da] += e.value
                if db is not None:
                    target[db, db] += e.value
                    target[da, db] -= e.value
                    target[db, da] -= e.value
    K, M, Cx = K.tocsr(), M.tocsr(), Cx.tocsr()
    palm = model.basis.get_dofs("palm_contact").flatten()
    free = np.setdiff1d(model.free_dofs(condition), palm)
    r = np.zeros(palm.size)
    r[np.isin(palm, model.components[0])] = 1.0  # z_h moves with the handle, y_h held
    KFF, MFF = K[free][:, free].tocsc(), M[free][:, free].tocsc()
    lu = spla.splu(KFF)
    psi = -lu.solve(K[free][:, palm] @ r)
    L = MFF @ psi + M[free][:, palm] @ r
    modes = modes_up_to(LinearSystem(M=MFF, K=KFF), f_modes)
    CFF = Cx[free][:, free]
    if Cx.nnz:
        modes = _with_attachments(modes, KFF, MFF, lu, CFF)
    index = -np.ones(model.basis.N, int)
    index[free] = np.arange(free.size)
    rows = []
    for ch in CHANNEL_PROBES:
        probe, comp = CHANNEL_PROBES[ch]
        rows.append(index[model.sensor_dofs[probe][comp]])
    rows = np.array(rows)
    if (rows < 0).any():
        raise ParameterError("condition", "a sensor is clamped")
    w = modes.omega
    zeta = damping.alpha / (2 * w) + damping.beta * w / 2 + eta / 2
    gamma = modes.shapes.T @ L
    phi_s = modes.shapes[rows]  # (n_out, n_modes)
    D = psi[rows] - phi_s @ gamma
    Sv = None
    if Cx.nnz == 0:
        # -Gamma s (s + alpha) / (s^2 + 2 zeta w s + w^2) = -Gamma + -Gamma ((alpha - 2 zeta w) s - w^2) / (...)
        mu = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
        num_at = lambda m: (damping.alpha - 2 * zeta * w) * m - w**2  # noqa: E731
        res = -gamma * num_at(mu) / (mu - mu.conj())
        R = np.concatenate([res[:, None] * phi_s.T, (res.conj())[:, None] * phi_s.T])
        mu = np.concatenate([mu, mu.conj()])
    else:
        c_psi = CFF @ psi + Cx[free][:, palm] @ r  # dashpot forces of the quasi-static motion
        mu, R = _nonproportional(w, zeta, gamma, phi_s, modes.shapes, CFF, c_psi, damping.alpha)
        Sv = lu.solve(c_psi)[rows] - phi_s @ ((modes.shapes.T @ c_psi) / w**2)
    # Mode-acceleration residual: the static response to the inertial load minus the kept modes' share.
    S = lu.solve(L)[rows] - phi_s @ (gamma / w**2)
    return PoleResidue(mu, R, D, tuple(CHANNEL_PROBES), S, damping.alpha, damping.beta, Sv)


def _with_attachments(modes, KFF, MFF, lu, CFF):
    """The kept modes plus the static responses to unit dashpot forces, as one K- and M-orthogonal Ritz basis.

    A dashpot between two points is a local load that modes converge on slowly (with modes to 1500 Hz alone, a
    300 N s/m wrist-elbow dashpot is off by 1.7 % of a channel's peak at 200 Hz; modes to 3000 Hz only bring the
    largest error from 6e-3 to 4e-3 of the largest peak; with the vectors: 3e-6). Its static attachment
    vectors ``K^-1 C_x e_j`` make the static part exact; the reduced eigenproblem on ``[Phi, X]`` gives the
    basis back as (pseudo-)modes, so everything downstream stays modal.
    """
    import scipy.linalg as sla

    from handarm.fem.modal import Modes

    cols = np.unique(CFF.nonzero()[1])
    X = lu.solve(CFF[:, cols].toarray())
    T = np.linalg.qr(np.column_stack([modes.shapes, X]))[0]
    lam, V = sla.eigh(T.T @ (KFF @ T), T.T @ (MFF @ T))
    shapes = T @ V
    return Modes(eigenvalues=lam, shapes=shapes, residuals=np.zeros(lam.size))


def _nonproportional(w, zeta, gamma, phi_s, shapes, C_free, c_psi, alpha):
    """Poles and residues of the kept modes coupled by discrete dashpots ``C_free`` (free DOFs).

    Modal coordinates q obey ``q'' + C_m q' + W^2 q = -(s^2 g1 + s g2) U / s^2`` for handle acceleration U, with
    ``C_m = diag(2 zeta w) + Phi^T C_x Phi`` (no longer diagonal), ``g1 = Gamma`` and
    ``g2 = alpha Gamma + Phi^T C_x Psi`` (the dashpots also feel the quasi-static motion Psi: ``c_psi``). Writing
    ``s^2 g1 + s g2 = Z(s) g1 - (s b1 + b0)`` with ``Z = s^2 + s C_m + W^2``, ``b1 = C_m g1 - g2``,
    ``b0 = W^2 g1``, the sensors read ``D + Phi_s Z^-1 (s b1 + b0)``; the first-order form ``x = [q; q']``,
    ``A = [[0, I], [-W^2, -C_m]]`` and its eigenvectors turn ``Z^-1`` into poles and residues. With C_x = 0 this is
    exactly the proportional-damping formula above (tested). The truncated modes answer the dashpot forces on the
    quasi-static motion statically (``PoleResidue.Sv``); their coupling through the dashpots is neglected.
    """
    m = w.size
    Cm = np.diag(2 * zeta * w) + shapes.T @ (C_free @ shapes)
    g1 = gamma
    g2 = alpha * gamma + shapes.T @ c_psi
    b1, b0 = Cm @ g1 - g2, w**2 * g1
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-np.diag(w**2), -Cm]])
    lam, V = np.linalg.eig(A)
    Vinv = np.linalg.inv(V)
    # Z^-1 (s b1 + b0) = [I 0] (sI - A)^-1 [0; I] b0 + [0 I] (sI - A)^-1 [0; I] b1
    proj = Vinv[:, m:] @ np.column_stack([b0, b1])  # (2m, 2)
    R = (V[:m] * proj[:, 0]).T @ phi_s.T + (V[m:] * proj[:, 1]).T @ phi_s.T  # (2m, n_out)
    return lam, R


def lumped_base_model(top, values, outputs=None) -> PoleResidue:
    """Pole-residue model of a lumped topology (``handarm.fem.lumped``), handle motion -> output motion."""
    from handarm.fem.lumped import state_space_modes

    mu, left, rk, rc, off, names = state_space_modes(top, values)
    mu, left, rk, rc = mu[0], left[0], rk[0], rc[0]
    # (rk + s rc) / (s - mu) = rc + (rk + mu rc) / (s - mu)
    R = (rk + mu * rc)[:, None] * left
    D = off + rc @ left
    keep = list(range(len(names))) if outputs is None else [names.index(o) for o in outputs]
    return PoleResidue(mu, R[:, keep].astype(complex), np.real(D[keep]), tuple(names[i] for i in keep))


def lumped_with_effects(top, values: dict, effects=(), dof_of: dict[str, str] | None = None):
    """A lumped topology and values with effects applied (lab side; the analysis model never sees these).

    ``point_mass``: ``value`` kg rigidly fixed to the DOF at ``location``; ``region``: the connection named
    ``region`` has its ``property`` (``k`` or ``c``) multiplied by ``value``; ``absorber``: a new DOF of mass
    ``value`` on a spring-dashpot (``f_hz``, ``zeta``) to the DOF at ``location``. ``dof_of`` maps locations to
    DOF names (default: the location is a DOF name). Strap, misalignment and spring-free effects act in
    :func:`measure`.
    """
    from handarm.fem.lumped import GROUND, Connection, Dof

    dof_of = dof_of or {}
    values = dict(values)
    dofs, cons, attached = list(top.dofs), list(top.connections), dict(top.attached)
    for n, e in enumerate(effects):
        dof = dof_of.get(e.location, e.location)
        if e.kind in ("point_mass", "absorber", "spring", "dashpot") and dof not in top.names:
            raise ParameterError("effect.location", f"unknown location {e.location!r}")
        if e.kind == "point_mass":
            attached[f"m_effect{n}"] = dof
            values[f"m_effect{n}"] = np.asarray(e.value, float)
        elif e.kind == "region":
            con = next((c for c in top.connections if c.name == e.region), None)
            if con is None or e.property not in ("k", "c"):
                raise ParameterError("effect.region", f"unknown connection {e.region!r} or property {e.property!r}")
            key = getattr(con, e.property)
            values[key] = np.asarray(values[key], float) * e.value
        elif e.kind == "absorber":
            w = 2 * np.pi * e.f_hz
            dofs.append(Dof(f"z_abs{n}", "translation", f"m_abs{n}"))
            cons.append(Connection(f"absorber{n}", f"k_abs{n}", f"c_abs{n}", {f"z_abs{n}": 1.0}, {dof: 1.0}))
            values |= {f"m_abs{n}": np.asarray(e.value, float), f"k_abs{n}": np.asarray(e.value * w**2),
                       f"c_abs{n}": np.asarray(2 * e.zeta * e.value * w)}
        elif e.kind in ("spring", "dashpot"):
            other = dof_of.get(e.to, e.to) if e.to else GROUND
            if other != GROUND and other not in top.names:
                raise ParameterError("effect.to", f"unknown location {e.to!r}")
            cons.append(Connection(f"effect{n}", f"k_effect{n}", f"c_effect{n}", {dof: 1.0}, {other: 1.0}))
            k, c = (e.value, 0.0) if e.kind == "spring" else (0.0, e.value)
            values |= {f"k_effect{n}": np.asarray(k, float), f"c_effect{n}": np.asarray(c, float)}
        elif e.kind == "glove":
            from handarm.analysis.glove import values as glove_values

            air = glove_values(glove="air1")
            for key in ("k5", "k6", "k7", "k9", "c5", "c6", "c7", "c9"):
                values[key] = air[key] * e.value
            for i in range(1, 6):
                values[f"mg{i}"] = air[f"mg{i}"]
        elif e.kind not in ("strap", "misaligned"):
            raise ParameterError("effect.kind", f"{e.kind!r} is not available for lumped models")
    return dataclasses.replace(top, dofs=tuple(dofs), connections=tuple(cons), attached=attached), values


def simulate(pr: PoleResidue, u: np.ndarray, fs: float) -> np.ndarray:
    """Exact first-order-hold recursion of every pole section; returns (n_samples, n_out) real outputs."""
    T = 1.0 / fs
    y = np.outer(u, pr.D).astype(float)
    for mu, r in zip(pr.mu, pr.R):
        if mu.imag < 0:
            continue  # taken with its conjugate below
        e = np.exp(mu * T)
        i0 = (e - 1) / mu
        i1 = T * i0 - ((T / mu - 1 / mu**2) * e + 1 / mu**2)
        g1 = i1 / T
        g0 = i0 - g1
        x = ss.lfilter([g1, g0], [1.0, -e], u.astype(complex))
        factor = 2.0 if abs(mu.imag) > 0 else 1.0
        y += factor * np.real(np.outer(x, r))
    return y


def handle_signal(duration_s: float, fs: float = FS, band=BAND, rms: float = RMS, seed: int = 0) -> np.ndarray:
    """Band-limited Gaussian random acceleration (FFT band-pass of white noise), scaled to ``rms``."""
    n = int(round(duration_s * fs))
    if n < 16:
        raise ParameterError("duration_s", f"too short: {duration_s!r}")
    rng = np.random.default_rng(seed)
    X = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / fs)
    X[(f < band[0]) | (f > band[1])] = 0
    u = np.fft.irfft(X, n)
    return u * rms / np.sqrt(np.mean(u**2))


def strap_filter(y: np.ndarray, fs: float, f_hz: float, zeta: float) -> np.ndarray:
    """Accelerometer on a compliant strap: base-excited oscillator ``(2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)``."""
    w = 2 * np.pi * f_hz
    mu = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
    num = lambda m: 2 * zeta * w * m + w**2  # noqa: E731
    res = num(mu) / (mu - mu.conj())
    pr = PoleResidue(np.array([mu, mu.conj()]), np.array([[res], [res.conj()]]), np.zeros(1), ("x",))
    return simulate(pr, y, fs)[:, 0]


def simulate_periodic(pr: PoleResidue, u: np.ndarray, fs: float) -> np.ndarray:
    """Exact steady-state response to a periodic band-limited input (the record is one period)."""
    U = np.fft.rfft(u)
    H = pr.frf(np.fft.rfftfreq(u.size, 1 / fs))  # with the modes' quasi-static residual where there is one
    return np.fft.irfft(U[:, None] * H, u.size, axis=0)


def measure(pr: PoleResidue, *, duration_s: float = 30.0, fs: float = FS, snr_db: float = 40.0, seed: int = 0,
            effects=(), meta=None, channel_map=None, method: str = "recursion") -> Measurement:
    """One simulated measurement: handle signal, sensor responses, strap/mount effects, sensor noise at ``snr_db``."""
    if method not in ("recursion", "periodic"):
        raise ParameterError("method", f"must be 'recursion' or 'periodic', got {method!r}")
    u = handle_signal(duration_s, fs, seed=seed)
    y = simulate(pr, u, fs) if method == "recursion" else simulate_periodic(pr, u, fs)  # recursion: no residual
    names = [channel_map.get(o, o) for o in pr.outputs] if channel_map else list(pr.outputs)
    chans = {"handle.z": u}
    for i, name in enumerate(names):
        chans[name] = y[:, i]
    for e in effects:
        at = [c for c in chans if c.startswith(e.location + ".")]
        if e.kind in ("strap", "misaligned") and not at:
            raise ParameterError("effect.location", f"no channel at {e.location!r}")
        if e.kind == "strap":
            for name in at:
                if method == "recursion":
                    chans[name] = strap_filter(chans[name], fs, e.f_hz, e.zeta)
                else:
                    from handarm.fem.lumped import mount_transmissibility

                    f = np.fft.rfftfreq(u.size, 1 / fs)
                    X = np.fft.rfft(chans[name]) * mount_transmissibility(f, e.f_hz, e.zeta)
                    chans[name] = np.fft.irfft(X, u.size)
        elif e.kind == "misaligned":
            zc, yc = e.location + ".z", e.location + ".y"
            if zc not in chans or yc not in chans:
                raise ParameterError("effect.location", f"misalignment needs both {zc} and {yc}")
            c, s_ = np.cos(np.radians(e.value)), np.sin(np.radians(e.value))
            chans[zc], chans[yc] = c * chans[zc] + s_ * chans[yc], -s_ * chans[zc] + c * chans[yc]
    rng = np.random.default_rng(seed + 10_000)
    for name, x in chans.items():
        chans[name] = x + np.sqrt(np.mean(x**2)) / 10 ** (snr_db / 20) * rng.standard_normal(x.size)
    return Measurement(fs, chans, dict(meta or {}))


def mode_visibility(pr: PoleResidue, *, snr_db: float, fs: float = FS, band=BAND, rms: float = RMS,
                    fmin: float = 1.0, fmax: float = 600.0) -> list[dict]:
    """Which modes of ``pr`` a measurement by :func:`measure` can show (lab side: the OMA never sees this).

    For mode k (pole ``mu_k``, residues ``R_k``) its own peak in the output spectrum of channel c is
    ``S_u |R_kc|^2 / Re(mu_k)^2`` (the pole pair's magnitude at ``f = Im(mu_k) / 2 pi``, input PSD
    ``S_u = rms^2 / (band width)``); the sensor noise of :func:`measure` is white with PSD
    ``(rms_c / 10^(snr/20))^2 / (fs / 2)``, where rms_c is the channel's signal rms (from the model's FRF over the
    drive band). ``visibility_db`` is the best channel's ratio of the two. ``separated`` says that the mode's
    half-power band ``f (1 +- zeta)`` overlaps no other mode's of at least the same visibility minus 10 dB and lies
    inside ``[fmin, fmax]``: such a mode is a separate peak that an output-only method can resolve.
    """
    up = pr.mu.imag > 0
    mu, R = pr.mu[up], pr.R[up]
    f_k, z_k = np.abs(mu) / (2 * np.pi), -mu.real / np.abs(mu)
    su = rms**2 / (band[1] - band[0])
    f = np.linspace(band[0], min(band[1], fs / 2), 8000)
    rms_c = np.sqrt(np.sum(np.abs(pr.frf(f)) ** 2, axis=0) * (f[1] - f[0]) * su)
    noise_psd = (rms_c / 10 ** (snr_db / 20)) ** 2 / (fs / 2)
    vis = 10 * np.log10(np.max(su * np.abs(R) ** 2 / mu.real[:, None] ** 2 / noise_psd[None, :], axis=1))
    out = []
    for k in np.argsort(f_k):
        if not fmin <= f_k[k] <= fmax:
            continue
        lo, hi = f_k[k] * (1 - z_k[k]), f_k[k] * (1 + z_k[k])
        rivals = (vis >= vis[k] - 10) & (np.arange(f_k.size) != k)
        overlap = rivals & (f_k * (1 + z_k) > lo) & (f_k * (1 - z_k) < hi)
        out.append({"frequency_hz": float(f_k[k]), "damping_ratio": float(z_k[k]), "visibility_db": float(vis[k]),
                    "separated": bool(not overlap.any() and lo >= fmin and hi <= fmax)})
    return out


def _probe(location: str) -> str:
    if location not in LOCATION_PROBES:
        raise ParameterError("effect.location", f"unknown location {location!r}; known: {list(LOCATION_PROBES)}")
    return LOCATION_PROBES[location]


@dataclass
class Dataset:
    directory: Path
    files: list[Path] = field(default_factory=list)


def simulate_dataset(out_dir: str | Path, *, n_subjects: int = 6, n_reps: int = 3, duration_s: float = 30.0,
                     seed: int = 0, mesh_size: float = 0.012, params=None, effects=(), snr_db: float = 40.0,
                     condition: str = "shoulder_motion", progress: bool = True) -> Dataset:
    """Six virtual subjects x three repetitions on the FE model: ``<out>/measurements/*.npz`` + ``truth.json``.

    Virtual subject i has every Table 1 dimension drawn uniformly within its range (seeded), the default (or
    given) material parameters, and the same effects. The ground truth (subjects, effects, seeds) goes to
    ``<out>/truth.json``; the measurements carry only what a laboratory file would (subject, posture, forces,
    repetition, and the subject's measured Table 1 dimensions as ``anthropometry``).
    """

    from tqdm import tqdm

    from handarm.fem.materials import default_parameters
    from handarm.fem.model import ArmModel
    from handarm.geometry.anthropometry import subject

    out = Path(out_dir)
    params = params or default_parameters()
    lo, hi = subject("low"), subject("high")
    rng = np.random.default_rng(seed)
    ds = Dataset(out)
    truth = {"effects": [dataclasses.asdict(e) for e in effects], "subjects": {}, "seed": seed,
             "condition": condition, "parameters": params.name, "snr_db": snr_db}
    jobs = [(s, r) for s in range(1, n_subjects + 1) for r in range(1, n_reps + 1)]
    bar = tqdm(total=len(jobs), desc="virtual lab", unit="record", disable=not progress)
    for s in range(1, n_subjects + 1):
        dims = {f.name: float(rng.uniform(getattr(lo, f.name), getattr(hi, f.name)))
                for f in dataclasses.fields(lo) if f.name != "name"}
        subj = lo.replace(name=f"subject_{s}", **dims)
        truth["subjects"][subj.name] = dims
        model = ArmModel.of_subject(subj, mesh_size=mesh_size)
        pr = fe_base_model(model, params, condition, effects=effects)
        for r in range(1, n_reps + 1):
            m = measure(pr, duration_s=duration_s, snr_db=snr_db, seed=seed * 1000 + s * 10 + r, effects=effects,
                        meta={"subject": subj.name, "posture": "extended arm (180 deg)", "grip_force_n": 30.0,
                              "push_force_n": 50.0, "repetition": r, "anthropometry": dims})
            ds.files.append(write(m, out / "measurements" / f"{subj.name}_rep{r}.npz"))
            bar.update(1)
    bar.close()
    write_json(out / "truth.json", truth)
    return ds


def effects_from_json(text: str) -> list[Effect]:
    return [Effect(**e) for e in json.loads(text)]

