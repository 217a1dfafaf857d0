"""The frequency sweep by one eigensolution of the quadratic pencil (:mod:`handarm.fem.quadratic`) against the
analytic one-DOF receptance and against one dense solve per frequency."""

import numpy as np
import pytest

from handarm.fem import quadratic


def _damped_system(n: int, seed: int = 3):
    """A chain of ``n`` masses on springs with Rayleigh damping and a hysteretic loss on half the springs: the
    shape of the FE arm's reduced pencil (complex symmetric, mass positive definite)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(1e4, 1e6, n + 1)
    m = rng.uniform(0.01, 1.0, n)
    K = np.diag(k[:-1] + k[1:]) - np.diag(k[1:-1], 1) - np.diag(k[1:-1], -1)
    lossy = np.zeros_like(K)
    for i in range(0, n, 2):  # the loss of every other spring: a non-proportional complex modulus
        e = np.zeros(n)
        e[i] = 1.0
        if i + 1 < n:
            e[i + 1] = -1.0
        lossy += k[i + 1] * np.outer(e, e)
    M = np.diag(m)
    C = 2.0 * M + 1e-5 * K
    A = (K + 0.2j * lossy, 1j * C, -M.astype(complex))
    b = (rng.normal(size=n) + 0j, 1j * rng.normal(size=n), -rng.normal(size=n) + 0j)
    return A, b


def test_one_dof_is_the_analytic_receptance():
    m, c, k, eta = 0.3, 12.0, 4e5, 0.15
    A = (np.array([[k * (1 + 1j * eta)]]), np.array([[1j * c]]), np.array([[-m + 0j]]))
    b = (np.array([1.0 + 0j]), np.array([0j]), np.array([0j]))
    w = 2 * np.pi * np.geomspace(1, 1000, 50)
    x = quadratic.Sweep.of(A, b).eigen(w)[0][:, 0]
    exact = 1 / (k * (1 + 1j * eta) + 1j * w * c - w**2 * m)
    assert np.max(np.abs(x - exact) / np.abs(exact)) < 1e-12


@pytest.mark.parametrize("n", [6, 40])
def test_sweep_equals_a_dense_solve_per_frequency(n):
    A, b = _damped_system(n)
    w = 2 * np.pi * np.geomspace(1, 2000, 400)  # through every resonance of the chain
    x = quadratic.sweep(A, b, w)
    ref = quadratic.direct(A, b, w)
    assert x.shape == (w.size, n)
    assert np.max(np.abs(x - ref)) / np.max(np.abs(ref)) < 1e-9


def test_sweep_falls_back_when_the_eigensolution_disagrees(monkeypatch):
    A, b = _damped_system(20)
    w = 2 * np.pi * np.geomspace(1, 2000, 200)
    good = quadratic.Sweep.eigen

    def spoiled(self, w):
        x, nearest = good(self, w)
        return x * (1 + 1e-6), nearest

    monkeypatch.setattr(quadratic.Sweep, "eigen", spoiled)
    x = quadratic.sweep(A, b, w)
    np.testing.assert_array_equal(x, quadratic.direct(A, b, w))  # the guard caught the 1e-6 error


def test_few_frequencies_are_solved_directly(monkeypatch):
    A, b = _damped_system(40)
    monkeypatch.setattr(quadratic.Sweep, "of", lambda *a: pytest.fail("eigensolution for 5 frequencies"))
    w = 2 * np.pi * np.array([3.0, 30.0, 100.0, 300.0, 900.0])
    np.testing.assert_array_equal(quadratic.sweep(A, b, w), quadratic.direct(A, b, w))
