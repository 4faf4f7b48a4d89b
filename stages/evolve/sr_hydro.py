"""Right-hand side of special-relativistic SPH (Rosswog 2010, J. Comput. Phys. 229, 8591).

Per particle a (baryon number nu_a, computing-frame density N_a = sum_b nu_b W_ab(h_a),
Lorentz factor Gamma_a, pressure P_a, coordinate velocity v_a; c = 1):
    dS_a/dt   = -sum_b nu_b [ P_a/N_a^2 G^a_ab + P_b/N_b^2 G^b_ab ]                 + dissipation
    de_hat/dt = -sum_b nu_b [ P_a/N_a^2 v_b.G^a_ab + P_b/N_b^2 v_a.G^b_ab ]         + dissipation
(METHOD.md 2.3 with sqrt(-g) = 1). G^a_ab replaces grad_a W_ab(h_a): either that kernel gradient,
or the matrix-inversion ("integral approximation") gradient of Rosswog 2015,
    G^a_ab = C_a (r_b - r_a) W_ab(h_a),  C_a = [sum_b V_b (r_b - r_a)(r_b - r_a)^T W_ab(h_a)]^-1,
V_b = nu_b/N_b, which is exact for linear functions. Both keep the pair terms antisymmetric, so
momentum and energy are conserved to round-off.

Dissipation (Rosswog 2010 sec. 2.4 with the slope-limited reconstruction of Rosswog 2020b;
METHOD.md 2.4): with e_ab = (r_a - r_b)/|r_a - r_b|, line-of-sight quantities built from
velocities and internal energies reconstructed to the pair midpoint,
    S*   = Gamma* E v_par,   eps* = S* v_par + (1 + u)/Gamma*,   Gamma* = (1 - v_par^2)^-1/2,
    Pi_ab    = -(K_ab v_sig,ab / Nbar_ab) (S*_a - S*_b),
    Omega_ab = -(K_ab v_sig,ab / Nbar_ab) (eps*_a - eps*_b),
    (dS_a/dt)_diss   = -sum_b nu_b Pi_ab Gbar_ab,
    (de_a/dt)_diss   = -sum_b nu_b Omega_ab e_ab . Gbar_ab,     Gbar_ab = (G^a_ab + G^b_ab)/2,
K_ab = (K_a + K_b)/2, Nbar_ab = (N_a + N_b)/2, v_sig,ab the larger of the two particles' extreme
characteristic speeds along e_ab (Rosswog 2010 eq. 30). eps* carries the line-of-sight total
energy, so the energy term moves the viscous work to the right particle. Its internal-energy
part u_a - u_b acts as a conductivity; at the signal speed it conducts heat even in a fluid at
rest, which drains a stratified star in hydrostatic equilibrium. With conduct_at_rest = False
that part is taken at v_sig,u = |(v_a - v_b).e_ab| instead (Price 2008, J. Comput. Phys. 227,
10040; Wadsley, Veeravalli & Couchman 2008), which vanishes in equilibrium and not in shocks.
Reconstruction (Rosswog 2020b): q_a^rec = q_a - Phi_ab (grad q)_a . x_ab / 2 and
q_b^rec = q_b + Phi_ab (grad q)_b . x_ab / 2, x_ab = r_a - r_b, with the van Leer type limiter
Phi_ab = max(0, min(1, 4 A/(1 + A)^2)), damped as exp(-((eta - 0.3)/0.2)^2) for pairs closer
than eta = 0.3 smoothing lengths. For v, A = (x.grad v_a.x)/(x.grad v_b.x) as in R20b; u is
limited by its own slopes, A = (grad u_a.x)/(grad u_b.x): a velocity-based limiter vanishes in a
fluid at rest, which would leave the u difference of a stratified star in eps* and make the
dissipation conduct heat out of a star in equilibrium.
"""

import math

import numba
import numpy as np
from numba import prange

from stages.physics import eos as eosmod
from stages.physics.kernels import dw_dr, w
from stages.physics.metric import fill_sym3, sym3_cofactors

ETA_CRIT, ETA_FOLD = 0.3, 0.2  # Rosswog 2020b limiter constants (METHOD.md 2.4)
MATRIX, KERNEL = 0, 1


@numba.njit(cache=True)
def _inverse3(t, out):
    """Inverse of the symmetric 3x3 matrix t into out; False when it is close to singular."""
    det, c00, c01, c02, c11, c12, c22 = sym3_cofactors(t[0, 0], t[0, 1], t[0, 2], t[1, 1],
                                                      t[1, 2], t[2, 2])
    scale = (t[0, 0] + t[1, 1] + t[2, 2]) / 3.0
    if not (abs(det) > 1e-10 * scale * scale * scale):
        return False
    fill_sym3(out, 1.0 / det, c00, c01, c02, c11, c12, c22)
    return True


@numba.njit(cache=True, parallel=True)
def gradients(n_real, pos, vol, h, offsets, indices, kid, mode, v, u):
    """Correction matrices C_a (with a flag where tau_a is singular) and the gradients of v and u.

    Returns (cmat (M,3,3), use_matrix (M,) bool, grad_v (n,3,3) with grad_v[a, i, k] = d_k v^i,
    grad_u (n,3)). Only the first n_real rows are computed; callers copy them to images.
    One pass over the pairs: with G^a_ab = C_a d W_ab, d = r_b - r_a, the gradient of q is
    C_a applied to the moments sum_b V_b (q_b - q_a) d W_ab, which accumulate beside tau_a
    from the same kernel values. A singular tau_a (or mode KERNEL) takes a second pass with the
    kernel gradient."""
    m = pos.shape[0]
    cmat = np.zeros((m, 3, 3))
    use_matrix = np.zeros(m, dtype=np.bool_)
    grad_v = np.zeros((n_real, 3, 3))
    grad_u = np.zeros((n_real, 3))
    for a in prange(n_real):
        tau = np.zeros((3, 3))
        mv = np.zeros((3, 3))  # mv[i, l] = sum_b V_b (v_b^i - v_a^i) d^l W_ab
        mu = np.zeros(3)
        if mode == MATRIX:
            for j in range(offsets[a], offsets[a + 1]):
                b = indices[j]
                d0 = pos[b, 0] - pos[a, 0]
                d1 = pos[b, 1] - pos[a, 1]
                d2 = pos[b, 2] - pos[a, 2]
                wv = vol[b] * w(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), h[a], kid)
                tau[0, 0] += wv * d0 * d0
                tau[0, 1] += wv * d0 * d1
                tau[0, 2] += wv * d0 * d2
                tau[1, 1] += wv * d1 * d1
                tau[1, 2] += wv * d1 * d2
                tau[2, 2] += wv * d2 * d2
                for i in range(3):
                    dv = wv * (v[b, i] - v[a, i])
                    mv[i, 0] += dv * d0
                    mv[i, 1] += dv * d1
                    mv[i, 2] += dv * d2
                du = wv * (u[b] - u[a])
                mu[0] += du * d0
                mu[1] += du * d1
                mu[2] += du * d2
            use_matrix[a] = _inverse3(tau, cmat[a])
        if use_matrix[a]:
            c = cmat[a]
            for k in range(3):
                for i in range(3):
                    grad_v[a, i, k] = c[k, 0] * mv[i, 0] + c[k, 1] * mv[i, 1] + c[k, 2] * mv[i, 2]
                grad_u[a, k] = c[k, 0] * mu[0] + c[k, 1] * mu[1] + c[k, 2] * mu[2]
            continue
        for j in range(offsets[a], offsets[a + 1]):
            b = indices[j]
            d0 = pos[a, 0] - pos[b, 0]
            d1 = pos[a, 1] - pos[b, 1]
            d2 = pos[a, 2] - pos[b, 2]
            r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            f = vol[b] * dw_dr(r, h[a], kid) / r  # grad_a W_ab = dW/dr (r_a - r_b)/r
            for i in range(3):
                dv = f * (v[b, i] - v[a, i])
                grad_v[a, i, 0] += dv * d0
                grad_v[a, i, 1] += dv * d1
                grad_v[a, i, 2] += dv * d2
            du = f * (u[b] - u[a])
            grad_u[a, 0] += du * d0
            grad_u[a, 1] += du * d1
            grad_u[a, 2] += du * d2
    return cmat, use_matrix, grad_v, grad_u


@numba.njit(cache=True)
def _max_speed(vpar, v2, cs):
    """Largest |lambda| of the relativistic Euler equations along a direction (Rosswog 2010
    eq. 30): lambda_pm = (vpar (1 - c^2) pm root) / den with den > 0 and root >= 0, so the
    larger modulus is (|vpar| (1 - c^2) + root) / den (the same bits as max(|lp|, |lm|))."""
    c2 = cs * cs
    disc = (1.0 - v2) * (1.0 - v2 * c2 - vpar * vpar * (1.0 - c2))
    root = cs * math.sqrt(max(disc, 0.0))
    return (abs(vpar) * (1.0 - c2) + root) / (1.0 - v2 * c2)


@numba.njit(cache=True)
def _star(vpar, u, n, pc, ec, t):
    """(S*, eps*) of a line-of-sight state; pc, ec: P_cold(n), eps_cold(n)."""
    gs = 1.0 / math.sqrt(1.0 - vpar * vpar)
    E = 1.0 + u + (pc + eosmod.thermal_pressure_given_cold(n, u, ec, t)) / n
    s = gs * E * vpar
    return s, s * vpar + (1.0 + u) / gs


@numba.njit(cache=True)
def _van_leer(qa, qb):
    """Phi = max(0, min(1, 4A/(1 + A)^2)) with A = qa/qb (Rosswog 2020b), written as
    4 qa qb/(qa + qb)^2: symmetric in (qa, qb) to the last bit, so a pair's reconstruction is
    the same from either side; 0 for opposite slopes (an extremum between the particles) and
    where either slope vanishes."""
    if qa * qb <= 0.0:
        return 0.0
    s = qa + qb
    return min(1.0, 4.0 * qa * qb / (s * s))


# The force pass evaluates each pair of real particles once and adds its terms to both (the
# pair terms are antisymmetric); rows are split into this many fixed chunks, each with its own
# accumulator, summed in chunk order afterwards, so results do not depend on the thread count.
_CHUNKS = 16


@numba.njit(cache=True)
def _chunk_bounds(offsets, n_real, chunks):
    """Row boundaries (chunks+1,) that split the first n_real rows into equal numbers of pairs."""
    bounds = np.empty(chunks + 1, np.int64)
    total = offsets[n_real]
    a = 0
    bounds[0] = 0
    for c in range(1, chunks):
        target = (total * c) // chunks
        while a < n_real and offsets[a] < target:
            a += 1
        bounds[c] = a
    bounds[chunks] = n_real
    return bounds


@numba.njit(cache=True, parallel=True)
def forces(n_real, pos, nu, h, N, P, v, u, n, cs, K, cmat, use_matrix, grad_v, grad_u,
           offsets, indices, kid, t, reconstruct, conduct_at_rest):
    """dS/dt (n,3), de_hat/dt (n,) and the signal speed (n,) of the first n_real particles.

    Arrays indexed by neighbour (pos, nu, h, N, P, v, u, n, cs, K, cmat, use_matrix, grad_v,
    grad_u) cover real particles and their periodic images. The pair (a, b) of two real
    particles is evaluated in the row of the smaller index and gives -nu_b F_ab to a and
    +nu_a F_ab to b; a pair with an image is evaluated in the real particle's row for it alone
    (the image's source meets a's image in its own row)."""
    m = n.size
    pc = np.empty(m)  # the cold curve at each particle's density, once, not per pair
    ec = np.empty(m)
    pn = np.empty(m)
    for b in prange(m):
        pc[b] = eosmod.p_cold(n[b], t)
        ec[b] = eosmod.eps_cold(n[b], t)
        pn[b] = P[b] / (N[b] * N[b])
    acc = np.zeros((_CHUNKS, n_real, 5))
    bounds = _chunk_bounds(offsets, n_real, _CHUNKS)
    for c in prange(_CHUNKS):
        ac = acc[c]
        for a in range(bounds[c], bounds[c + 1]):
            _pair_row(a, n_real, pos, nu, h, N, pn, v, u, n, cs, K, cmat, use_matrix, grad_v,
                      grad_u, pc, ec, offsets, indices, kid, t, reconstruct, conduct_at_rest, ac)
    dS = np.empty((n_real, 3))
    de = np.empty(n_real)
    vsig_max = np.empty(n_real)
    for a in prange(n_real):
        s0 = s1 = s2 = s3 = s4 = 0.0
        for c in range(_CHUNKS):
            s0 += acc[c, a, 0]
            s1 += acc[c, a, 1]
            s2 += acc[c, a, 2]
            s3 += acc[c, a, 3]
            s4 = max(s4, acc[c, a, 4])
        dS[a, 0], dS[a, 1], dS[a, 2], de[a], vsig_max[a] = s0, s1, s2, s3, s4
    return dS, de, vsig_max


@numba.njit(cache=True, inline="always")  # a call per pair costs 40 % of the pass
def _pair_gradient(c, hc, r, d0, d1, d2, cmat, use_matrix, kid):
    """G^c_ab with the smoothing length h_c of particle c, d = r_b - r_a: C_c d W_ab(h_c), or
    the kernel gradient dW/dr(h_c) (r_a - r_b)/r where C_c is singular."""
    if use_matrix[c]:
        wc = w(r, hc, kid)
        return ((cmat[c, 0, 0] * d0 + cmat[c, 0, 1] * d1 + cmat[c, 0, 2] * d2) * wc,
                (cmat[c, 1, 0] * d0 + cmat[c, 1, 1] * d1 + cmat[c, 1, 2] * d2) * wc,
                (cmat[c, 2, 0] * d0 + cmat[c, 2, 1] * d1 + cmat[c, 2, 2] * d2) * wc)
    f = -dw_dr(r, hc, kid) / r
    return f * d0, f * d1, f * d2


@numba.njit(cache=True)
def _pair_row(a, n_real, pos, nu, h, N, pn, v, u, n, cs, K, cmat, use_matrix, grad_v, grad_u,
              pc, ec, offsets, indices, kid, t, reconstruct, conduct_at_rest, ac):
    """The pairs of row a with b > a (or b an image) into the accumulator ac (n_real, 5):
    dS (3), de_hat, and the largest signal speed. G^a_ab = C_a (r_b - r_a) W_ab(h_a) and
    G^b_ab = C_b (r_b - r_a) W_ab(h_b) (= -G^b_ba), or the kernel gradients (module doc)."""
    xa0, xa1, xa2 = pos[a, 0], pos[a, 1], pos[a, 2]
    ha = h[a]
    pa = pn[a]
    va0, va1, va2 = v[a, 0], v[a, 1], v[a, 2]
    v2a = va0 * va0 + va1 * va1 + va2 * va2
    nua = nu[a]
    for j in range(offsets[a], offsets[a + 1]):
        b = indices[j]
        real_b = b < n_real
        if real_b and b < a:
            continue
        d0 = pos[b, 0] - xa0
        d1 = pos[b, 1] - xa1
        d2 = pos[b, 2] - xa2
        r = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        hb = h[b]
        ga0, ga1, ga2 = _pair_gradient(a, ha, r, d0, d1, d2, cmat, use_matrix, kid)
        gb0, gb1, gb2 = _pair_gradient(b, hb, r, d0, d1, d2, cmat, use_matrix, kid)
        pb = pn[b]
        vb0, vb1, vb2 = v[b, 0], v[b, 1], v[b, 2]
        f0 = pa * ga0 + pb * gb0
        f1 = pa * ga1 + pb * gb1
        f2 = pa * ga2 + pb * gb2
        en = pa * (vb0 * ga0 + vb1 * ga1 + vb2 * ga2) + pb * (va0 * gb0 + va1 * gb1 + va2 * gb2)
        # --- dissipation along e_ab = (r_a - r_b)/r, from the states reconstructed to the midpoint
        x0, x1, x2 = -d0, -d1, -d2
        inv_r = 1.0 / r
        e0, e1, e2 = x0 * inv_r, x1 * inv_r, x2 * inv_r
        ua, ub = u[a], u[b]
        ra0, ra1, ra2 = va0, va1, va2
        rb0, rb1, rb2 = vb0, vb1, vb2
        if reconstruct:
            gva0 = grad_v[a, 0, 0] * x0 + grad_v[a, 0, 1] * x1 + grad_v[a, 0, 2] * x2
            gva1 = grad_v[a, 1, 0] * x0 + grad_v[a, 1, 1] * x1 + grad_v[a, 1, 2] * x2
            gva2 = grad_v[a, 2, 0] * x0 + grad_v[a, 2, 1] * x1 + grad_v[a, 2, 2] * x2
            gvb0 = grad_v[b, 0, 0] * x0 + grad_v[b, 0, 1] * x1 + grad_v[b, 0, 2] * x2
            gvb1 = grad_v[b, 1, 0] * x0 + grad_v[b, 1, 1] * x1 + grad_v[b, 1, 2] * x2
            gvb2 = grad_v[b, 2, 0] * x0 + grad_v[b, 2, 1] * x1 + grad_v[b, 2, 2] * x2
            dua = grad_u[a, 0] * x0 + grad_u[a, 1] * x1 + grad_u[a, 2] * x2
            dub = grad_u[b, 0] * x0 + grad_u[b, 1] * x1 + grad_u[b, 2] * x2
            eta = r / max(ha, hb)
            damp = 1.0
            if eta < ETA_CRIT:
                damp = math.exp(-((eta - ETA_CRIT) / ETA_FOLD) ** 2)
            phi = damp * _van_leer(x0 * gva0 + x1 * gva1 + x2 * gva2, x0 * gvb0 + x1 * gvb1 + x2 * gvb2)
            phi_u = damp * _van_leer(dua, dub)
            if phi > 0.0 or phi_u > 0.0:
                hp, hu = 0.5 * phi, 0.5 * phi_u
                ra0, ra1, ra2 = va0 - hp * gva0, va1 - hp * gva1, va2 - hp * gva2
                rb0, rb1, rb2 = vb0 + hp * gvb0, vb1 + hp * gvb1, vb2 + hp * gvb2
                ua -= hu * dua
                ub += hu * dub
                if (ua < 0.0 or ub < 0.0 or ra0 * ra0 + ra1 * ra1 + ra2 * ra2 >= 1.0
                        or rb0 * rb0 + rb1 * rb1 + rb2 * rb2 >= 1.0):
                    ua, ub = u[a], u[b]
                    ra0, ra1, ra2 = va0, va1, va2
                    rb0, rb1, rb2 = vb0, vb1, vb2
        sa, epsa = _star(ra0 * e0 + ra1 * e1 + ra2 * e2, ua, n[a], pc[a], ec[a], t)
        sb, epsb = _star(rb0 * e0 + rb1 * e1 + rb2 * e2, ub, n[b], pc[b], ec[b], t)
        v2b = vb0 * vb0 + vb1 * vb1 + vb2 * vb2
        vsig = max(_max_speed(va0 * e0 + va1 * e1 + va2 * e2, v2a, cs[a]),
                   _max_speed(vb0 * e0 + vb1 * e1 + vb2 * e2, v2b, cs[b]))
        kn = (K[a] + K[b]) / (N[a] + N[b])
        pi_ab = -kn * vsig * (sa - sb)
        if conduct_at_rest:
            om_ab = -kn * vsig * (epsa - epsb)
        else:
            vsig_u = abs((va0 - vb0) * e0 + (va1 - vb1) * e1 + (va2 - vb2) * e2)
            om_ab = -kn * (vsig * (epsa - epsb - (ua - ub)) + vsig_u * (ua - ub))
        gx = 0.5 * (ga0 + gb0)
        gy = 0.5 * (ga1 + gb1)
        gz = 0.5 * (ga2 + gb2)
        f0 += pi_ab * gx
        f1 += pi_ab * gy
        f2 += pi_ab * gz
        en += om_ab * (e0 * gx + e1 * gy + e2 * gz)
        nb = nu[b]
        ac[a, 0] -= nb * f0
        ac[a, 1] -= nb * f1
        ac[a, 2] -= nb * f2
        ac[a, 3] -= nb * en
        ac[a, 4] = max(ac[a, 4], vsig)
        if real_b:
            ac[b, 0] += nua * f0
            ac[b, 1] += nua * f1
            ac[b, 2] += nua * f2
            ac[b, 3] += nua * en
            ac[b, 4] = max(ac[b, 4], vsig)
