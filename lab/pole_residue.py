"""Pole-residue transfer functions and their exact discrete-time simulation (the virtual laboratory's engine).

A model's base-excitation transfer functions are written ``H(s) = D + sum_k R_k / (s - mu_k)`` (:class:`PoleResidue`;
the FE arm: :mod:`handarm.lab.fe`, a lumped model: :mod:`handarm.lab.lumped`).

Discrete-time recursion (:func:`simulate`): each first-order section ``r / (s - mu)`` is discretised *exactly* for an
input that is linear between samples (first-order hold), ``x[n+1] = e^{mu T} x[n] + r (g0 u[n] + g1 u[n+1])``, and
run with ``scipy.signal.lfilter``. The discrete poles are exactly ``e^{mu T}``, so frequencies and damping seen by
OMA carry no discretisation error; magnitudes differ from the continuous transfer function only by the hold, by at
most ``1 - sinc^2(f T)``: 0.1 % at 100 Hz, 2 % at 500 Hz at 6400 Hz sampling.

Periodic input (:func:`simulate_periodic`): the handle signal of :func:`handarm.lab.experiment.handle_signal` is
periodic over the record and band-limited, so the steady-state periodic response is exactly ``irfft(H(f_k) U_k)``:
no hold error at all (used where transmissibility magnitudes matter, as in the diagnosis study).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as ss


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


def simulate_periodic(pr: PoleResidue, u: np.ndarray, fs: float) -> np.ndarray:
    """Exact steady-state response to a periodic band-limited input (the record is one period)."""
    U = np.fft.rfft(u)
    H = pr.frf(np.fft.rfftfreq(u.size, 1 / fs))  # with the modes' quasi-static residual where there is one
    return np.fft.irfft(U[:, None] * H, u.size, axis=0)


def rational(num, den) -> PoleResidue:
    """A strictly proper rational transfer function ``num(s) / den(s)`` (coefficients, highest power first; simple
    poles) in pole-residue form, one output."""
    mu = np.roots(den)
    R = np.polyval(num, mu) / np.polyval(np.polyder(den), mu)
    return PoleResidue(mu, R[:, None], np.zeros(1), ("x",))


def oscillator(f_hz: float, zeta: float) -> PoleResidue:
    """A base-excited oscillator, ``(2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)``: an accelerometer on a compliant
    strap, or one resonance of an excitation path."""
    w = 2 * np.pi * f_hz
    return rational([2 * zeta * w, w**2], [1.0, 2 * zeta * w, w**2])


def chain(f_hz, f0: float, ratio: float, zeta: float, mass_ratio: float) -> np.ndarray:
    """A two-mass excitation path on rubber, driven at its base and read at its second mass (``f_hz`` the
    frequencies): an adaptor ``m1`` on an isolator over the recorded plate and a grip sleeve
    ``m2 = mass_ratio m1`` on another over the adaptor, both elastomer elements with a constant loss factor
    ``eta = 2 zeta`` (rubber's hysteretic damping, nearly frequency-independent over decades: Nashif, Jones &
    Henderson, *Vibration Damping*, 1985, ch. 3).

    With ``a1 = w1^2 (1 + i eta)`` (``w1 = 2 pi f0``, ``k1 / m1``) and ``a2`` the same at ``w2 = ratio w1``
    (``k2 / m2``), Newton's law for both masses gives
    ``X2 / X0 = a1 a2 / ((a1 + mass_ratio a2 - w^2)(a2 - w^2) - mass_ratio a2^2)``. Not a rational function of
    ``s`` (no time-domain recursion: :func:`handarm.lab.experiment.measure` filters with it in the frequency
    domain), and not the library's form:
    a viscous oscillator's transmissibility falls as ``1/f`` above resonance, a hysteretic one's as ``1/f^2``,
    and the sleeve's mass moves the resonances apart.
    """
    w = 2 * np.pi * np.asarray(f_hz, float)
    w1, w2 = 2 * np.pi * f0, 2 * np.pi * f0 * ratio
    a1, a2 = w1**2 * (1 + 2j * zeta), w2**2 * (1 + 2j * zeta)
    return a1 * a2 / ((a1 + mass_ratio * a2 - w**2) * (a2 - w**2) - mass_ratio * a2**2)
