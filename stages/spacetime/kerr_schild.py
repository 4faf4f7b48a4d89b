"""Kerr-Schild data: a Kerr black hole of mass M and spin a = chi M about z, optionally boosted
along x with speed v, as 3+1 fields on the mesh (the horizon finder's analytic checks).

In the hole's rest frame (Kerr & Schild; Misner, Thorne & Wheeler 1973, eq. 33.2)

    g_munu = eta_munu + 2 H l_mu l_nu,   H = M r^3 / (r^4 + a^2 z^2),
    l_mu = (1, (r x + a y) / (r^2 + a^2), (r y - a x) / (r^2 + a^2), z / r),
    r^2 = (rho^2 - a^2 + sqrt((rho^2 - a^2)^2 + 4 a^2 z^2)) / 2,   rho^2 = x^2 + y^2 + z^2;

the horizon is r = r+ = M + sqrt(M^2 - a^2), the oblate spheroid (x^2 + y^2) / (r+^2 + a^2) +
z^2 / r+^2 = 1, of area 8 pi M r+. A boost x' = gamma (x - v t) gives g' = L^T g(L x') L;
its 3+1 split is gamma_ij = g_ij, beta_i = g_0i, alpha^2 = beta_i beta^i - g_00 and

    K_ij = (D_i beta_j + D_j beta_i - d_t gamma_ij) / (2 alpha)

(the sign of bssn_vars: d_t gamma_ij = -2 alpha K_ij + L_beta gamma_ij), with the derivatives
taken by central differences of the analytic 4-metric (step 1e-5: 1e-10 relative).
"""

import numpy as np

from stages.errors import UserInputError

_STEP = 1e-5


def horizon_radius(mass, spin):
    """r+ of Kerr (spin = a / M)."""
    return mass * (1.0 + np.sqrt(1.0 - spin * spin))


def check(mass, spin, boost=0.0):
    if not mass > 0:
        raise UserInputError(f"a Kerr-Schild hole needs mass > 0, not {mass:g}")
    if not abs(spin) < 1:
        raise UserInputError(f"a Kerr-Schild hole needs |spin| = |a/M| < 1, not {spin:g}")
    if not abs(boost) < 1:
        raise UserInputError(f"a boost needs |v| < 1 (units of c), not {boost:g}")


def metric4(t, x, y, z, mass, spin, boost=0.0):
    """(4, 4, ...) g_munu at coordinates (t, x, y, z) of the boosted frame."""
    a = spin * mass
    lorentz = 1.0 / np.sqrt(1.0 - boost * boost)
    # the rest frame's x (the metric is static there); L^mu_nu = d x_rest^mu / d x^nu
    xr = lorentz * (x - boost * t)
    rho2 = xr * xr + y * y + z * z
    r2 = 0.5 * (rho2 - a * a + np.sqrt((rho2 - a * a) ** 2 + 4.0 * a * a * z * z))
    r = np.sqrt(r2)
    H = mass * r * r2 / (r2 * r2 + a * a * z * z)
    l = np.stack([np.ones_like(r), (r * xr + a * y) / (r2 + a * a),
                  (r * y - a * xr) / (r2 + a * a), z / r])
    eta = np.diag([-1.0, 1.0, 1.0, 1.0]).reshape(4, 4, *([1] * r.ndim))
    g = eta + 2.0 * H * l[:, None] * l[None, :]
    L = np.eye(4)
    L[0, 0] = L[1, 1] = lorentz
    L[0, 1] = L[1, 0] = -lorentz * boost
    return np.einsum("am,bn,ab...->mn...", L, L, g)


_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def time_derivative(x, y, z, mass, spin, boost=0.0):
    """(6, ...) d_t gamma_ij at t = 0 (zero unless boosted)."""
    d = (metric4(_STEP, x, y, z, mass, spin, boost)
         - metric4(-_STEP, x, y, z, mass, spin, boost))[1:, 1:] / (2.0 * _STEP)
    return np.stack([d[i, j] for i, j in _PAIRS])


def adm(x, y, z, mass, spin, boost=0.0):
    """(gamma_ij (6, ...), K_ij (6, ...), alpha, beta^i (3, ...)) on the slice t = 0."""
    check(mass, spin, boost)
    g = metric4(0.0, x, y, z, mass, spin, boost)
    gam = g[1:, 1:]
    beta_low = g[0, 1:]
    gi = np.linalg.inv(np.moveaxis(gam, (0, 1), (-2, -1)))
    beta = np.einsum("...ij,j...->i...", gi, beta_low)
    alpha = np.sqrt(np.einsum("i...,i...->...", beta, beta_low) - g[0, 0])
    # derivatives of gamma_ij and beta_i in t and x^k by central differences
    d = []
    for axis in range(4):
        shift = np.zeros(4)
        shift[axis] = _STEP
        gp = metric4(*(c + s for c, s in zip((0.0, x, y, z), shift, strict=True)), mass, spin,
                     boost)
        gm = metric4(*(c - s for c, s in zip((0.0, x, y, z), shift, strict=True)), mass, spin,
                     boost)
        d.append((gp - gm) / (2.0 * _STEP))
    dt_gam = d[0][1:, 1:]
    dgam = np.stack([d[k + 1][1:, 1:] for k in range(3)])  # [k, i, j]
    dbeta = np.stack([d[k + 1][0, 1:] for k in range(3)])  # d_k beta_i [k, i]
    # Gamma^m_ij beta_m = (d_i g_jl + d_j g_il - d_l g_ij) beta^l / 2
    chris_b = 0.5 * (np.einsum("ijl...,l...->ij...", dgam, beta)
                     + np.einsum("jil...,l...->ij...", dgam, beta)
                     - np.einsum("lij...,l...->ij...", dgam, beta))
    kij = (dbeta + np.swapaxes(dbeta, 0, 1) - 2.0 * chris_b - dt_gam) / (2.0 * alpha)
    return (np.stack([gam[i, j] for i, j in _PAIRS]), np.stack([kij[i, j] for i, j in _PAIRS]),
            alpha, beta)
