"""The quadrupole formula on particles: the cheap strain estimate SPHINCS_BSSN also offers.

This is the Newtonian (Landau-Lifshitz) quadrupole formula evaluated with coordinate positions,
coordinate velocities and coordinate accelerations of the SPH particles, each weighted by its
baryon mass m_a = nu_a (baryons of unit rest mass, so sum nu = M_b; GW.md C.4 notes a
relativistic weighting as a possible refinement). It is exact for slow, weakly gravitating
sources and an estimate for neutron stars: compare it with psi4 where a run has both.

    I_ij      = sum_a m x^i x^j
    dI_ij/dt  = sum_a m (v^i x^j + x^i v^j)
    d2I_ij/dt2 = sum_a m (2 v^i v^j + a^i x^j + x^i a^j)

The trace need not be removed: the projection r(h+ - i hx) = 2 d2I_ij mbar^i mbar^j with
m = (theta_hat + i phi_hat)/sqrt 2 drops it (mbar is null). Its -2Y_2m modes (LAL convention,
stages.physics.harmonics; coefficients verified by projection on the sphere, GW.md C.4):

    r h^22 = sqrt(4 pi/5) (Ixx - Iyy - 2 i Ixy)
    r h^21 = -sqrt(16 pi/5) (Ixz - i Iyz)
    r h^20 = sqrt(8 pi/15) (2 Izz - Ixx - Iyy)
    r h^{2,-m} = (-1)^m conj(r h^{2m})          (I = d2I_ij/dt2, G = c = 1)

A circular binary of reduced mass mu, separation a and angular velocity Omega about +z gives
r h^22 = -8 sqrt(pi/5) mu a^2 Omega^2 e^{-2 i Omega t}. Arrays of the six independent
components are ordered as COMPONENTS.
"""

from math import pi, sqrt

import numpy as np

COMPONENTS = ("xx", "xy", "xz", "yy", "yz", "zz")
_ROWS, _COLS = (np.array(ix) for ix in zip(*((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)),
                                           strict=True))


def _components(matrix):
    """The six independent components (COMPONENTS order) of a symmetric 3 x 3 matrix."""
    return matrix[_ROWS, _COLS]


def _moment(m, a, b):
    """sum_a m a^i b^j as a 3 x 3 matrix: one O(N) matrix product."""
    return (np.asarray(m, dtype=np.float64)[:, None] * a).T @ b


def quadrupole(m, x):
    """I_ij = sum m x^i x^j of masses m (N,) at positions x (N, 3): shape (6,)."""
    return _components(_moment(m, x, x))


def quadrupole_rate(m, x, v):
    """dI_ij/dt = sum m (v^i x^j + x^i v^j) with coordinate velocities v (N, 3): shape (6,)."""
    p = _moment(m, v, x)
    return _components(p + p.T)


def quadrupole_acceleration(m, x, v, a):
    """d2I_ij/dt2 = sum m (2 v^i v^j + a^i x^j + x^i a^j) with coordinate accelerations a
    (N, 3): shape (6,). Exact for point masses, unlike differencing I_ij between snapshots."""
    p = _moment(m, a, x)
    return _components(2.0 * _moment(m, v, v) + p + p.T)


def strain_modes(iddot):
    """r h^{2m}, m = -2..2 (the modes_list(2) order), from d2I_ij/dt2 of shape (..., 6):
    complex, shape (..., 5), in Msun (code units) for a source at distance r."""
    xx, xy, xz, yy, yz, zz = np.moveaxis(np.asarray(iddot, dtype=np.float64), -1, 0)
    h22 = sqrt(4 * pi / 5) * (xx - yy - 2j * xy)
    h21 = -sqrt(16 * pi / 5) * (xz - 1j * yz)
    h20 = sqrt(8 * pi / 15) * (2 * zz - xx - yy) + 0j
    return np.stack([np.conj(h22), -np.conj(h21), h20, h21, h22], axis=-1)
