"""Teukolsky's (1982, PRD 26, 745) linearised even-parity l = 2, m = 0 quadrupole wave: an exact
solution of the linearised vacuum Einstein equations in TT gauge (alpha = 1, beta = 0), the
validation wave of the gravitational-wave extraction (GW.md C.5).

In the orthonormal spherical frame the metric perturbation is (Teukolsky eq. 6 with the m = 0
angular functions; Baumgarte & Shapiro 2010, eqs. 9.48-9.54)
    h_rr = A (2 - 3 sin^2 th),   h_rth = -3 B sin th cos th,
    h_thth = 3 C sin^2 th - A,   h_phph = -3 C sin^2 th + A (3 sin^2 th - 1),
    A = 3 (F2/r^3 + 3 F1/r^4 + 3 F0/r^5),
    B = -(F3/r^2 + 3 F2/r^3 + 6 F1/r^4 + 6 F0/r^5),
    C = (F4/r + 2 F3/r^2 + 9 F2/r^3 + 21 F1/r^4 + 21 F0/r^5) / 4,
with Fn = d^n F1(x)/dx^n at x = t - r + (-1)^n d^n F2(x)/dx^n at x = t + r. We take the
time-symmetric standing wave F1(x) = a x exp(-x^2/w^2), F2 = -F1, which is regular at r = 0 and
has K_ij = 0 at t = 0; for t >> w it is an outgoing pulse. Far out, h_thth = -h_phph =
(3/4) sin^2 th F4/r, so r h^{20} -> sqrt(6 pi/5) F4(t - r) and r psi4^{20} -> sqrt(6 pi/5) F6.

`psi4_reference` gives psi4 of the same wave independently of the 3+1 kernel
(stages.spacetime.psi4): the linearised 4-d Riemann tensor
    R_abcd = (h_ad,bc + h_bc,ad - h_ac,bd - h_bd,ac) / 2      (MTW eq. 18.9)
from 8th-order differences of the closed-form h_ij(t, x) with a step of 1e-2 w (error ~1e-12
relative), contracted with the flat-space tetrad n = (u - r^)/sqrt2, m = (th^ + i ph^)/sqrt2,
with the sign of the catalogs: psi4 = -R_abcd n^a mb^b n^c mb^d = hdd_+ - i hdd_x (for an outgoing
TT wave R_0i0j = -hdd_ij/2, so R(n, mb, n, mb) = -hdd_mbmb; see stages.spacetime.psi4).
"""

import numpy as np
from numpy.polynomial.hermite import hermval

from stages.spacetime.bssn_vars import PAIRS


def _gauss_derivative(k, x, w):
    """d^k/dx^k exp(-x^2/w^2) = (-1)^k H_k(x/w) exp(-x^2/w^2) / w^k (physicists' Hermite)."""
    c = np.zeros(k + 1)
    c[k] = 1.0
    s = x / w
    return (-1) ** k * hermval(s, c) * np.exp(-s * s) / w**k


def _f1(n, x, a, w):
    """d^n/dx^n of F1(x) = a x exp(-x^2/w^2) = -(a w^2/2) d/dx exp(-x^2/w^2)."""
    return -0.5 * a * w * w * _gauss_derivative(n + 1, x, w)


def _coefficients(t, r, a, w, dt_order):
    """A, B, C of the standing wave, or their dt_order-th time derivative (the wave is linear
    in F, and d/dt acts on F1(t - r) and F2(t + r) alike)."""
    F = [_f1(n + dt_order, t - r, a, w) - (-1) ** n * _f1(n + dt_order, t + r, a, w)
         for n in range(5)]
    A = 3.0 * (F[2] / r**3 + 3.0 * F[1] / r**4 + 3.0 * F[0] / r**5)
    B = -(F[3] / r**2 + 3.0 * F[2] / r**3 + 6.0 * F[1] / r**4 + 6.0 * F[0] / r**5)
    C = 0.25 * (F[4] / r + 2.0 * F[3] / r**2 + 9.0 * F[2] / r**3 + 21.0 * F[1] / r**4
                + 21.0 * F[0] / r**5)
    return A, B, C


def _frame(x, y, z):
    """r and the unit vectors r^, th^, ph^ (each (3, ...)) in Cartesian components."""
    rho = np.sqrt(x * x + y * y)
    r = np.sqrt(rho * rho + z * z)
    cp = np.where(rho > 0, x / np.where(rho > 0, rho, 1.0), 1.0)
    sp = np.where(rho > 0, y / np.where(rho > 0, rho, 1.0), 0.0)
    st, ct = rho / r, z / r
    er = np.array([st * cp, st * sp, ct])
    et = np.array([ct * cp, ct * sp, -st])
    ep = np.array([-sp, cp, 0.0 * x])
    return r, st, ct, er, et, ep


def perturbation(t, x, y, z, a, w, dt_order=0):
    """(6, ...) Cartesian components (PAIRS order) of h_ij or of its dt_order-th time derivative."""
    x, y, z = np.broadcast_arrays(*(np.asarray(c, dtype=np.float64) for c in (x, y, z)))
    r, st, ct, er, et, ep = _frame(x, y, z)
    A, B, C = _coefficients(t, r, a, w, dt_order)
    s2 = st * st
    h_rr, h_rt = A * (2.0 - 3.0 * s2), -3.0 * B * st * ct
    h_tt, h_pp = 3.0 * C * s2 - A, -3.0 * C * s2 + A * (3.0 * s2 - 1.0)
    return np.array([h_rr * er[i] * er[j] + h_rt * (er[i] * et[j] + et[i] * er[j])
                     + h_tt * et[i] * et[j] + h_pp * ep[i] * ep[j] for i, j in PAIRS])


def adm(t, x, y, z, a, w):
    """(gamma_ij, K_ij), each (6, ...): gamma = delta + h, K_ij = -dh_ij/dt / 2 (alpha = 1, beta = 0)."""
    gam = perturbation(t, x, y, z, a, w)
    gam[[0, 3, 5]] += 1.0
    return gam, -0.5 * perturbation(t, x, y, z, a, w, dt_order=1)


# 8th-order centred second-derivative and first-derivative weights on offsets -4..4
_D2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
_D1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


def psi4_reference(t, x, y, z, a, w):
    """psi4 of the linearised wave at the points (x, y, z) (1-d arrays) at time t (a number or
    one time per point), complex (see module)."""
    x, y, z = (np.asarray(c, dtype=np.float64) for c in (x, y, z))
    eps = 1e-2 * w
    offs = np.arange(-4, 5)

    def h(shift):  # h_ij at the points displaced by shift = (dt, dx, dy, dz)
        return perturbation(t + shift[0], x + shift[1], y + shift[2], z + shift[3], a, w)

    ddh = np.zeros((4, 4, 6, len(x)))  # d_mu d_nu h_ij
    unit = np.eye(4) * eps
    for mu in range(4):
        ddh[mu, mu] = sum(c * h(o * unit[mu]) for c, o in zip(_D2, offs, strict=True)) / eps**2
        for nu in range(mu):
            ddh[mu, nu] = ddh[nu, mu] = sum(
                ci * cj * h(oi * unit[mu] + oj * unit[nu])
                for ci, oi in zip(_D1, offs, strict=True) if ci
                for cj, oj in zip(_D1, offs, strict=True) if cj) / eps**2
    full = np.zeros((4, 4, 4, 4, len(x)))  # full[a, b, c, d] = h_ab,cd with h_0a = 0
    for p, (i, j) in enumerate(PAIRS):
        full[i + 1, j + 1] = full[j + 1, i + 1] = ddh[:, :, p]
    riem = 0.5 * (np.einsum("adbcn->abcdn", full) + np.einsum("bcadn->abcdn", full)
                  - np.einsum("acbdn->abcdn", full) - np.einsum("bdacn->abcdn", full))
    _, _, _, er, et, ep = _frame(x, y, z)
    n = np.concatenate([np.full((1, len(x)), 1.0), -er]) / np.sqrt(2.0)
    mb = np.concatenate([np.zeros((1, len(x))), et - 1j * ep]) / np.sqrt(2.0)
    return -np.einsum("abcdn,an,bn,cn,dn->n", riem, n, mb, n, mb)
