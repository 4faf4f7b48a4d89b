"""Analytic signals that validate the GW analysis (tests and `make -C pipelines gw-teukolsky`).

  chirp             h = A e^{-i Phi}, omega = dPhi/dt rising linearly from 0.1 to 0.15 over
                    [0, T], a Gaussian envelope of width T/12 about T/2, with its analytic
                    psi4 = d2h/dt2 (GW.md C.6 [RUN])
  rotating          point masses rigidly rotating about +z: positions, velocities and
                    accelerations at time t
  binary_strain     r h^{2m} of a circular binary from the particle quadrupole formula, whose
                    textbook value is r h^{22} = -8 sqrt(pi/5) mu a^2 Omega^2 e^{-2 i Omega t}
                    (GW.md C.4)
"""

from math import pi, sqrt

import numpy as np

from stages.physics.quadrupole import quadrupole_acceleration, strain_modes


def chirp(t, duration):
    k, s, tc = 0.05 / duration, duration / 12, duration / 2
    A = np.exp(-((t - tc) ** 2) / (2 * s * s))
    dA = -(t - tc) / s**2 * A
    d2A = ((t - tc) ** 2 / s**4 - 1 / s**2) * A
    dph = 0.1 + k * t
    e = np.exp(-1j * (0.1 * t + 0.5 * k * t * t))
    return A * e, (d2A - 2j * dA * dph - 1j * A * k - A * dph**2) * e


def rotating(masses, rho, phi0, z, omega, t):
    ang = phi0 + omega * t
    c, s = np.cos(ang), np.sin(ang)
    x = np.stack([rho * c, rho * s, z], -1)
    v = np.stack([-omega * rho * s, omega * rho * c, 0 * z], -1)
    a = np.stack([-omega**2 * rho * c, -omega**2 * rho * s, 0 * z], -1)
    return x, v, a


def binary_strain(m1, m2, sep, omega, t):
    """(particle-formula r h^{2m} (time, 5), textbook r h^{22}) at times t."""
    m = np.array([m1, m2])
    rho = np.array([m2, m1]) / (m1 + m2) * sep
    iddot = [quadrupole_acceleration(m, *rotating(m, rho, np.array([0.0, pi]), np.zeros(2),
                                                  omega, tk)) for tk in t]
    mu = m1 * m2 / (m1 + m2)
    exact = -8 * sqrt(pi / 5) * mu * sep**2 * omega**2 * np.exp(-2j * omega * t)
    return strain_modes(np.array(iddot)), exact
