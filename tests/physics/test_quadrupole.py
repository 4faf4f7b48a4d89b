"""The particle quadrupole formula (GW.md C.4): moments against slow sums and analytic
derivatives, the mode coefficients against a projection on the sphere, and rigidly rotating
point masses against the textbook strain."""

from math import pi, sqrt

import numpy as np
import pytest

from stages.analyze.gw_signals import binary_strain, rotating
from stages.analyze.waveform import Mode, polarisations
from stages.physics.harmonics import decompose, modes_list, sphere_grid
from stages.physics.quadrupole import (
    COMPONENTS,
    quadrupole,
    quadrupole_acceleration,
    quadrupole_rate,
    strain_modes,
)

PAIRS = [("xyz".index(c[0]), "xyz".index(c[1])) for c in COMPONENTS]


def matrix(six):
    out = np.zeros((3, 3))
    for (i, j), q in zip(PAIRS, six, strict=True):
        out[i, j] = out[j, i] = q
    return out


def test_moments_match_slow_sums_and_time_derivatives():
    rng = np.random.default_rng(3)
    n = 7
    m, x0, v0, a0, j0 = (rng.uniform(0.5, 2, n), *(rng.standard_normal((4, n, 3))))

    def x(t):  # a cubic trajectory: I(t) has exact first and second derivatives at t = 0
        return x0 + v0 * t + a0 * t**2 / 2 + j0 * t**3 / 6

    slow = [sum(m[a] * x0[a, i] * x0[a, j] for a in range(n)) for i, j in PAIRS]
    np.testing.assert_allclose(quadrupole(m, x0), slow, rtol=1e-14)
    h = 1e-3  # five-point differences of I(t): error h^4 I^(5) ~ 1e-11
    I = [quadrupole(m, x(k * h)) for k in (-2, -1, 0, 1, 2)]
    d1 = (I[0] - 8 * I[1] + 8 * I[3] - I[4]) / (12 * h)
    d2 = (-I[0] + 16 * I[1] - 30 * I[2] + 16 * I[3] - I[4]) / (12 * h * h)
    np.testing.assert_allclose(quadrupole_rate(m, x0, v0), d1, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(quadrupole_acceleration(m, x0, v0, a0), d2, rtol=1e-7, atol=1e-7)


def test_mode_coefficients_are_the_projection_of_the_tt_strain():
    """r(h+ - i hx) = 2 Iddot_ij mbar^i mbar^j projected on -2Y_lm (l <= 4) on a Gauss-Legendre
    sphere: the l = 2 modes are the coefficients of C.4, the others vanish (round-off)."""
    rng = np.random.default_rng(5)
    iddot = rng.standard_normal(6)
    theta, phi, _ = sphere_grid(12, 24)
    e_theta = np.stack([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)], -1)
    e_phi = np.stack([-np.sin(phi), np.cos(phi), 0 * phi], -1)
    mbar = (e_theta - 1j * e_phi) / sqrt(2)
    rh = 2 * np.einsum("pi,ij,pj->p", mbar, matrix(iddot), mbar)
    projected = decompose(rh, -2, 4, 12, 24)
    np.testing.assert_allclose(projected[:5], strain_modes(iddot), atol=1e-13)
    assert np.max(np.abs(projected[5:])) < 1e-13


def test_circular_binary_gives_the_textbook_22_mode():
    m1, m2, sep = 1.4, 1.0, 30.0
    omega = sqrt((m1 + m2) / sep**3)
    t = np.linspace(0.0, 4 * pi / omega, 801)
    rh, exact = binary_strain(m1, m2, sep, omega, t)  # exact: the textbook r h^{22}
    scale = np.abs(exact).max()
    k = modes_list(2).index
    np.testing.assert_allclose(rh[:, k((2, 2))], exact, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(rh[:, k((2, -2))], np.conj(exact), rtol=0, atol=1e-14 * scale)
    for m in (-1, 0, 1):
        assert np.max(np.abs(rh[:, k((2, m))])) < 1e-14 * scale
    mode = Mode(2, 2, t, rh[:, k((2, 2))])
    np.testing.assert_allclose(mode.frequency, 2 * omega, rtol=1e-12)
    assert mode.spectral_peak() == pytest.approx(2 * omega, rel=1e-4)


@pytest.mark.parametrize("theta,phi", [(0.0, 0.0), (pi / 2, 0.0), (1.1, 0.7), (pi, 2.0)])
def test_binary_polarisations_against_the_textbook_forms(theta, phi):
    """r h+ = -2 mu a^2 Omega^2 (1 + cos^2 i) cos 2(Omega t - phi), r hx = -4 mu a^2 Omega^2
    cos i sin 2(Omega t - phi) in the (theta_hat, phi_hat) basis at inclination i = theta (on
    the axis -4 mu a^2 Omega^2 (cos, sin) 2 Omega t; in the plane hx = 0)."""
    m1, m2, sep = 1.2, 0.9, 20.0
    omega = sqrt((m1 + m2) / sep**3)
    amp = m1 * m2 / (m1 + m2) * sep**2 * omega**2
    t = np.linspace(0.0, 3 * pi / omega, 301)
    rh, _ = binary_strain(m1, m2, sep, omega, t)
    modes = [Mode(l, m, t, rh[:, i]) for i, (l, m) in enumerate(modes_list(2))]
    _, hp, hc = polarisations(modes, theta, phi)
    arg = 2 * (omega * t - phi)
    np.testing.assert_allclose(hp, -2 * amp * (1 + np.cos(theta) ** 2) * np.cos(arg), atol=1e-13 * amp)
    np.testing.assert_allclose(hc, -4 * amp * np.cos(theta) * np.sin(arg), atol=1e-13 * amp)


def test_rigid_ring_of_unequal_masses_off_the_plane():
    """Every l = 2 mode of rigid rotation: r h^22 = -4 Omega^2 sqrt(4 pi/5) Q2 e^{-2 i Omega t},
    r h^21 = sqrt(16 pi/5) Omega^2 Q1 e^{-i Omega t}, r h^20 = 0, with Q2 = sum m rho^2
    e^{-2 i phi_0}, Q1 = sum m z rho e^{-i phi_0}."""
    rng = np.random.default_rng(11)
    n = 5
    m, rho = rng.uniform(0.5, 1.5, n), rng.uniform(5, 15, n)
    phi0, z = rng.uniform(0, 2 * pi, n), rng.uniform(-3, 3, n)
    omega = 0.02
    t = np.linspace(0.0, 500.0, 101)
    iddot = np.array([quadrupole_acceleration(m, *rotating(m, rho, phi0, z, omega, tk)) for tk in t])
    rh = strain_modes(iddot)
    q2 = np.sum(m * rho**2 * np.exp(-2j * phi0))
    q1 = np.sum(m * z * rho * np.exp(-1j * phi0))
    k = modes_list(2).index
    scale = omega**2 * np.sum(m * rho**2)
    np.testing.assert_allclose(rh[:, k((2, 2))], -4 * omega**2 * sqrt(4 * pi / 5) * q2
                               * np.exp(-2j * omega * t), atol=1e-14 * scale)
    np.testing.assert_allclose(rh[:, k((2, 1))], sqrt(16 * pi / 5) * omega**2 * q1
                               * np.exp(-1j * omega * t), atol=1e-14 * scale)
    assert np.max(np.abs(rh[:, k((2, 0))])) < 1e-14 * scale
