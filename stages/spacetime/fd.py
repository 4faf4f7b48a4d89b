"""Finite-difference stencils of the BSSN mesh: centred, upwinded and Kreiss-Oliger (METHOD.md 5.3).

Point helpers act on one grid function u[v] of a level array u (nvar, nx, ny, nz) at the point
(i, j, k) along axis a (0, 1, 2) and return the stencil sum *without* the 1/dx factors, which
the caller multiplies in (so one helper serves any spacing):

    d1          centred first derivative, order 4 or 6
                    4: ( 8 (u1 - u-1) - (u2 - u-2) ) / 12
                    6: ( 45 (u1 - u-1) - 9 (u2 - u-2) + (u3 - u-3) ) / 60
    d2          centred second derivative, pure (a == b) or mixed (a != b); mixed ones are the
                tensor product of two first-derivative stencils (16 or 36 points)
                    4: ( -30 u0 + 16 (u1 + u-1) - (u2 + u-2) ) / 12
                    6: ( -490 u0 + 270 (u1 + u-1) - 27 (u2 + u-2) + 2 (u3 + u-3) ) / 180
    d1_upwind   one-sided ("lopsided") first derivative of the same order for the advection
                terms beta^k d_k u, shifted one point towards +x_a when `forward` (beta^a > 0:
                d_t u = beta d_x u carries information from +x, so the stencil leans that way;
                McLachlan's PDupwindNth), mirrored otherwise
                    4: ( -3 u-1 - 10 u0 + 18 u1 - 6 u2 + u3 ) / 12
                    6: ( 2 u-2 - 24 u-1 - 35 u0 + 80 u1 - 30 u2 + 8 u3 - u4 ) / 60
    ko          Kreiss-Oliger operator Q u = (-1)^(p+1) 2^(-2p) delta^(2p) u (times 1/dx) with
                2p = fdorder + 2: 4th order -> +delta^6/64, 6th order -> -delta^8/256
                (binomial stencils 1,-6,15,-20,... and 1,-8,28,-56,70,...). Its Fourier symbol is
                -sin^(2p)(k dx/2)/dx: it leaves polynomials of degree < 2p alone and damps the
                Nyquist mode at the rate 1/dx per axis.

Every stencil is written with integer numerators applied to sums or differences of values
symmetric about the point, divided once at the end: for a constant field each sum is exactly
zero in floating point, so flat space gives an exactly zero right-hand side.

Stencil reach from the point (ghost zones needed, METHOD.md 5.3 "FD/2 + 1"):
    order 4: centred 2, upwinded 3, KO 3;   order 6: centred 3, upwinded 4, KO 4.
"""

import numba
import numpy as np
from numba import prange

ORDERS = (4, 6)
# Points each side that the widest stencil reads (order 6 upwind and KO), the mesh's ghost
# width. The kernels that sweep a row along z start it at this index, a constant: with a
# runtime start numba's negative-index wrap-around on every k +- m blocks vectorisation
# (measured on Zen 4: a scalar loop, with the constant a vectorised one).
MAX_REACH = 4


def reach(order):
    """Points each side of a point that the order-`order` RHS reads (upwind / KO stencils)."""
    if order not in ORDERS:
        raise ValueError(f"finite-difference order must be 4 or 6, not {order}")
    return order // 2 + 1


@numba.njit(cache=True, inline="always")
def _step(a):
    """Unit offsets (di, dj, dk) along axis a."""
    if a == 0:
        return 1, 0, 0
    if a == 1:
        return 0, 1, 0
    return 0, 0, 1


@numba.njit(cache=True, inline="always")
def d1(u, v, i, j, k, a, order):
    di, dj, dk = _step(a)
    if order == 4:
        return (8.0 * (u[v, i + di, j + dj, k + dk] - u[v, i - di, j - dj, k - dk])
                - (u[v, i + 2 * di, j + 2 * dj, k + 2 * dk]
                   - u[v, i - 2 * di, j - 2 * dj, k - 2 * dk])) / 12.0
    return (45.0 * (u[v, i + di, j + dj, k + dk] - u[v, i - di, j - dj, k - dk])
            - 9.0 * (u[v, i + 2 * di, j + 2 * dj, k + 2 * dk]
                     - u[v, i - 2 * di, j - 2 * dj, k - 2 * dk])
            + (u[v, i + 3 * di, j + 3 * dj, k + 3 * dk]
               - u[v, i - 3 * di, j - 3 * dj, k - 3 * dk])) / 60.0


@numba.njit(cache=True, inline="always")
def d2(u, v, i, j, k, a, b, order):
    di, dj, dk = _step(a)
    if a == b:
        s1 = u[v, i + di, j + dj, k + dk] + u[v, i - di, j - dj, k - dk]
        s2 = u[v, i + 2 * di, j + 2 * dj, k + 2 * dk] + u[v, i - 2 * di, j - 2 * dj, k - 2 * dk]
        if order == 4:
            return (-30.0 * u[v, i, j, k] + 16.0 * s1 - s2) / 12.0
        s3 = u[v, i + 3 * di, j + 3 * dj, k + 3 * dk] + u[v, i - 3 * di, j - 3 * dj, k - 3 * dk]
        return (-490.0 * u[v, i, j, k] + 270.0 * s1 - 27.0 * s2 + 2.0 * s3) / 180.0
    ei, ej, ek = _step(b)
    # the product of the first-derivative stencils along a and b, every offset pair written
    # out as a constant: sum_mn w_m w_n cross(m a, n b) (Fornberg weights 8, -1 / 12 and
    # 45, -9, 1 / 60). Numba-level inlining of _cross keeps the k loop vectorised; a helper
    # left to LLVM was not inlined on one machine (pass 1b 8x slower, Zen 3)
    c11 = _cross(u, v, i, j, k, di, dj, dk, ei, ej, ek)
    c12 = _cross(u, v, i, j, k, di, dj, dk, 2 * ei, 2 * ej, 2 * ek)
    c21 = _cross(u, v, i, j, k, 2 * di, 2 * dj, 2 * dk, ei, ej, ek)
    c22 = _cross(u, v, i, j, k, 2 * di, 2 * dj, 2 * dk, 2 * ei, 2 * ej, 2 * ek)
    if order == 4:
        return (64.0 * c11 - 8.0 * (c12 + c21) + c22) / 144.0
    c13 = _cross(u, v, i, j, k, di, dj, dk, 3 * ei, 3 * ej, 3 * ek)
    c31 = _cross(u, v, i, j, k, 3 * di, 3 * dj, 3 * dk, ei, ej, ek)
    c23 = _cross(u, v, i, j, k, 2 * di, 2 * dj, 2 * dk, 3 * ei, 3 * ej, 3 * ek)
    c32 = _cross(u, v, i, j, k, 3 * di, 3 * dj, 3 * dk, 2 * ei, 2 * ej, 2 * ek)
    c33 = _cross(u, v, i, j, k, 3 * di, 3 * dj, 3 * dk, 3 * ei, 3 * ej, 3 * ek)
    return (2025.0 * c11 - 405.0 * (c12 + c21) + 45.0 * (c13 + c31) + 81.0 * c22
            - 9.0 * (c23 + c32) + c33) / 3600.0


@numba.njit(cache=True, inline="always")
def _cross(u, v, i, j, k, ai, aj, ak, bi, bj, bk):
    """u(+A + B) - u(+A - B) - u(-A + B) + u(-A - B) for the offsets A, B: the building block of
    a mixed derivative, exactly zero for a constant."""
    return ((u[v, i + ai + bi, j + aj + bj, k + ak + bk]
             - u[v, i + ai - bi, j + aj - bj, k + ak - bk])
            - (u[v, i - ai + bi, j - aj + bj, k - ak + bk]
               - u[v, i - ai - bi, j - aj - bj, k - ak - bk]))


@numba.njit(cache=True, inline="always")
def d1_upwind(u, v, i, j, k, a, order, forward):
    di, dj, dk = _step(a)
    if not forward:  # mirror the stencil: D- u = -(stencil of D+ applied towards -x)
        di, dj, dk = -di, -dj, -dk
    s = 1.0 if forward else -1.0
    if order == 4:
        return s * (-3.0 * u[v, i - di, j - dj, k - dk] - 10.0 * u[v, i, j, k]
                    + 18.0 * u[v, i + di, j + dj, k + dk]
                    - 6.0 * u[v, i + 2 * di, j + 2 * dj, k + 2 * dk]
                    + u[v, i + 3 * di, j + 3 * dj, k + 3 * dk]) / 12.0
    return s * (2.0 * u[v, i - 2 * di, j - 2 * dj, k - 2 * dk]
                - 24.0 * u[v, i - di, j - dj, k - dk] - 35.0 * u[v, i, j, k]
                + 80.0 * u[v, i + di, j + dj, k + dk]
                - 30.0 * u[v, i + 2 * di, j + 2 * dj, k + 2 * dk]
                + 8.0 * u[v, i + 3 * di, j + 3 * dj, k + 3 * dk]
                - u[v, i + 4 * di, j + 4 * dj, k + 4 * dk]) / 60.0


@numba.njit(cache=True, inline="always")
def ko(u, v, i, j, k, a, order):
    di, dj, dk = _step(a)
    s1 = u[v, i + di, j + dj, k + dk] + u[v, i - di, j - dj, k - dk]
    s2 = u[v, i + 2 * di, j + 2 * dj, k + 2 * dk] + u[v, i - 2 * di, j - 2 * dj, k - 2 * dk]
    s3 = u[v, i + 3 * di, j + 3 * dj, k + 3 * dk] + u[v, i - 3 * di, j - 3 * dj, k - 3 * dk]
    if order == 4:  # p = 3: (+1) 2^-6 delta^6
        return (s3 - 6.0 * s2 + 15.0 * s1 - 20.0 * u[v, i, j, k]) / 64.0
    s4 = u[v, i + 4 * di, j + 4 * dj, k + 4 * dk] + u[v, i - 4 * di, j - 4 * dj, k - 4 * dk]
    # p = 4: (-1) 2^-8 delta^8
    return -(s4 - 8.0 * s3 + 28.0 * s2 - 56.0 * s1 + 70.0 * u[v, i, j, k]) / 256.0


@numba.njit(cache=True, parallel=True)
def _add_dissipation(u, out, eps, field, inv_dx, order, lo, hi):
    for i in prange(lo[0], hi[0]):
        for v in range(u.shape[0]):  # one variable at a time: the stencils stream
            for j in range(lo[1], hi[1]):
                if order == 4:  # the order a constant in the row loop: the offsets fold
                    _ko_row(u, out, eps, field, inv_dx, v, i, j, hi[2] - MAX_REACH, 4)
                else:
                    _ko_row(u, out, eps, field, inv_dx, v, i, j, hi[2] - MAX_REACH, 6)


@numba.njit(cache=True, inline="always")
def _ko_row(u, out, eps, field, inv_dx, v, i, j, n, order):
    per_point = field.shape[0] > 1  # loop-invariant: the row loop is unswitched
    for kk in range(n):
        k = MAX_REACH + kk
        e = field[i, j, k] if per_point else eps
        # axes as constants, not a loop: the offsets fold and the k loop vectorises
        out[v, i, j, k] += e * (ko(u, v, i, j, k, 0, order) * inv_dx[0]
                                + ko(u, v, i, j, k, 1, order) * inv_dx[1]
                                + ko(u, v, i, j, k, 2, order) * inv_dx[2])


_NO_FIELD = np.zeros((1, 1, 1))


def add_dissipation(u, out, eps, inv_dx, order, lo, hi, field=None):
    """out[v] += eps sum_a Q_a u[v] / dx_a for every variable on the points lo <= idx < hi
    (McLachlan adds eps_diss * Q to every evolved variable's RHS, METHOD.md 5.3); with
    `field` (nx, ny, nz), eps = field at each point instead. The rows along z start at
    MAX_REACH (lo[2] == MAX_REACH)."""
    if lo[2] != MAX_REACH:
        raise ValueError(f"the interior along z must start at index {MAX_REACH}, not {lo[2]}")
    if field is None:
        field = _NO_FIELD
    elif field.shape != u.shape[1:]:
        raise ValueError(f"the dissipation field must have shape {u.shape[1:]}, not {field.shape}")
    _add_dissipation(u, out, float(eps), field, inv_dx, order, lo, hi)


# operator codes of `stencil`
D1, D2, UPWIND_FORWARD, UPWIND_BACKWARD, KO = 0, 1, 2, 3, 4


@numba.njit(cache=True, parallel=True)
def _stencil(u, op, a, b, order, lo, hi, out):
    for i in prange(lo[0], hi[0]):
        for j in range(lo[1], hi[1]):
            for k in range(lo[2], hi[2]):
                for v in range(u.shape[0]):
                    if op == D1:
                        r = d1(u, v, i, j, k, a, order)
                    elif op == D2:
                        r = d2(u, v, i, j, k, a, b, order)
                    elif op == UPWIND_FORWARD or op == UPWIND_BACKWARD:
                        r = d1_upwind(u, v, i, j, k, a, order, op == UPWIND_FORWARD)
                    else:
                        r = ko(u, v, i, j, k, a, order)
                    out[v, i - lo[0], j - lo[1], k - lo[2]] = r


def stencil(f, op, a, b=0, order=4, dx=1.0, ghost=4):
    """One operator applied to a 3-d field (or a stack (nvar, nx, ny, nz)) on the points at least
    `ghost` away from each face, with the dx factors in (1/dx, 1/dx^2, 1/dx for KO): a
    whole-array interface to the point helpers, for checks and one-off use."""
    u = np.ascontiguousarray(f, dtype=np.float64)
    scalar = u.ndim == 3
    if scalar:
        u = u[None]
    lo = np.full(3, ghost, dtype=np.int64)
    hi = np.array(u.shape[1:], dtype=np.int64) - ghost
    if ghost < reach(order) or np.any(hi <= lo):
        raise ValueError(f"need ghost >= {reach(order)} and interior points for order {order}")
    out = np.empty((u.shape[0], *(hi - lo)))
    _stencil(u, op, a, b, order, lo, hi, out)
    dx = np.broadcast_to(np.asarray(dx, dtype=np.float64), (3,))
    out /= dx[a] * dx[b] if op == D2 else dx[a]
    return out[0] if scalar else out
