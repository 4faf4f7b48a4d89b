"""BSSN right-hand side and constraints on one mesh level (METHOD.md 5.2, 5.3), W method.

Equations (Shibata & Nakamura 1995, Baumgarte & Shapiro 1999, as in METHOD.md 5.2 with
phi = -ln(W)/2, so 6 d_j phi = -3 d_j W / W; variables in stages.spacetime.bssn_vars), with
Lie-derivative advection beta^k d_k upwinded (fd.d1_upwind) and all other derivatives centred:

  d_t W     = W (alpha K - d_k beta^k) / 3 + beta^k d_k W
  d_t gt_ij = -2 alpha At_ij + beta^k d_k gt_ij + gt_ik d_j beta^k + gt_jk d_i beta^k
              - (2/3) gt_ij d_k beta^k
  d_t K     = -gamma^ij D_i D_j alpha + alpha (At_ij At^ij + K^2/3) + 4 pi alpha (rho + S)
              + beta^k d_k K
  d_t At_ij = [ -W^2 D_i D_j alpha + alpha (W^2 R_ij - 8 pi W^2 S_ij) ]^TF
              + alpha (K At_ij - 2 At_ik At^k_j) + beta^k d_k At_ij + At_ik d_j beta^k
              + At_jk d_i beta^k - (2/3) At_ij d_k beta^k
  d_t Gt^i  = -2 At^ij d_j alpha + 2 alpha ( Gt^i_jk At^jk - (2/3) gt^ij d_j K
              - 8 pi gt^ij S_j - 3 At^ij d_j W / W ) + beta^j d_j Gt^i - Gd^j d_j beta^i
              + (2/3) Gd^i d_j beta^j + (1/3) gt^il d_l d_j beta^j + gt^lj d_l d_j beta^i

with indices of At raised by gt^ij, S = gamma^ij S_ij = W^2 gt^ij S_ij, [X]^TF = X_ij -
gt_ij gt^kl X_kl / 3, and the conformal decomposition
  W^2 D_i D_j alpha = W^2 (d_i d_j alpha - Gt^k_ij d_k alpha)
                      + W (d_i W d_j alpha + d_j W d_i alpha - gt_ij gt^kl d_k W d_l alpha)
  W^2 R_ij = W^2 Rt_ij + W (Dt_i Dt_j W + gt_ij gt^kl Dt_k Dt_l W) - 2 gt_ij gt^kl d_k W d_l W
  Rt_ij = -(1/2) gt^lm d_l d_m gt_ij + gt_k(i d_j) Gt^k + Gd^k Gt_(ij)k
          + gt^lm (Gt^k_li Gt_jkm + Gt^k_lj Gt_ikm + Gt^k_im Gt_klj)
written with W^2 R_ij so no 1/W appears there (the W-method form of Marronetti et al. 2008).
Gd^i = gt^jk Gt^i_jk is computed from the metric; following Alcubierre et al. 2003 and
McLachlan (METHOD.md 5.2) the evolved Gt^i is used only where it is differentiated (d_j Gt^k in
Rt_ij) and Gd^i in the undifferentiated terms.

Gauge (Alcubierre et al. 2003; moving punctures: Campanelli et al. 2006, van Meter et al. 2006),
as McLachlan writes it with SPHINCS_BSSN's parameters (METHOD.md 5.2):
  d_t alpha  = -f alpha^n K [+ beta^k d_k alpha]      f = 2, n = 1: 1+log;  f = 1, n = 2: harmonic
  d_t beta^i = C (Gt^i - eta beta^i) [+ beta^k d_k beta^i]      C = shift_gamma_coeff = 3/4
(the first-order "integrated" Gamma driver, no B^i; with this normalisation the shift is damped
at the rate C eta, so the often-quoted d_t beta^i = (3/4) Gt^i - eta' beta^i is eta' = C eta;
SPHINCS has eta = beta_driver = 1 and no advection terms).

Constraints (diagnostics, on interior points):
  H   = gt^ij W^2 R_ij + (2/3) K^2 - At_ij At^ij - 16 pi rho
  M_i = gt^jk (Dt_k At_ij - 3 At_ij d_k W / W) - (2/3) d_i K - 8 pi S_i
  G^i = Gt^i - Gd^i

Machinery (DESIGN.md, NRPy/Kranc habit): the RHS is one numba kernel, a prange loop over
x-y lines of interior points, each line taken through four passes whose scratch (about 50 kB a
line) stays in the core's cache from one pass to the next:
  pass 1a _first_line: first derivatives and the upwinded advection terms beta^k d_k u of
         every variable;
  pass 1b _second_line: second derivatives of W, gt_ij, alpha, beta^i;
  pass 2 _geometry_line: gt^ij, Gt^k_ij, Gd^i, W^2 R_ij;
  pass 3 _evolution_line: the right-hand sides;
then fd.add_dissipation: Kreiss-Oliger, eps_ko sum_a Q_a u added to every variable; with
`ko_lapse` the strength rises where the lapse is small (`lapse_dissipation`). (Until
2026-12-22 each pass swept a slab of x-planes before the next began, its scratch up to 64 MB:
the fused loop was 1.22x faster on one thread, measured side by side.) The constraints take
passes 1a-2 the same way.
The stencil passes call the fd helpers with the axes spelt out as constants: the offsets then
fold and the innermost loop vectorises (a loop over the axis made them about 10x slower).
numba's cache of these kernels is keyed on this file, not on fd.py, whose helpers they inline:
a change there needs this file touched (or the cache cleared) to take effect.
Ghost points of `out` are never written: filling them is the caller's job (boundaries,
prolongation). The puncture must not sit on a point (W > 0): cell-centred meshes ensure that.
"""

import math

import numba
import numpy as np
from numba import prange

from stages.spacetime import bssn_vars as bv
from stages.spacetime import fd

# variable and source offsets (bssn_vars), as module constants numba freezes into the kernels
W, GT, K, AT, GAM, ALPHA, BETA = bv.W, bv.GT, bv.K, bv.AT, bv.GAM, bv.ALPHA, bv.BETA
NVAR, NSOURCE, RHO, S_VEC, S_TEN, SYM = bv.NVAR, bv.NSOURCE, bv.RHO, bv.S_VEC, bv.S_TEN, bv.SYM

GHOST = fd.MAX_REACH  # the interior along z starts here (the kernels use it as a constant)
# variables whose second derivatives pass 1b takes, and their slot in the d2 scratch
SECOND = np.array([W, GT, GT + 1, GT + 2, GT + 3, GT + 4, GT + 5, ALPHA, BETA, BETA + 1,
                   BETA + 2], dtype=np.int64)
Q_W, Q_GT, Q_ALPHA, Q_BETA = 0, 1, 7, 8
NSECOND = SECOND.size
PA = np.array([0, 0, 0, 1, 1, 2], dtype=np.int64)  # pair p -> (a, b), a <= b
PB = np.array([0, 1, 2, 1, 2, 2], dtype=np.int64)
# geometry scratch: gt^ij (6), Gt^k_ij (3 x 6), Gd^i (3), W^2 R_ij (6)
G_GTU, G_CHR, G_GD, G_RIC = 0, 6, 24, 27
NGEO = 33
NCON = 7  # H, M_x, M_y, M_z, G^x, G^y, G^z
FOUR_PI = 4.0 * math.pi
# fused multiply-add, reassociation and reciprocals, but NaN and inf semantics kept (a
# non-finite state must still show as one)
FAST = {"contract", "reassoc", "arcp", "nsz"}


@numba.njit(cache=True, inline="always", fastmath=FAST)
def _first_line(u, i, j, nzi, inv_dx, order, d1, adv):
    # One variable at a time along the line, so the stencils stream through a few lines of
    # one grid function; the axes are spelt out as constants (not a loop variable), k starts at
    # the constant GHOST and the outputs are contiguous in k: the k loop vectorises.
    for v in range(u.shape[0]):
        for kk in range(nzi):
            k = GHOST + kk
            d1[3 * v, kk] = fd.d1(u, v, i, j, k, 0, order) * inv_dx[0]
            d1[3 * v + 1, kk] = fd.d1(u, v, i, j, k, 1, order) * inv_dx[1]
            d1[3 * v + 2, kk] = fd.d1(u, v, i, j, k, 2, order) * inv_dx[2]
            # beta D_upwind = beta (D+ + D-)/2 + |beta| (D+ - D-)/2: no branch
            # (McLachlan's symmetric/antisymmetric split)
            b0 = u[BETA, i, j, k]
            b1 = u[BETA + 1, i, j, k]
            b2 = u[BETA + 2, i, j, k]
            f0 = fd.d1_upwind(u, v, i, j, k, 0, order, True)
            r0 = fd.d1_upwind(u, v, i, j, k, 0, order, False)
            f1 = fd.d1_upwind(u, v, i, j, k, 1, order, True)
            r1 = fd.d1_upwind(u, v, i, j, k, 1, order, False)
            f2 = fd.d1_upwind(u, v, i, j, k, 2, order, True)
            r2 = fd.d1_upwind(u, v, i, j, k, 2, order, False)
            adv[v, kk] = ((b0 * (f0 + r0) + abs(b0) * (f0 - r0)) * inv_dx[0]
                          + (b1 * (f1 + r1) + abs(b1) * (f1 - r1)) * inv_dx[1]
                          + (b2 * (f2 + r2) + abs(b2) * (f2 - r2)) * inv_dx[2]) * 0.5


@numba.njit(cache=True, inline="always")
def _second_line(u, i, j, nzi, inv_dx, order, d2):
    xx, xy, xz = inv_dx[0] * inv_dx[0], inv_dx[0] * inv_dx[1], inv_dx[0] * inv_dx[2]
    yy, yz, zz = inv_dx[1] * inv_dx[1], inv_dx[1] * inv_dx[2], inv_dx[2] * inv_dx[2]
    for q in range(SECOND.size):
        v = SECOND[q]
        for kk in range(nzi):
            k = GHOST + kk
            d2[6 * q, kk] = fd.d2(u, v, i, j, k, 0, 0, order) * xx
            d2[6 * q + 1, kk] = fd.d2(u, v, i, j, k, 0, 1, order) * xy
            d2[6 * q + 2, kk] = fd.d2(u, v, i, j, k, 0, 2, order) * xz
            d2[6 * q + 3, kk] = fd.d2(u, v, i, j, k, 1, 1, order) * yy
            d2[6 * q + 4, kk] = fd.d2(u, v, i, j, k, 1, 2, order) * yz
            d2[6 * q + 5, kk] = fd.d2(u, v, i, j, k, 2, 2, order) * zz


# line scratch of pass 2: Gt_a(bc) (18 rows, 6 a + pair), Dt_a Dt_b W (6), the two W scalars
_T_GL, _T_DDW, _T_LAPW, _T_DW2, _T_ACC = 0, 18, 24, 25, 26
_NGEO_TMP = 27
# weight of a symmetric pair in a full contraction (off-diagonal pairs appear twice)
PW = np.array([1.0, 2.0, 2.0, 1.0, 2.0, 1.0])


@numba.njit(cache=True, fastmath=FAST)
def _geometry_line(u, i, j, n, d1, d2, g, t):
    """Pass 2 on one line, term by term with the points of the line innermost (every k loop is
    a short vectorisable sweep over rows of d1, d2, g and the scratch t)."""
    for kk in range(n):  # gt^ij
        k = GHOST + kk
        g00, g01, g02 = u[GT, i, j, k], u[GT + 1, i, j, k], u[GT + 2, i, j, k]
        g11, g12, g22 = u[GT + 3, i, j, k], u[GT + 4, i, j, k], u[GT + 5, i, j, k]
        c00 = g11 * g22 - g12 * g12
        c01 = g02 * g12 - g01 * g22
        c02 = g01 * g12 - g02 * g11
        r = 1.0 / (g00 * c00 + g01 * c01 + g02 * c02)
        g[G_GTU, kk] = c00 * r
        g[G_GTU + 1, kk] = c01 * r
        g[G_GTU + 2, kk] = c02 * r
        g[G_GTU + 3, kk] = (g00 * g22 - g02 * g02) * r
        g[G_GTU + 4, kk] = (g01 * g02 - g00 * g12) * r
        g[G_GTU + 5, kk] = (g00 * g11 - g01 * g01) * r
    for a in range(3):  # Gt_abc = (d_c gt_ab + d_b gt_ac - d_a gt_bc) / 2
        for p in range(6):
            b, c = PA[p], PB[p]
            r1 = 3 * (GT + SYM[a, b]) + c
            r2 = 3 * (GT + SYM[a, c]) + b
            r3 = 3 * (GT + p) + a
            row = _T_GL + 6 * a + p
            for kk in range(n):
                t[row, kk] = 0.5 * (d1[r1, kk] + d1[r2, kk] - d1[r3, kk])
    for c in range(3):  # Gt^c_p = gt^cm Gt_mp
        u0, u1, u2 = G_GTU + SYM[c, 0], G_GTU + SYM[c, 1], G_GTU + SYM[c, 2]
        for p in range(6):
            row = G_CHR + 6 * c + p
            for kk in range(n):
                g[row, kk] = (g[u0, kk] * t[_T_GL + p, kk] + g[u1, kk] * t[_T_GL + 6 + p, kk]
                              + g[u2, kk] * t[_T_GL + 12 + p, kk])
    for a in range(3):  # Gd^a = gt^p Gt^a_p
        row = G_GD + a
        for kk in range(n):
            g[row, kk] = 0.0
        for p in range(6):
            for kk in range(n):
                g[row, kk] += PW[p] * g[G_GTU + p, kk] * g[G_CHR + 6 * a + p, kk]
    for p in range(6):  # Dt_a Dt_b W and the contractions of the W terms
        for kk in range(n):
            t[_T_DDW + p, kk] = (d2[6 * Q_W + p, kk]
                                 - g[G_CHR + p, kk] * d1[3 * W, kk]
                                 - g[G_CHR + 6 + p, kk] * d1[3 * W + 1, kk]
                                 - g[G_CHR + 12 + p, kk] * d1[3 * W + 2, kk])
    for kk in range(n):
        t[_T_LAPW, kk] = 0.0
        t[_T_DW2, kk] = 0.0
    for p in range(6):
        a, b = PA[p], PB[p]
        for kk in range(n):
            t[_T_LAPW, kk] += PW[p] * g[G_GTU + p, kk] * t[_T_DDW + p, kk]
            t[_T_DW2, kk] += PW[p] * g[G_GTU + p, kk] * d1[3 * W + a, kk] * d1[3 * W + b, kk]
    for p in range(6):  # W^2 R_ij (module doc)
        a, b = PA[p], PB[p]
        acc = _T_ACC
        for kk in range(n):
            t[acc, kk] = 0.0
        for q in range(6):
            for kk in range(n):
                t[acc, kk] -= 0.5 * PW[q] * g[G_GTU + q, kk] * d2[6 * (Q_GT + p) + q, kk]
        for c in range(3):
            ga, gb = GT + SYM[c, a], GT + SYM[c, b]
            da, db = 3 * (GAM + c) + a, 3 * (GAM + c) + b
            la, lb = _T_GL + 6 * a + SYM[b, c], _T_GL + 6 * b + SYM[a, c]
            for kk in range(n):
                k = GHOST + kk
                # gt_k(i d_j) Gt^k with the evolved Gt^k; Gd^k Gt_(ij)k
                t[acc, kk] += 0.5 * (u[ga, i, j, k] * d1[db, kk] + u[gb, i, j, k] * d1[da, kk]
                                     + g[G_GD + c, kk] * (t[la, kk] + t[lb, kk]))
            for l in range(3):
                for m in range(3):
                    lm = G_GTU + SYM[l, m]
                    x1, y1 = G_CHR + 6 * c + SYM[l, a], _T_GL + 6 * b + SYM[c, m]
                    x2, y2 = G_CHR + 6 * c + SYM[l, b], _T_GL + 6 * a + SYM[c, m]
                    x3, y3 = G_CHR + 6 * c + SYM[a, m], _T_GL + 6 * c + SYM[l, b]
                    for kk in range(n):
                        t[acc, kk] += g[lm, kk] * (g[x1, kk] * t[y1, kk] + g[x2, kk] * t[y2, kk]
                                                   + g[x3, kk] * t[y3, kk])
        row = G_RIC + p
        gab = GT + p
        for kk in range(n):
            k = GHOST + kk
            w = u[W, i, j, k]
            gt_ab = u[gab, i, j, k]
            g[row, kk] = (w * w * t[acc, kk] + w * (t[_T_DDW + p, kk] + gt_ab * t[_T_LAPW, kk])
                          - 2.0 * gt_ab * t[_T_DW2, kk])


# line scratch of pass 3: At^i_j (9, 3 i + j), At^ij (6), W^2 D_i D_j alpha (6), X_ij (6), and
# the scalars div beta, At_ij At^ij, gt^ij d_i W d_j alpha, their traces, 1/W
_E_ATM, _E_ATU, _E_DDA, _E_X = 0, 9, 15, 21
_E_DIVB, _E_ATAT, _E_DWDA, _E_TRDDA, _E_TRS, _E_TRX, _E_RHO = 27, 28, 29, 30, 31, 32, 33
_NEVO_TMP = 34


@numba.njit(cache=True, fastmath=FAST)
def _evolution_line(u, i, j, n, d1, d2, ad, g, src, matter, hf, hn, shift_c, eta,
                    advect_lapse, advect_shift, out, t):
    """Pass 3 on one line, term by term with the points of the line innermost (as pass 2)."""
    for kk in range(n):
        t[_E_DIVB, kk] = (d1[3 * BETA, kk] + d1[3 * (BETA + 1) + 1, kk]
                          + d1[3 * (BETA + 2) + 2, kk])
        t[_E_RHO, kk] = src[RHO, i, j, GHOST + kk] if matter else 0.0
    for a in range(3):  # At^a_b = gt^ac At_cb
        for b in range(3):
            row = _E_ATM + 3 * a + b
            u0, u1, u2 = G_GTU + SYM[a, 0], G_GTU + SYM[a, 1], G_GTU + SYM[a, 2]
            a0, a1, a2 = AT + SYM[0, b], AT + SYM[1, b], AT + SYM[2, b]
            for kk in range(n):
                k = GHOST + kk
                t[row, kk] = (g[u0, kk] * u[a0, i, j, k] + g[u1, kk] * u[a1, i, j, k]
                              + g[u2, kk] * u[a2, i, j, k])
    for kk in range(n):
        t[_E_ATAT, kk] = 0.0
        t[_E_DWDA, kk] = 0.0
        t[_E_TRDDA, kk] = 0.0
        t[_E_TRS, kk] = 0.0
        t[_E_TRX, kk] = 0.0
    for p in range(6):  # At^ab = At^a_c gt^cb, At_ab At^ab, gt^ab d_a W d_b alpha
        a, b = PA[p], PB[p]
        row = _E_ATU + p
        m0, m1, m2 = _E_ATM + 3 * a, _E_ATM + 3 * a + 1, _E_ATM + 3 * a + 2
        u0, u1, u2 = G_GTU + SYM[0, b], G_GTU + SYM[1, b], G_GTU + SYM[2, b]
        wa, wb, la, lb = 3 * W + a, 3 * W + b, 3 * ALPHA + a, 3 * ALPHA + b
        for kk in range(n):
            s = t[m0, kk] * g[u0, kk] + t[m1, kk] * g[u1, kk] + t[m2, kk] * g[u2, kk]
            t[row, kk] = s
            t[_E_ATAT, kk] += PW[p] * u[AT + p, i, j, GHOST + kk] * s
            t[_E_DWDA, kk] += 0.5 * PW[p] * g[G_GTU + p, kk] * (
                d1[wa, kk] * d1[lb, kk] + d1[wb, kk] * d1[la, kk])
    for p in range(6):  # W^2 D_a D_b alpha, its trace, the trace of S_ij
        a, b = PA[p], PB[p]
        row = _E_DDA + p
        wa, wb, la, lb = 3 * W + a, 3 * W + b, 3 * ALPHA + a, 3 * ALPHA + b
        for kk in range(n):
            k = GHOST + kk
            w = u[W, i, j, k]
            s = (d2[6 * Q_ALPHA + p, kk] - g[G_CHR + p, kk] * d1[3 * ALPHA, kk]
                 - g[G_CHR + 6 + p, kk] * d1[3 * ALPHA + 1, kk]
                 - g[G_CHR + 12 + p, kk] * d1[3 * ALPHA + 2, kk])
            dda = w * w * s + w * (d1[wa, kk] * d1[lb, kk] + d1[wb, kk] * d1[la, kk]
                                   - u[GT + p, i, j, k] * t[_E_DWDA, kk])
            t[row, kk] = dda
            t[_E_TRDDA, kk] += PW[p] * g[G_GTU + p, kk] * dda
            if matter:
                t[_E_TRS, kk] += PW[p] * g[G_GTU + p, kk] * w * w * src[S_TEN + p, i, j, k]
    for kk in range(n):
        k = GHOST + kk
        w = u[W, i, j, k]
        trk = u[K, i, j, k]
        alpha = u[ALPHA, i, j, k]
        out[W, i, j, k] = w * (alpha * trk - t[_E_DIVB, kk]) / 3.0 + ad[W, kk]
        out[K, i, j, k] = (-t[_E_TRDDA, kk] + alpha * (t[_E_ATAT, kk] + trk * trk / 3.0)
                           + FOUR_PI * alpha * (t[_E_RHO, kk] + t[_E_TRS, kk]) + ad[K, kk])
        out[ALPHA, i, j, k] = -hf * alpha**hn * trk + (ad[ALPHA, kk] if advect_lapse else 0.0)
    for p in range(6):  # X_ij = -W^2 D_i D_j alpha + alpha (W^2 R_ij - 8 pi W^2 S_ij), its trace
        for kk in range(n):
            k = GHOST + kk
            w = u[W, i, j, k]
            sij = src[S_TEN + p, i, j, k] if matter else 0.0
            x = -t[_E_DDA + p, kk] + u[ALPHA, i, j, k] * (g[G_RIC + p, kk]
                                                           - 2.0 * FOUR_PI * w * w * sij)
            t[_E_X + p, kk] = x
            t[_E_TRX, kk] += PW[p] * g[G_GTU + p, kk] * x
    for p in range(6):  # gt_ij and At_ij
        a, b = PA[p], PB[p]
        for kk in range(n):
            k = GHOST + kk
            alpha = u[ALPHA, i, j, k]
            divb = t[_E_DIVB, kk]
            lie_g = 0.0
            lie_a = 0.0
            aa = 0.0
            for c in range(3):
                dcb = d1[3 * (BETA + c) + b, kk]  # d_b beta^c
                dca = d1[3 * (BETA + c) + a, kk]
                lie_g += u[GT + SYM[a, c], i, j, k] * dcb + u[GT + SYM[b, c], i, j, k] * dca
                lie_a += u[AT + SYM[a, c], i, j, k] * dcb + u[AT + SYM[b, c], i, j, k] * dca
                aa += u[AT + SYM[a, c], i, j, k] * t[_E_ATM + 3 * c + b, kk]
            gt_ab = u[GT + p, i, j, k]
            at_ab = u[AT + p, i, j, k]
            out[GT + p, i, j, k] = (-2.0 * alpha * at_ab + ad[GT + p, kk] + lie_g
                                    - 2.0 / 3.0 * gt_ab * divb)
            out[AT + p, i, j, k] = (t[_E_X + p, kk] - gt_ab * t[_E_TRX, kk] / 3.0
                                    + alpha * (u[K, i, j, k] * at_ab - 2.0 * aa)
                                    + ad[AT + p, kk] + lie_a - 2.0 / 3.0 * at_ab * divb)
    for a in range(3):  # Gt^a and beta^a
        for kk in range(n):
            k = GHOST + kk
            alpha = u[ALPHA, i, j, k]
            inv_w = 1.0 / u[W, i, j, k]
            r = 2.0 / 3.0 * g[G_GD + a, kk] * t[_E_DIVB, kk] + ad[GAM + a, kk]
            for p in range(6):  # 2 alpha Gt^a_bc At^bc
                r += 2.0 * alpha * PW[p] * g[G_CHR + 6 * a + p, kk] * t[_E_ATU + p, kk]
            for b in range(3):
                atu_ab = t[_E_ATU + SYM[a, b], kk]
                gtu_ab = g[G_GTU + SYM[a, b], kk]
                sb = src[S_VEC + b, i, j, k] if matter else 0.0
                r += -2.0 * atu_ab * d1[3 * ALPHA + b, kk]
                r += 2.0 * alpha * (-2.0 / 3.0 * gtu_ab * d1[3 * K + b, kk]
                                    - 2.0 * FOUR_PI * gtu_ab * sb
                                    - 3.0 * atu_ab * d1[3 * W + b, kk] * inv_w)
                r += -g[G_GD + b, kk] * d1[3 * (BETA + a) + b, kk]
                ddb = 0.0  # d_b d_c beta^c
                for c in range(3):
                    ddb += d2[6 * (Q_BETA + c) + SYM[b, c], kk]
                    r += g[G_GTU + SYM[b, c], kk] * d2[6 * (Q_BETA + a) + SYM[b, c], kk]
                r += gtu_ab * ddb / 3.0
            out[GAM + a, i, j, k] = r
            out[BETA + a, i, j, k] = (shift_c * (u[GAM + a, i, j, k] - eta * u[BETA + a, i, j, k])
                                      + (ad[BETA + a, kk] if advect_shift else 0.0))


@numba.njit(cache=True, fastmath=FAST)
def _constraints_line(u, i, j, nzi, d1, g, src, matter, out, gtu, at, chr_):
    """H, M_i and G^i on one line (module doc); gtu, at (3, 3) and chr_ (3, 3, 3) scratch."""
    for kk in range(nzi):
        k = GHOST + kk
        w = u[W, i, j, k]
        trk = u[K, i, j, k]
        for a in range(3):
            for b in range(3):
                p = SYM[a, b]
                at[a, b] = u[AT + p, i, j, k]
                gtu[a, b] = g[G_GTU + p, kk]
                for c in range(3):
                    chr_[c, a, b] = g[G_CHR + 6 * c + p, kk]
        ric = 0.0
        atat = 0.0
        for a in range(3):
            for b in range(3):
                ric += gtu[a, b] * g[G_RIC + SYM[a, b], kk]
                for c in range(3):
                    for m in range(3):
                        atat += gtu[a, c] * gtu[b, m] * at[a, b] * at[c, m]
        h = ric + 2.0 / 3.0 * trk * trk - atat
        if matter:
            h -= 4.0 * FOUR_PI * src[RHO, i, j, k]
        out[0, i, j, k] = h
        inv_w = 1.0 / w
        for a in range(3):
            m_i = -2.0 / 3.0 * d1[3 * K + a, kk]
            if matter:
                m_i -= 2.0 * FOUR_PI * src[S_VEC + a, i, j, k]
            for b in range(3):
                for c in range(3):
                    # Dt_c At_ab = d_c At_ab - Gt^l_ca At_lb - Gt^l_cb At_al
                    dat = d1[3 * (AT + SYM[a, b]) + c, kk]
                    for m in range(3):
                        dat -= chr_[m, c, a] * at[m, b] + chr_[m, c, b] * at[a, m]
                    m_i += gtu[b, c] * (dat - 3.0 * at[a, b] * d1[3 * W + c, kk] * inv_w)
            out[1 + a, i, j, k] = m_i
            out[4 + a, i, j, k] = u[GAM + a, i, j, k] - g[G_GD + a, kk]


_LINES = 8  # lines per parallel task of the fused kernel (its scratch made once per task)


# The fused kernels themselves take no fast-math flags: pass 1b must not reassociate (a
# constant field's second differences cancel exactly), and the function-level flags of a
# fast-math kernel would reach its code once LLVM inlines it. The other passes are compiled
# with FAST as functions of their own, whose instructions keep their flags when inlined; each
# pass is a function compiled once.
@numba.njit(cache=True, fastmath=FAST)
def _first_line_4(u, i, j, nzi, inv_dx, d1, adv):
    _first_line(u, i, j, nzi, inv_dx, 4, d1, adv)


@numba.njit(cache=True, fastmath=FAST)
def _first_line_6(u, i, j, nzi, inv_dx, d1, adv):
    _first_line(u, i, j, nzi, inv_dx, 6, d1, adv)


@numba.njit(cache=True)  # exact cancellation on constants: no reassociation
def _second_line_4(u, i, j, nzi, inv_dx, d2):
    _second_line(u, i, j, nzi, inv_dx, 4, d2)


@numba.njit(cache=True)
def _second_line_6(u, i, j, nzi, inv_dx, d2):
    _second_line(u, i, j, nzi, inv_dx, 6, d2)


@numba.njit(cache=True, inline="always")
def _line_passes(u, i, j, nzi, inv_dx, order, upto, d1, adv, d2, geo, tg):
    """Passes 1a, 1b and 2 of one line, the first `upto` of them (the bench's breakdown)."""
    if order == 4:  # a literal order in each call: the stencil offsets fold
        _first_line_4(u, i, j, nzi, inv_dx, d1, adv)
        if upto > 1:
            _second_line_4(u, i, j, nzi, inv_dx, d2)
    else:
        _first_line_6(u, i, j, nzi, inv_dx, d1, adv)
        if upto > 1:
            _second_line_6(u, i, j, nzi, inv_dx, d2)
    if upto > 2:
        _geometry_line(u, i, j, nzi, d1, d2, geo, tg)


@numba.njit(cache=True, parallel=True)
def _lines(u, lo, hi, inv_dx, order, src, matter, hf, hn, shift_c, eta, advect_lapse,
           advect_shift, out, upto, constraints):
    """Line by line: passes 1a, 1b, 2, then the right-hand side (pass 3; the first `upto`
    passes, 4 for all) or, with `constraints`, H, M_i and G^i into out. A line's derivatives,
    geometry and scratch (about 50 kB) stay in the core's cache from one pass to the next."""
    nyi = hi[1] - lo[1]
    nzi = hi[2] - lo[2]
    nlines = (hi[0] - lo[0]) * nyi
    for task in prange((nlines + _LINES - 1) // _LINES):
        d1 = np.empty((3 * NVAR, nzi))
        adv = np.empty((NVAR, nzi))
        d2 = np.empty((6 * NSECOND, nzi))
        geo = np.empty((NGEO, nzi))
        tg = np.empty((_NGEO_TMP, nzi))
        te = np.empty((_NEVO_TMP, nzi))
        gtu, at, chr_ = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3, 3))
        for line in range(task * _LINES, min(nlines, (task + 1) * _LINES)):
            i = lo[0] + line // nyi
            j = lo[1] + line - (line // nyi) * nyi
            _line_passes(u, i, j, nzi, inv_dx, order, 3 if constraints else upto, d1, adv, d2,
                         geo, tg)
            if constraints:
                _constraints_line(u, i, j, nzi, d1, geo, src, matter, out, gtu, at, chr_)
            elif upto > 3:
                _evolution_line(u, i, j, nzi, d1, d2, adv, geo, src, matter, hf, hn, shift_c,
                                eta, advect_lapse, advect_shift, out, te)


class Workspace:
    """What every right-hand side on one level shape shares: the interior's bounds and the
    empty sources of vacuum (the fused kernels make their line scratch themselves)."""

    def __init__(self, shape, ghost=GHOST):
        self.shape = tuple(int(n) for n in shape)
        self.ghost = int(ghost)
        self.lo = np.full(3, self.ghost, dtype=np.int64)
        self.hi = np.array(self.shape, dtype=np.int64) - self.ghost
        if np.any(self.hi <= self.lo):
            raise ValueError(f"a level of shape {self.shape} has no interior with ghost {ghost}")
        self.no_sources = np.zeros((NSOURCE, 1, 1, 1))


def _prepare(u, dx, fd_order, ghost, sources, workspace):
    if u.ndim != 4 or u.shape[0] != NVAR:
        raise ValueError(f"a BSSN level array ({NVAR}, nx, ny, nz) expected, not {u.shape}")
    u = np.ascontiguousarray(u, dtype=np.float64)
    fd.reach(fd_order)  # checks the order
    if ghost != GHOST:
        raise ValueError(f"the BSSN kernels take levels with {GHOST} ghost points, not {ghost}")
    ws = workspace
    if ws is None or ws.shape != u.shape[1:] or ws.ghost != ghost:
        ws = Workspace(u.shape[1:], ghost)
    inv_dx = 1.0 / np.broadcast_to(np.asarray(dx, dtype=np.float64), (3,)).copy()
    if sources is None:
        src, matter = ws.no_sources, False
    else:
        src = np.ascontiguousarray(sources, dtype=np.float64)
        if src.shape != (NSOURCE, *u.shape[1:]):
            raise ValueError(f"sources ({NSOURCE}, nx, ny, nz) expected, not {src.shape}")
        matter = True
    return u, ws, inv_dx, src, matter


def lapse_dissipation(alpha, eps, eps_max, threshold, width):
    """The Kreiss-Oliger strength at each point, raised from eps towards eps_max where the
    lapse alpha falls below `threshold`, through the Fermi step

        eps(alpha) = eps + (eps_max - eps) / (1 + exp((alpha - threshold) / (width threshold))).

    SPHINCS_BSSN's template carries eps_diss_max = 1, lapse_threshold = 0.1, fermi_width = 1
    (METHOD.md 5.6, switched off there); the form and the width in units of the threshold are
    our reading (an absolute width of 1 would be no step on alpha in [0, 1]). With those
    values eps is 0.2 + 0.8 (0.73, 0.5, 0.12, 2e-4) at alpha = 0, 0.1, 0.3, 1: the inside of
    a collapse, where the slice's steep gradients form, is damped; the star and the wave
    zone keep eps."""
    x = np.clip((alpha - threshold) / (width * threshold), -700.0, 700.0)
    return eps + (eps_max - eps) / (1.0 + np.exp(x))


def rhs(u, dx, fd_order=4, eta=1.0, eps_ko=0.0, sources=None, out=None, *, harmonic_f=2.0,
        harmonic_n=1.0, shift_gamma_coeff=0.75, advect_lapse=False, advect_shift=False,
        ghost=GHOST, workspace=None, ko_lapse=None):
    """d_t u (NVAR, nx, ny, nz) of a BSSN level array u on its interior points (at least
    `ghost` from each face), with the ghosts of u already filled. dx is the spacing (a number or
    one per axis); sources (NSOURCE, ...) or None for vacuum. Defaults are SPHINCS_BSSN's gauge:
    1+log, Gamma driver with C = 3/4; eps_ko = 0.2 and fd_order = 6 are its template values.
    ko_lapse: None, or (eps_max, threshold, width) of lapse_dissipation.
    A new `out` has zero ghosts; a given one keeps its ghost values."""
    u, ws, inv_dx, src, matter = _prepare(u, dx, fd_order, ghost, sources, workspace)
    if out is None:
        out = np.zeros_like(u)
    elif out.shape != u.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError("out must be a C-contiguous float64 array of the level's shape")
    _lines(u, ws.lo, ws.hi, inv_dx, fd_order, src, matter, float(harmonic_f),
           float(harmonic_n), float(shift_gamma_coeff), float(eta), bool(advect_lapse),
           bool(advect_shift), out, 4, False)
    if ko_lapse is not None:
        field = lapse_dissipation(u[ALPHA], float(eps_ko), *ko_lapse)
        fd.add_dissipation(u, out, float(eps_ko), inv_dx, fd_order, ws.lo, ws.hi, field)
    elif eps_ko:
        fd.add_dissipation(u, out, float(eps_ko), inv_dx, fd_order, ws.lo, ws.hi)
    return out


def constraints(u, dx, fd_order=4, sources=None, out=None, *, ghost=GHOST, workspace=None):
    """(NCON, nx, ny, nz): H, M_x, M_y, M_z, G^x, G^y, G^z on the interior points (ghosts 0)."""
    u, ws, inv_dx, src, matter = _prepare(u, dx, fd_order, ghost, sources, workspace)
    if out is None:
        out = np.zeros((NCON, *u.shape[1:]))
    elif out.shape != (NCON, *u.shape[1:]) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array ({NCON}, nx, ny, nz)")
    _lines(u, ws.lo, ws.hi, inv_dx, fd_order, src, matter, 2.0, 1.0, 0.75, 1.0, False, False,
           out, 4, True)
    return out
