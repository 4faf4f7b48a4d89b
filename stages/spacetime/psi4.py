"""The Weyl scalar psi4 from the 3+1 fields on the mesh, sampled on extraction spheres and
decomposed into spin-weight -2 spherical harmonics (GW.md C.1).

Tetrad: Baker, Campanelli & Lousto 2002 (PRD 65, 044001), sec. V.A, eqs. (5.6)-(5.7), as in
WeylScal4 and NRPy: seed vectors about the origin v1 = (-y, x + 1e-15, 0) (azimuthal),
v2 = (x, y, z) (radial), v3^a = sqrt(gamma) gamma^ad eps_dbc v1^b v2^c (polar), Gram-Schmidt
with gamma_ij in the order phi, r, theta, then n = (u - e_r)/sqrt2, m = (e_th + i e_ph)/sqrt2
with u the unit normal.

psi4 in 3+1 form, vacuum (Weyl = Riemann; the matter terms vanish at extraction radii), with
K_ij = -d_t gamma_ij / (2 alpha) + ... (the sign of our BSSN) and n = nn u + n_s, nn = 1/sqrt2:
    R(n, mb, n, mb) = Rp_ijkl n_s^i mb^j n_s^k mb^l + 2 nn Ro_jkl mb^j n_s^k mb^l
                      + nn^2 Rojo_jl mb^j mb^l,
    Rp_ijkl = R_ijkl + K_ik K_jl - K_il K_jk                       (Gauss),
    Ro_jkl  = D_k K_jl - D_l K_jk                                  (Codazzi),
    Rojo_jl = R_jl - K_jp K^p_l + K K_jl                           (Ricci equation, vacuum).
We store psi4 = -R(n, mb, n, mb): with MTW's sign conventions an outgoing TT wave has
R_0i0j = -hdd_ij / 2, so this is psi4 = hdd_+ - i hdd_x, the convention of the NR catalogs and
of kuibit (h_+ = h_thth of the TT strain); the Teukolsky wave fixes it in the tests (GW.md C.3).

Derivatives are centred differences at the evolution's order; psi4 is evaluated only at the
grid points that the sphere interpolation reads (a few shells per radius), then interpolated by
tensor-product Lagrange polynomials of `INTERP` points per axis. On a mirror-symmetric mesh a
point across a symmetry plane takes the conjugate value: a reflection x_d -> -x_d maps
m -> -mb or mb (th^ or ph^ flips), so psi4(Px) = conj(psi4(x)) in a reflection-symmetric
spacetime.
"""

import math

import numba
import numpy as np
from numba import prange

from stages.errors import UserInputError
from stages.physics.harmonics import decompose, modes_list, sphere_grid
from stages.spacetime import bssn_vars as bv
from stages.spacetime.fd import d1, d2

INTERP = 6  # Lagrange points per axis: 5th-degree interpolation, error O(dx^6)
_S = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]], dtype=np.int64)


@numba.njit(cache=True)
def _inverse(g, inv):
    """det g, with its inverse written into inv."""
    a, b, c, d, e, f = g[0, 0], g[0, 1], g[0, 2], g[1, 1], g[1, 2], g[2, 2]
    det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    inv[0, 0] = (d * f - e * e) / det
    inv[0, 1] = inv[1, 0] = (c * e - b * f) / det
    inv[0, 2] = inv[2, 0] = (b * e - c * d) / det
    inv[1, 1] = (a * f - c * c) / det
    inv[1, 2] = inv[2, 1] = (b * c - a * e) / det
    inv[2, 2] = (a * d - b * b) / det
    return det


@numba.njit(cache=True)
def _dot(g, a, b):
    s = 0.0
    for i in range(3):
        for j in range(3):
            s += g[i, j] * a[i] * b[j]
    return s


@numba.njit(cache=True)
def _tetrad(g, gi, det, x, y, z, v, mb):
    """The BCL tetrad at (x, y, z): v[0] = e_ph, v[1] = e_r, v[2] = e_th (v (4, 3) scratch, row
    3 a work vector); mb = (e_th - i e_ph)/sqrt2 (complex (3,))."""
    e_ph, e_r, e_th, w = v[0], v[1], v[2], v[3]
    e_ph[0], e_ph[1], e_ph[2] = -y, x + 1e-15, 0.0
    e_r[0], e_r[1], e_r[2] = x, y, z
    # eps_dbc v1^b v2^c (lowered-index cross product), raised with sqrt(gamma) gamma^ad
    w[0] = e_ph[1] * e_r[2] - e_ph[2] * e_r[1]
    w[1] = e_ph[2] * e_r[0] - e_ph[0] * e_r[2]
    w[2] = e_ph[0] * e_r[1] - e_ph[1] * e_r[0]
    sq = math.sqrt(det)
    for a in range(3):
        e_th[a] = sq * (gi[a, 0] * w[0] + gi[a, 1] * w[1] + gi[a, 2] * w[2])
    e_ph /= math.sqrt(_dot(g, e_ph, e_ph))
    e_r -= _dot(g, e_r, e_ph) * e_ph
    e_r /= math.sqrt(_dot(g, e_r, e_r))
    c_ph, c_r = _dot(g, e_th, e_ph), _dot(g, e_th, e_r)
    e_th -= c_ph * e_ph + c_r * e_r
    e_th /= math.sqrt(_dot(g, e_th, e_th))
    s = 1.0 / math.sqrt(2.0)
    for a in range(3):
        mb[a] = s * (e_th[a] - 1j * e_ph[a])


@numba.njit(cache=True)
def _psi4_point(f, i, j, k, x, y, z, idx, order, g, kk, dg, ddg, dk, gi, G1, G2, R, ric, ku,
                v, mb):
    """psi4 at grid point (i, j, k), position (x, y, z); the rest are scratch arrays."""
    for a in range(3):
        for b in range(3):
            p = _S[a, b]
            g[a, b] = f[p, i, j, k]
            kk[a, b] = f[6 + p, i, j, k]
            for c in range(3):
                dg[a, b, c] = d1(f, p, i, j, k, c, order) * idx
                dk[a, b, c] = d1(f, 6 + p, i, j, k, c, order) * idx
                for d in range(c, 3):
                    ddg[a, b, c, d] = d2(f, p, i, j, k, c, d, order) * idx * idx
                    ddg[a, b, d, c] = ddg[a, b, c, d]
    det = _inverse(g, gi)
    # Christoffel symbols of the first (G1_kij) and second (G2^m_ij) kind
    for c in range(3):
        for a in range(3):
            for b in range(3):
                G1[c, a, b] = 0.5 * (dg[c, b, a] + dg[c, a, b] - dg[a, b, c])
    for m in range(3):
        for a in range(3):
            for b in range(3):
                s = 0.0
                for c in range(3):
                    s += gi[m, c] * G1[c, a, b]
                G2[m, a, b] = s
    # Riemann R_abcd = (g_ad,bc + g_bc,ad - g_ac,bd - g_bd,ac)/2 + g_pq (G^p_bc G^q_ad - G^p_bd G^q_ac)
    for a in range(3):
        for b in range(3):
            for c in range(3):
                for d in range(3):
                    s = 0.5 * (ddg[a, d, b, c] + ddg[b, c, a, d] - ddg[b, d, a, c]
                               - ddg[a, c, b, d])
                    for p in range(3):
                        s += G1[p, a, d] * G2[p, b, c] - G1[p, a, c] * G2[p, b, d]
                    R[a, b, c, d] = s
    for b in range(3):
        for d in range(3):
            s = 0.0
            for a in range(3):
                for c in range(3):
                    s += gi[a, c] * R[a, b, c, d]
            ric[b, d] = s
            ku[b, d] = gi[b, 0] * kk[0, d] + gi[b, 1] * kk[1, d] + gi[b, 2] * kk[2, d]  # K^b_d
    trk = ku[0, 0] + ku[1, 1] + ku[2, 2]
    _tetrad(g, gi, det, x, y, z, v, mb)
    sn = -1.0 / math.sqrt(2.0)  # n_s = -e_r / sqrt2, nn = 1/sqrt2
    nn = 1.0 / math.sqrt(2.0)
    e_r = v[1]
    psi = 0j
    for jj in range(3):
        for ll in range(3):
            mm = mb[jj] * mb[ll]
            kkl = kk[jj, 0] * ku[0, ll] + kk[jj, 1] * ku[1, ll] + kk[jj, 2] * ku[2, ll]
            psi += nn * nn * (ric[jj, ll] - kkl + trk * kk[jj, ll]) * mm  # Ricci equation
            for kq in range(3):
                dkk = dk[jj, ll, kq] - dk[jj, kq, ll]  # Codazzi: D_k K_jl - D_l K_jk
                for p in range(3):
                    dkk += -G2[p, kq, jj] * kk[p, ll] + G2[p, ll, jj] * kk[p, kq]
                psi += 2.0 * nn * dkk * sn * e_r[kq] * mm
                for ii in range(3):
                    rp = R[ii, jj, kq, ll] + kk[ii, kq] * kk[jj, ll] - kk[ii, ll] * kk[jj, kq]
                    psi += rp * sn * sn * e_r[ii] * e_r[kq] * mm  # Gauss
    return -psi


@numba.njit(cache=True, parallel=True)
def _psi4_at(f, points, origin, dx, order, chunks):
    n = points.shape[0]
    out = np.empty(n, dtype=np.complex128)
    idx = 1.0 / dx
    for c in prange(chunks):
        g, kk, gi = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
        ric, ku = np.empty((3, 3)), np.empty((3, 3))
        dg, dk = np.empty((3, 3, 3)), np.empty((3, 3, 3))
        G1, G2 = np.empty((3, 3, 3)), np.empty((3, 3, 3))
        ddg, R = np.empty((3, 3, 3, 3)), np.empty((3, 3, 3, 3))
        v, mb = np.empty((4, 3)), np.empty(3, dtype=np.complex128)
        for q in range(c * n // chunks, (c + 1) * n // chunks):
            i, j, k = points[q, 0], points[q, 1], points[q, 2]
            out[q] = _psi4_point(f, i, j, k, origin[0] + i * dx, origin[1] + j * dx,
                                 origin[2] + k * dx, idx, order, g, kk, dg, ddg, dk, gi, G1,
                                 G2, R, ric, ku, v, mb)
    return out


def psi4_at(f, points, origin, dx, order):
    """psi4 (complex) at the grid points `points` (n, 3) of one level; f (12, nx, ny, nz) holds
    gamma_ij then K_ij (six components each, bssn_vars.PAIRS order). Parallel over chunks of
    points, each with its own scratch tensors (nothing is allocated per point)."""
    chunks = max(1, min(len(points), 8 * numba.get_num_threads()))
    return _psi4_at(f, points, origin, dx, order, chunks)


def physical_fields(u):
    """(12, nx, ny, nz): gamma_ij and K_ij of a BSSN level array."""
    adm, kij = bv.bssn_to_adm(u)
    return np.ascontiguousarray(np.concatenate([adm[4:10], kij]))


def _lagrange(s):
    """Weights (n, INTERP) of the points 0..INTERP-1 at fractional positions s (n,)."""
    nodes = np.arange(INTERP, dtype=np.float64)
    w = np.ones((len(s), INTERP))
    for a in range(INTERP):
        for b in range(INTERP):
            if a != b:
                w[:, a] *= (s - nodes[b]) / (nodes[a] - nodes[b])
    return w


class Sphere:
    """One extraction sphere: its level, interpolation stencils and the grid points they read."""

    def __init__(self, layout, radius, n_theta, n_phi, fd_order):
        self.radius, self.n_theta, self.n_phi = radius, n_theta, n_phi
        self.level = self._level(layout, radius, fd_order)
        th, ph, _ = sphere_grid(n_theta, n_phi)
        pos = radius * np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]).T
        origin, dx, g = layout.origin(self.level), layout.dx(self.level), layout.ghost
        self.origin, self.dx = origin, dx
        s = (pos - origin) / dx  # fractional index
        base = np.floor(s).astype(np.int64) - (INTERP // 2 - 1)
        self.weights = [_lagrange(s[:, d] - base[:, d]) for d in range(3)]
        idx = base[:, :, None] + np.arange(INTERP)[None, None, :]  # (n, 3, INTERP)
        flips = np.zeros(idx.shape, dtype=np.int64)
        for d, mirrored in enumerate(layout.mirrored):
            if mirrored:  # index i of x < 0 mirrors to 2g - 1 - i
                below = idx[:, d] < g
                idx[:, d] = np.where(below, 2 * g - 1 - idx[:, d], idx[:, d])
                flips[:, d] = below
        ii, jj, kk = np.broadcast_arrays(idx[:, 0, :, None, None], idx[:, 1, None, :, None],
                                         idx[:, 2, None, None, :])
        self.conj = ((flips[:, 0, :, None, None] + flips[:, 1, None, :, None]
                      + flips[:, 2, None, None, :]) % 2).astype(bool)
        triples = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1)
        self.points, self.inverse = np.unique(triples, axis=0, return_inverse=True)
        self.inverse = self.inverse.reshape(ii.shape)

    @staticmethod
    def _level(layout, radius, fd_order):
        """The finest level whose interior holds the sphere and its interpolation stencils."""
        margin = INTERP // 2 + 1
        for level in reversed(range(layout.levels)):
            if radius + margin * layout.dx(level) <= layout.half_width(level):
                return level
        largest = layout.half_width(0) - margin * layout.dx(0)
        raise UserInputError(f"the extraction radius {radius:g} does not fit the mesh: level 0 "
                             f"reaches {layout.half_width(0):g}, so radii must be <= {largest:g}")

    def samples(self, fields, fd_order):
        """psi4 at the sphere's nodes (n_theta * n_phi,) from the level's physical_fields."""
        vals = psi4_at(fields, self.points, self.origin, self.dx, fd_order)
        p = vals[self.inverse]
        p = np.where(self.conj, np.conj(p), p)
        wx, wy, wz = self.weights
        return np.einsum("nabc,na,nb,nc->n", p, wx, wy, wz)


class Extraction:
    """psi4 modes (l <= l_max, spin weight -2) on spheres of the given coordinate radii."""

    def __init__(self, layout, radii, l_max=4, n_theta=16, n_phi=32, fd_order=4):
        if l_max < 2:
            raise UserInputError(f"gw.l_max must be >= 2, not {l_max}")
        if n_theta < l_max + 3 or n_phi < 2 * l_max + 2:
            raise UserInputError(f"gw.n_theta >= l_max + 3 and gw.n_phi >= 2 l_max + 2 are needed "
                                 f"to resolve l <= {l_max}, not {n_theta} x {n_phi}")
        self.radii = np.array(sorted(radii), dtype=np.float64)
        self.l_max, self.n_theta, self.n_phi, self.fd_order = l_max, n_theta, n_phi, fd_order
        self.modes = modes_list(l_max)
        self.spheres = [Sphere(layout, r, n_theta, n_phi, fd_order) for r in self.radii]

    def __call__(self, u):
        """(radii, modes) complex psi4^{lm}(r) of the state u (levels, NVAR, ...)."""
        fields = {lev: physical_fields(u[lev]) for lev in {s.level for s in self.spheres}}
        samples = np.array([s.samples(fields[s.level], self.fd_order) for s in self.spheres])
        return decompose(samples, -2, self.l_max, self.n_theta, self.n_phi)
