"""Radiative (Sommerfeld) outer boundary of the coarsest level (METHOD.md 5.4).

Every variable is taken to be an outgoing spherical wave about the origin near the boundary,
u = u_inf + f(r - v t) / r, which gives on the outer ghost points

    d_t u = -v (x^i / r) d_i u - v (u - u_inf) / r

(the NewRad condition of the Einstein Toolkit with falloff 1). u_inf is the flat value of each
BSSN variable (bssn_vars.FLAT); v = 1 except for the lapse and K, which carry the gauge speed
sqrt(f) of the slicing d_t alpha = -f alpha^n K (sqrt(2) for 1+log). The derivatives are second
order: centred where both neighbours exist along an axis, one-sided towards the interior along
an axis whose ghost layer the point sits in. Ghost points below a mirror plane are skipped:
the mirror fill gives them their values.
"""

import math

import numba
import numpy as np
from numba import prange

from stages.spacetime import bssn_vars as bv


def speeds(harmonic_f):
    """(NVAR,) propagation speeds of the variables at the outer boundary."""
    v = np.ones(bv.NVAR)
    v[bv.ALPHA] = v[bv.K] = math.sqrt(harmonic_f) if harmonic_f > 0 else 1.0
    return v


@numba.njit(cache=True, inline="always")
def _side(i, n, ghost, low_open):
    """-1: in the open lower ghost layer, +1: in the upper one, 0: inside, 2: a mirror ghost."""
    if i < ghost:
        return -1 if low_open else 2
    return 1 if i >= n - ghost else 0


@numba.njit(cache=True, inline="always")
def _derivative(u, v, i, j, k, a, side, inv_dx):
    di, dj, dk = (1, 0, 0) if a == 0 else ((0, 1, 0) if a == 1 else (0, 0, 1))
    if side == 0:
        return 0.5 * (u[v, i + di, j + dj, k + dk] - u[v, i - di, j - dj, k - dk]) * inv_dx
    s = -side  # one-sided towards the interior: -1 in the upper layer, +1 in the lower
    return s * (-3.0 * u[v, i, j, k] + 4.0 * u[v, i + s * di, j + s * dj, k + s * dk]
                - u[v, i + 2 * s * di, j + 2 * s * dj, k + 2 * s * dk]) * 0.5 * inv_dx


@numba.njit(cache=True, parallel=True)
def _radiative(u, out, origin, dx, ghost, low_open, u_inf, speed):
    nv, nx, ny, nz = u.shape
    inv_dx = 1.0 / dx
    for i in prange(nx):
        si = _side(i, nx, ghost, low_open[0])
        x = origin[0] + i * dx
        for j in range(ny):
            sj = _side(j, ny, ghost, low_open[1])
            y = origin[1] + j * dx
            for k in range(nz):
                sk = _side(k, nz, ghost, low_open[2])
                if si == 2 or sj == 2 or sk == 2 or (si == 0 and sj == 0 and sk == 0):
                    continue
                z = origin[2] + k * dx
                r = math.sqrt(x * x + y * y + z * z)
                for v in range(nv):
                    adv = (x * _derivative(u, v, i, j, k, 0, si, inv_dx)
                           + y * _derivative(u, v, i, j, k, 1, sj, inv_dx)
                           + z * _derivative(u, v, i, j, k, 2, sk, inv_dx)) / r
                    out[v, i, j, k] = -speed[v] * (adv + (u[v, i, j, k] - u_inf[v]) / r)


def radiative_rhs(u, out, layout, speed):
    """Write d_t u on the outer ghost points of the coarsest level's array u (NVAR, nx, ny, nz)
    into out; interior and mirror-ghost points of out are left alone."""
    low_open = np.array([not m for m in layout.mirrored], dtype=np.bool_)
    _radiative(u, out, layout.origin(0), float(layout.dx(0)), layout.ghost, low_open, bv.FLAT,
               np.asarray(speed, dtype=np.float64))
