"""Spin-weighted spherical harmonics and quadrature on a sphere.

Convention: that of LAL's XLALSpinWeightedSphericalHarmonic, NRPy and the Einstein Toolkit's
Multipole (they agree to round-off, GW.md C.2): Goldberg et al. 1967, J. Math. Phys. 8, 2155,
eq. (3.1) with the (-1)^m prefactor, so that
    -2Y_20 = sqrt(15/32 pi) sin^2(theta),   -2Y_22 = sqrt(5/64 pi) (1 + cos theta)^2 e^{2 i phi}.
Modes of a spin-weight-s function X: X^{lm} = oint X conj(sY_lm) dOmega.

The sphere is sampled by Gauss-Legendre nodes in cos(theta) times uniform phi: exact for
band-limited integrands up to degree 2 n_theta - 1 in cos(theta) and n_phi - 1 in phi
(GW.md C.1), which beats the midpoint rule of Multipole.
"""

from functools import lru_cache
from math import comb, factorial, pi, sqrt

import numpy as np


def modes_list(l_max, l_min=2):
    """[(l, m)] for l_min <= l <= l_max, m = -l..l, in that order."""
    return [(l, m) for l in range(l_min, l_max + 1) for m in range(-l, l + 1)]


def sylm(s, l, m, theta, phi):
    """The spin-weight-s harmonic sY_lm at (theta, phi) (arrays broadcast), complex."""
    if l < abs(s) or abs(m) > l:
        raise ValueError(f"no spin-weight {s} harmonic with l = {l}, m = {m}")
    theta, phi = np.broadcast_arrays(np.asarray(theta, float), np.asarray(phi, float))
    c, sn = np.cos(theta / 2), np.sin(theta / 2)
    norm = (-1) ** m * sqrt(factorial(l + m) * factorial(l - m) * (2 * l + 1)
                            / (4 * pi * factorial(l + s) * factorial(l - s)))
    total = np.zeros(theta.shape)
    for r in range(l - s + 1):
        k = 2 * r + s - m  # power of cot(theta/2) in Goldberg's sum
        if k < 0 or k > 2 * l or not 0 <= r + s - m <= l + s:
            continue
        coef = comb(l - s, r) * comb(l + s, r + s - m) * (-1) ** (l - r - s)
        total += coef * sn ** (2 * l - k) * c**k
    return norm * total * np.exp(1j * m * phi)


@lru_cache(maxsize=16)
def sphere_grid(n_theta, n_phi):
    """(theta, phi, weights) flattened over the n_theta x n_phi nodes; sum(weights) = 4 pi."""
    x, wx = np.polynomial.legendre.leggauss(n_theta)
    theta = np.arccos(x)
    phi = 2 * pi * np.arange(n_phi) / n_phi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    w = np.repeat(wx * (2 * pi / n_phi), n_phi)
    for a in (t, p, w):
        a.setflags(write=False)
    return t.ravel(), p.ravel(), w


@lru_cache(maxsize=16)
def _projector(s, l_max, n_theta, n_phi):
    theta, phi, w = sphere_grid(n_theta, n_phi)
    basis = np.array([np.conj(sylm(s, l, m, theta, phi)) * w for l, m in modes_list(l_max, abs(s))])
    basis.setflags(write=False)
    return basis


def decompose(values, s, l_max, n_theta, n_phi):
    """Modes X^{lm} (last axis in modes_list order) of X sampled on sphere_grid(n_theta, n_phi);
    `values` has the sphere points on its last axis."""
    return np.asarray(values) @ _projector(s, l_max, n_theta, n_phi).T
