"""BSSN variables on a mesh level: ordering, flat values, ADM <-> BSSN, algebraic constraints.

Evolved variables (METHOD.md 5.2; Shibata & Nakamura 1995, Baumgarte & Shapiro 1999), one level
array u (NVAR, nx, ny, nz) in the order of BSSN_FIELDS:

    W          = gamma^(-1/6)                        conformal factor (W method, see below)
    gt_ij      = W^2 gamma_ij                        conformal metric, det gt = 1
    K          = gamma^ij K_ij                       trace of the extrinsic curvature
    At_ij      = W^2 (K_ij - gamma_ij K / 3)         conformal trace-free curvature, gt^ij At_ij = 0
    Gt^i       = -d_j gt^ij                          conformal connection functions (evolved)
    alpha, beta^i                                    lapse and shift (moving-puncture gauge)

Names follow the mesh convention (stages.spacetime.mesh.tensor_parity reads the axis letters
after the '_'), so the reflection parities of every BSSN field come from its name.

Choice of conformal variable: W = gamma^(-1/6) = e^(-2 phi) (Marronetti et al. 2008, a variant
of the chi = W^2 of Campanelli et al. 2006) instead of SPHINCS_BSSN's phi = (1/12) ln gamma
(METHOD.md 5.2 lists conformal_method = 0). At a puncture psi ~ M/2r, so phi = ln psi diverges
like -ln r while W = psi^-2 ~ 4 r^2 / M^2 goes smoothly to zero: finite differences across the
puncture stay bounded, and every term of the RHS that carries 1/W either appears multiplied by
W^2 (the Ricci and D_i D_j alpha parts of the At_ij and K equations) or as d_j W / W next to At^ij
(the Gt^i equation), which stays finite at a cell-centred puncture (no node sits on r = 0,
mesh.py). For a neutron star without a puncture the two choices are equivalent (phi = -ln(W)/2
exactly), and a collapse to a black hole (METHOD.md 5.6) is where W pays off.

Matter sources on a level, (NSOURCE, nx, ny, nz) in the order of SOURCE_FIELDS: rho = n_mu n_nu
T^munu, S_i = -gamma_i^mu n^nu T_munu, S_ij = T_ij (METHOD.md 5.2).
"""

import numba
import numpy as np
from numba import prange

from stages.spacetime.mesh import tensor_parity

BSSN_FIELDS = ("W", "gt_xx", "gt_xy", "gt_xz", "gt_yy", "gt_yz", "gt_zz", "K",
               "At_xx", "At_xy", "At_xz", "At_yy", "At_yz", "At_zz", "Gt_x", "Gt_y", "Gt_z",
               "alpha", "beta_x", "beta_y", "beta_z")
NVAR = len(BSSN_FIELDS)
BSSN_PARITY = tensor_parity(BSSN_FIELDS)  # (NVAR, 3) signs under the mirror planes
# offsets of each group in a level array
W, GT, K, AT, GAM, ALPHA, BETA = 0, 1, 7, 8, 14, 17, 18

SOURCE_FIELDS = ("rho", "S_x", "S_y", "S_z", "S_xx", "S_xy", "S_xz", "S_yy", "S_yz", "S_zz")
NSOURCE = len(SOURCE_FIELDS)
RHO, S_VEC, S_TEN = 0, 1, 4

# (i, j) -> index of a symmetric tensor's component among the six stored ones (xx xy xz yy yz zz)
SYM = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]], dtype=np.int64)
PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))

# Minkowski in Cartesian coordinates with alpha = 1, beta = 0
FLAT = np.array([1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0] + [0.0] * 10 + [1.0, 0.0, 0.0, 0.0])


def flat(shape):
    """(NVAR, *shape) level array of flat space."""
    return np.ascontiguousarray(np.broadcast_to(FLAT[:, None, None, None], (NVAR, *shape)))


def _sym33(c):
    """(3, 3, ...) full tensor from the six stored components (6, ...)."""
    return np.array([[c[SYM[i, j]] for j in range(3)] for i in range(3)])


def _det_inv(g):
    """det and inverse of a (3, 3, ...) symmetric tensor field, by cofactors."""
    c = np.array([[g[(i + 1) % 3, (j + 1) % 3] * g[(i + 2) % 3, (j + 2) % 3]
                   - g[(i + 1) % 3, (j + 2) % 3] * g[(i + 2) % 3, (j + 1) % 3]
                   for j in range(3)] for i in range(3)])
    det = g[0, 0] * c[0, 0] + g[0, 1] * c[0, 1] + g[0, 2] * c[0, 2]
    return det, c / det  # cofactor matrix is symmetric for symmetric g, so c^T = c


def _weights(offsets, h):
    """First-derivative weights on the given integer offsets (exact for polynomials of degree
    < len(offsets)), from the Vandermonde system sum_m w_m m^p = p! delta_p1."""
    o = np.asarray(offsets, dtype=np.float64)
    A = o[None, :] ** np.arange(o.size)[:, None]
    rhs = np.zeros(o.size)
    rhs[1] = 1.0
    return np.linalg.solve(A, rhs) / h


def derivative_everywhere(f, axis, order, h):
    """d f / d x_axis at order `order` on every point of a 3-d array: the centred stencil where
    it fits and a stencil of the same width shifted inwards near the faces, so fields filled
    analytically everywhere (ghosts included) get derivatives everywhere."""
    f = np.moveaxis(np.asarray(f, dtype=np.float64), axis, 0)
    n = f.shape[0]
    M = order // 2
    if n < order + 1:
        raise ValueError(f"need at least {order + 1} points along axis {axis}, not {n}")
    out = np.empty_like(f)
    centred = {4: (1.0, -8.0, 0.0, 8.0, -1.0), 6: (-1.0, 9.0, -45.0, 0.0, 45.0, -9.0, 1.0)}
    wc = np.array(centred[order]) / ({4: 12.0, 6: 60.0}[order] * h)
    mid = slice(M, n - M)
    out[mid] = sum(wc[m + M] * f[M + m: n - M + m] for m in range(-M, M + 1))
    for i in list(range(M)) + list(range(n - M, n)):
        start = min(max(i - M, 0), n - order - 1)
        offs = np.arange(start, start + order + 1) - i
        w = _weights(offs, h)
        out[i] = sum(w[q] * f[i + offs[q]] for q in range(order + 1))
    return np.moveaxis(out, 0, axis)


def conformal_connection(gt, dx, order=4):
    """Gt^i = -d_j gt^ij (3, nx, ny, nz) from the six conformal metric components (6, ...) by
    finite differences at `order` on every point (derivative_everywhere)."""
    dx = np.broadcast_to(np.asarray(dx, dtype=np.float64), (3,))
    _, gtu = _det_inv(_sym33(gt))
    return np.array([-sum(derivative_everywhere(gtu[i, j], j, order, dx[j]) for j in range(3))
                     for i in range(3)])


def adm_to_bssn(adm, kij, dx, order=4, out=None):
    """BSSN level array (NVAR, nx, ny, nz) from the ADM fields (10, ...) in the order of
    stages.spacetime.mesh.ADM_FIELDS (alpha, beta^i, gamma_ij) and K_ij (6, ...). Gt^i comes
    from finite differences of gt^ij at the RHS's order (conformal_connection)."""
    adm = np.asarray(adm, dtype=np.float64)
    kij = np.asarray(kij, dtype=np.float64)
    if adm.shape[0] != 10 or kij.shape != (6, *adm.shape[1:]):
        raise ValueError(f"ADM fields (10, ...) and K_ij (6, ...) expected, not {adm.shape} "
                         f"and {kij.shape}")
    u = np.empty((NVAR, *adm.shape[1:])) if out is None else out
    gam = adm[4:10]
    det, gu = _det_inv(_sym33(gam))
    if not np.all(det > 0.0):
        raise ValueError("the spatial metric is not positive definite everywhere")
    w = det ** (-1.0 / 6.0)
    trk = sum(gu[i, j] * kij[SYM[i, j]] for i in range(3) for j in range(3))
    u[W] = w
    for p in range(6):
        u[GT + p] = w * w * gam[p]
        u[AT + p] = w * w * (kij[p] - gam[p] * trk / 3.0)
    u[K] = trk
    u[GAM:GAM + 3] = conformal_connection(u[GT:GT + 6], dx, order)
    u[ALPHA] = adm[0]
    u[BETA:BETA + 3] = adm[1:4]
    return u


def bssn_to_adm(u):
    """(adm (10, ...) in mesh.ADM_FIELDS order, K_ij (6, ...)) from a BSSN level array:
    gamma_ij = gt_ij / W^2, K_ij = (At_ij + gt_ij K / 3) / W^2."""
    u = np.asarray(u, dtype=np.float64)
    adm = np.empty((10, *u.shape[1:]))
    adm[0] = u[ALPHA]
    adm[1:4] = u[BETA:BETA + 3]
    iw2 = 1.0 / (u[W] * u[W])
    adm[4:10] = u[GT:GT + 6] * iw2
    kij = (u[AT:AT + 6] + u[GT:GT + 6] * u[K] / 3.0) * iw2
    return adm, kij


@numba.njit(cache=True, parallel=True)
def _enforce(u):
    nx, ny, nz = u.shape[1], u.shape[2], u.shape[3]
    for i in prange(nx):
        g = np.empty(6)
        a = np.empty(6)
        for j in range(ny):
            for k in range(nz):
                for p in range(6):
                    g[p] = u[GT + p, i, j, k]
                    a[p] = u[AT + p, i, j, k]
                c00 = g[3] * g[5] - g[4] * g[4]
                c01 = g[2] * g[4] - g[1] * g[5]
                c02 = g[1] * g[4] - g[2] * g[3]
                det = g[0] * c00 + g[1] * c01 + g[2] * c02
                s = det ** (-1.0 / 3.0)  # det(s g) = s^3 det = 1
                for p in range(6):
                    g[p] *= s
                    u[GT + p, i, j, k] = g[p]
                # inverse of the rescaled metric (det 1): the cofactors
                i00 = g[3] * g[5] - g[4] * g[4]
                i01 = g[2] * g[4] - g[1] * g[5]
                i02 = g[1] * g[4] - g[2] * g[3]
                i11 = g[0] * g[5] - g[2] * g[2]
                i12 = g[1] * g[2] - g[0] * g[4]
                i22 = g[0] * g[3] - g[1] * g[1]
                tr = (i00 * a[0] + i11 * a[3] + i22 * a[5]
                      + 2.0 * (i01 * a[1] + i02 * a[2] + i12 * a[4]))
                for p in range(6):
                    u[AT + p, i, j, k] = a[p] - g[p] * tr / 3.0


def enforce_constraints(u):
    """In place, on every point: gt_ij <- gt_ij / det(gt)^(1/3) so det gt = 1, then
    At_ij <- At_ij - gt_ij gt^kl At_kl / 3 so At is trace-free (METHOD.md 5.2; McLachlan's
    EnforceEverywhere, after each substep). W, K and Gt^i are left as they are."""
    if u.ndim != 4 or u.shape[0] != NVAR or u.dtype != np.float64 or not u.flags.c_contiguous:
        raise ValueError(f"a C-contiguous float64 BSSN level array ({NVAR}, nx, ny, nz) expected")
    _enforce(u)
    return u

