"""Apparent horizons: the outermost marginally trapped surface r = h(theta, phi) about a centre.

On a slice with 3-metric gamma_ij and extrinsic curvature K_ij (sign: K = -nabla_mu n^mu, as
in bssn_vars), a closed surface with outward unit normal s^i has the expansion of its outgoing
null normals (Baumgarte & Shapiro 2010, eq. 7.28; Thornburg 2007, Living Rev. Rel. 10, 3, eq. 1)

    Theta = D_i s^i - K + K_ij s^i s^j = m^ij (D_i D_j F / |DF| - K_ij),
    m^ij = gamma^ij - s^i s^j,  s_i = D_i F / |DF|,  F = r - h(theta, phi),

and an apparent horizon is the outermost surface with Theta = 0. Here r, theta, phi are flat
spherical coordinates about the centre c, and h is a sum of real spherical harmonics up to
l_max. Theta needs the Cartesian gradient and Hessian of F: with q = (r, theta, phi),
x = c + r n(theta, phi) and J^i_a = dx^i/dq^a (rows of J^-1: n, n_theta / r,
n_phi / (r sin^2 theta)),

    d_i F = (J^-1)^a_i F_a,   d_i d_j F = (J^-1)^a_i (J^-1)^b_j (F_ab - d^2x^k/dq^a dq^b d_k F),

with F_a = (1, -h_theta, -h_phi) and F_ab zero but for -h_theta theta, -h_theta phi,
-h_phi phi; D_i D_j F = d_i d_j F - Gamma^k_ij d_k F. The metric, its first derivatives and
K_ij at the surface points come from the mesh by the particles' quintic Hermite interpolation
(stages.coupling.hermite), each point from the finest level that holds it.

The surface is found by Newton's method on the Galerkin residual R_k = oint Theta Y_k dOmega
(Gauss-Legendre in cos theta times the trapezoid in phi, exact for the band-limited products),
with the Jacobian from the pointwise partials of Theta with respect to h and its five angular
derivatives (h by re-interpolating at r + eps, the others algebraically) contracted with the
basis; this is the spectral variant of Thornburg's (2004, CQG 21, 743) Newton method. A seed
comes from the caller (the last find, or a guess radius); `scan` finds one from coordinate
spheres when nothing is known: the outermost radius where the mean expansion changes sign.

Reported per find: area A = oint sqrt(det q) dtheta dphi, the irreducible mass sqrt(A / 16 pi),
the spin from the ratio of polar to equatorial proper circumference matched to Kerr's
(Alcubierre et al. 2005, PRD 72, 124018, sec. IV), the flat rotational vector's angular
momentum J = (1/8 pi) oint phi^i s^j K_ij dA with phi = (-(y - c_y), x - c_x, 0) and
chi_flat = J / M_C^2, the Christodoulou mass M_C^2 = M_irr^2 + J^2 / (4 M_irr^2), the mean,
minimum and maximum coordinate radius, and the residual: max |Theta| on the surface grid. A
find counts when Newton's step has fallen below tol and the residual is below residual_tol
times a sphere's expansion 2 / r: the pointwise expansion is then what the interpolation of
the data leaves (a surface where the data do not hold one never gets there: Newton wanders).
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, sph_harm_y

from stages.coupling import hermite
from stages.spacetime import bssn_vars as bv
from stages.spacetime.mesh import tensor_parity

FIELDS = ("gamma_xx", "gamma_xy", "gamma_xz", "gamma_yy", "gamma_yz", "gamma_zz",
          "K_xx", "K_xy", "K_xz", "K_yy", "K_yz", "K_zz")
PARITY = tensor_parity(FIELDS)
_SYM = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])  # (i, j) -> index of the 6 components


# the BSSN variables a slice needs: the first 14 of bssn_vars.BSSN_FIELDS
_BSSN = bv.BSSN_FIELDS[:14]
assert (_BSSN[bv.W], _BSSN[bv.GT], _BSSN[bv.K], _BSSN[bv.AT]) == ("W", "gt_xx", "K", "At_xx")
BSSN_PARITY = tensor_parity(_BSSN)


class Slice:
    """gamma_ij, d_k gamma_ij and K_ij anywhere on a nested mesh, from fields (levels, 12, ...)
    gamma_ij and K_ij (FIELDS), or with `from_bssn` from the BSSN variables: then W, gt_ij,
    At_ij and K are interpolated, which stay smooth where gamma_ij = gt_ij / W^2 does not (a
    puncture's W ~ r), and

        gamma_ij = gt_ij / W^2,  K_ij = (At_ij + gt_ij K / 3) / W^2,
        d_k gamma_ij = d_k gt_ij / W^2 - 2 gt_ij d_k W / W^3."""

    def __init__(self, layout, fields, bssn=False):
        self.layout = layout
        self.fields = np.ascontiguousarray(fields, dtype=np.float64)
        self.bssn = bssn

    @classmethod
    def from_bssn(cls, layout, u):
        return cls(layout, u[:, :len(_BSSN)], bssn=True)

    def at(self, x):
        """(gamma (n, 3, 3), dgamma (n, 3, 3, 3) as d_k gamma_ij [n, k, i, j], K (n, 3, 3),
        level (n,); -1 where a point is off the mesh)."""
        if not self.bssn:
            v, dv, level = hermite.interpolate_fields(self.fields, self.layout, PARITY, x)
            return v[:, :6][:, _SYM], dv[:, :, :6][:, :, _SYM], v[:, 6:][:, _SYM], level
        v, dv, level = hermite.interpolate_fields(self.fields, self.layout, BSSN_PARITY, x)
        w = v[:, bv.W]
        iw2 = (1.0 / (w * w))[:, None, None]
        gt = v[:, bv.GT:bv.GT + 6][:, _SYM]
        g = gt * iw2
        k = (v[:, bv.AT:bv.AT + 6][:, _SYM] + gt * (v[:, bv.K] / 3.0)[:, None, None]) * iw2
        dgt = dv[:, :, bv.GT:bv.GT + 6][:, :, _SYM]
        dw = dv[:, :, bv.W] / w[:, None]  # d_k W / W
        dg = dgt * iw2[:, None] - 2.0 * gt[:, None] * (dw[:, :, None, None] * iw2[:, None])
        return g, dg, k, level


@dataclass(frozen=True)
class SurfaceGrid:
    """Gauss-Legendre nodes in cos theta times uniform phi, and the real spherical harmonics
    up to l_max with their angular derivatives there."""

    l_max: int
    n_theta: int
    n_phi: int
    theta: np.ndarray = field(repr=False)
    phi: np.ndarray = field(repr=False)
    weight: np.ndarray = field(repr=False)  # quadrature weights of oint f dOmega
    basis: np.ndarray = field(repr=False)  # (6, points, coefficients): Y, Y_t, Y_p, Y_tt, Y_tp, Y_pp

    @classmethod
    def make(cls, l_max, n_theta=None, n_phi=None):
        n_theta = n_theta or l_max + 3
        n_phi = n_phi or 2 * n_theta
        x, w = np.polynomial.legendre.leggauss(n_theta)
        th = np.repeat(np.arccos(x), n_phi)
        ph = np.tile(2 * np.pi * np.arange(n_phi) / n_phi, n_theta)
        weight = np.repeat(w, n_phi) * (2 * np.pi / n_phi)
        return cls(l_max, n_theta, n_phi, th, ph, weight, real_harmonics(l_max, th, ph))

    @property
    def n_coef(self):
        return (self.l_max + 1) ** 2


def real_harmonics(l_max, theta, phi):
    """(6, points, (l_max + 1)^2): the orthonormal real spherical harmonics and their
    derivatives d_theta, d_phi, d_theta^2, d_theta d_phi, d_phi^2 (scipy's complex Y_l^m)."""
    out = np.empty((6, theta.size, (l_max + 1) ** 2))
    col = 0
    for l in range(l_max + 1):
        for m in range(-l, l + 1):
            y, dy, d2y = sph_harm_y(l, abs(m), theta, phi, diff_n=2)
            parts = (y, dy[..., 0], dy[..., 1], d2y[..., 0, 0], d2y[..., 0, 1], d2y[..., 1, 1])
            for s, p in enumerate(parts):
                if m == 0:
                    out[s, :, col] = p.real
                else:
                    out[s, :, col] = np.sqrt(2.0) * (-1) ** m * (p.real if m > 0 else p.imag)
            col += 1
    return out


def _frames(theta, phi):
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    n = np.stack([st * cp, st * sp, ct], axis=-1)
    n_t = np.stack([ct * cp, ct * sp, -st], axis=-1)
    n_p = np.stack([-st * sp, st * cp, np.zeros_like(st)], axis=-1)
    n_tp = np.stack([-ct * sp, ct * cp, np.zeros_like(st)], axis=-1)
    n_pp = np.stack([-st * cp, -st * sp, np.zeros_like(st)], axis=-1)
    return n, n_t, n_p, n_tp, n_pp, st


def expansion(q, theta, phi, g, dg, k):
    """Theta (points,) of the surface r = h with q = (h, h_t, h_p, h_tt, h_tp, h_pp) (6, points)
    at directions (theta, phi), from gamma_ij, d_k gamma_ij, K_ij there (module doc)."""
    h, h_t, h_p, h_tt, h_tp, h_pp = q
    n, n_t, n_p, n_tp, n_pp, st = _frames(theta, phi)
    # rows of J^-1: d q^a / d x^i
    inv = np.stack([n, n_t / h[:, None], n_p / (h * st * st)[:, None]], axis=1)  # [p, a, i]
    grad = inv[:, 0] - h_t[:, None] * inv[:, 1] - h_p[:, None] * inv[:, 2]  # d_i F
    # d^2 x / dq^a dq^b at r = h (a, b over r, theta, phi)
    z = np.zeros_like(n)
    hess_x = np.stack([np.stack([z, n_t, n_p], 1),
                       np.stack([n_t, -h[:, None] * n, h[:, None] * n_tp], 1),
                       np.stack([n_p, h[:, None] * n_tp, h[:, None] * n_pp], 1)], 1)
    f_ab = np.zeros((h.size, 3, 3))
    f_ab[:, 1, 1], f_ab[:, 1, 2], f_ab[:, 2, 2] = -h_tt, -h_tp, -h_pp
    f_ab[:, 2, 1] = f_ab[:, 1, 2]
    f_ab -= np.einsum("pabk,pk->pab", hess_x, grad)
    hess = np.einsum("pai,pbj,pab->pij", inv, inv, f_ab)  # d_i d_j F
    gi = np.linalg.inv(g)
    # Gamma^k_ij d_k F = gi^kl (d_i g_jl + d_j g_il - d_l g_ij) / 2 d_k F
    up = np.einsum("pkl,pk->pl", gi, grad)  # gamma^kl d_k F
    chris = 0.5 * (np.einsum("pijl,pl->pij", dg, up) + np.einsum("pjil,pl->pij", dg, up)
                   - np.einsum("plij,pl->pij", dg, up))
    norm = np.sqrt(np.einsum("pi,pi->p", up, grad))
    s = up / norm[:, None]
    m = gi - np.einsum("pi,pj->pij", s, s)
    return np.einsum("pij,pij->p", m, (hess - chris) / norm[:, None, None] - k)


# a run's record of finds: the group of diagnostics.nc and its variables (dim time)
GROUP = "horizons"
RECORD_KEYS = ("found", "iterations", "area", "M_irr", "chi", "chi_flat", "J", "M_christodoulou",
               "centre_x", "centre_y", "centre_z", "radius_mean", "radius_min", "radius_max",
               "residual")


@dataclass
class Horizon:
    found: bool
    centre: np.ndarray
    coefficients: np.ndarray
    iterations: int
    residual: float
    area: float = np.nan
    M_irr: float = np.nan
    chi: float = np.nan
    J: float = np.nan
    chi_flat: float = np.nan
    M_christodoulou: float = np.nan
    radius_mean: float = np.nan
    radius_min: float = np.nan
    radius_max: float = np.nan
    message: str = ""

    def record(self):
        """The reported quantities as plain floats (a row of a run's horizons record)."""
        keys = ("area", "M_irr", "chi", "chi_flat", "J", "M_christodoulou", "radius_mean",
                "radius_min", "radius_max", "residual")
        out = {k: float(getattr(self, k)) for k in keys}
        out |= {"found": bool(self.found), "iterations": int(self.iterations)}
        out |= {f"centre_{a}": float(c) for a, c in zip("xyz", self.centre, strict=True)}
        return out


class Finder:
    """Apparent-horizon finder on a Slice, spectral in (theta, phi) up to l_max."""

    def __init__(self, l_max=8, n_theta=None, tol=1e-9, max_iter=40, residual_tol=0.1,
                 max_move=0.2):
        self.grid = SurfaceGrid.make(l_max, n_theta)
        self.tol = tol
        self.max_iter = max_iter
        # the largest max |Theta| of a find, in units of a sphere's 2 / r: what the data's
        # interpolation leaves (0.07 on the puncture at t = 0 with dx = M/8)
        self.residual_tol = residual_tol
        self.max_move = max_move  # Newton's largest step, as a part of the smallest radius
        self._bases = {}

    def _surface(self, a):
        """(6, points) h and its angular derivatives for coefficients a."""
        return self.grid.basis @ a

    def _points(self, centre, h):
        n = _frames(self.grid.theta, self.grid.phi)[0]
        return centre + h[:, None] * n

    def theta_on(self, slice_, centre, a):
        """Theta at the surface grid's points, and whether every point is on the mesh."""
        q = self._surface(a)
        g, dg, k, level = slice_.at(self._points(centre, q[0]))
        return expansion(q, self.grid.theta, self.grid.phi, g, dg, k), bool(np.all(level >= 0))

    def sphere(self, radius):
        """Coefficients of the coordinate sphere r = radius."""
        a = np.zeros(self.grid.n_coef)
        a[0] = radius * np.sqrt(4 * np.pi)
        return a

    def find(self, slice_, centre, guess):
        """Newton from `guess` (a radius, or coefficients of an earlier find)."""
        gr = self.grid
        centre = np.asarray(centre, dtype=np.float64)
        a = self.sphere(guess) if np.ndim(guess) == 0 else np.array(guess, dtype=np.float64)
        eps = 1e-6
        theta = None
        for it in range(1, self.max_iter + 1):
            q = self._surface(a)
            if np.any(q[0] <= 0):
                return Horizon(False, centre, a, it, np.inf, message="the surface crossed its centre")
            g, dg, k, level = slice_.at(self._points(centre, q[0]))
            if np.any(level < 0):
                return Horizon(False, centre, a, it, np.inf, message="the surface left the mesh")
            theta = expansion(q, gr.theta, gr.phi, g, dg, k)
            res = gr.basis[0].T @ (gr.weight * theta)
            # pointwise partials of Theta with respect to h (re-interpolated) and its derivatives
            partial = np.empty((6, theta.size))
            qh = q.copy()
            qh[0] += eps * q[0]
            g1, dg1, k1, _ = slice_.at(self._points(centre, qh[0]))
            partial[0] = (expansion(qh, gr.theta, gr.phi, g1, dg1, k1) - theta) / (eps * q[0])
            for s in range(1, 6):
                step = eps * max(1.0, float(np.abs(q[s]).max()))
                qs = q.copy()
                qs[s] += step
                partial[s] = (expansion(qs, gr.theta, gr.phi, g, dg, k) - theta) / step
            jac = np.einsum("sp,spc->pc", partial, gr.basis)
            da = np.linalg.solve(gr.basis[0].T @ (gr.weight[:, None] * jac), -res)
            if res[0] * da[0] > 0:
                # Newton would move the surface along the mean expansion: inside a throat
                # (isotropic Schwarzschild below M/2), where Theta falls outwards. The
                # outermost horizon lies along -Theta (trapped: outwards), as the expansion
                # flow goes (Gundlach 1998): take its step instead
                da = -res
            # damped: no surface point moves by more than a fifth of the smallest radius
            move = np.abs(gr.basis[0] @ da).max() / q[0].min()
            a = a + da * min(1.0, self.max_move / move) if move > 0 else a
            if np.abs(da).max() < self.tol * np.abs(a[0]):
                break
        else:
            return Horizon(False, centre, a, self.max_iter, float(np.abs(theta).max()),
                           message=f"no convergence in {self.max_iter} Newton iterations")
        theta, _ = self.theta_on(slice_, centre, a)
        residual = float(np.abs(theta).max())
        if not residual * (gr.weight @ q[0]) / (8 * np.pi) < self.residual_tol:
            return Horizon(False, centre, a, it, residual,
                           message=f"Newton settled where max |Theta| = {residual:.3g}")
        hz = Horizon(True, centre, a, it, residual)
        self._measure(hz, slice_)
        return hz

    def scan(self, slice_, centre, r_min, r_max, n=40):
        """The outermost coordinate sphere radius in [r_min, r_max] where the mean expansion
        over the sphere changes sign from negative (inside) to positive, or None."""
        radii = np.linspace(r_min, r_max, n)
        mean = []
        for r in radii:
            with np.errstate(invalid="ignore"):  # spheres through a singularity's neighbourhood
                theta, on = self.theta_on(slice_, centre, self.sphere(r))
            mean.append(self.grid.weight @ theta / (4 * np.pi) if on else np.nan)
        mean = np.array(mean)
        for i in range(n - 1, 0, -1):
            if mean[i] > 0 and mean[i - 1] <= 0:
                return float(radii[i - 1] - mean[i - 1] * (radii[i] - radii[i - 1])
                             / (mean[i] - mean[i - 1]))
        return None

    # --- what a found surface measures ---------------------------------------------------
    def _basis(self, theta, phi):
        """real_harmonics at fixed directions, made once per finder (the curves'; the surface
        grid's is the grid's own)."""
        if theta is self.grid.theta:
            return self.grid.basis
        key = (theta.tobytes(), phi.tobytes())
        if key not in self._bases:
            self._bases[key] = real_harmonics(self.grid.l_max, theta, phi)
        return self._bases[key]

    def _tangents(self, centre, a, theta, phi):
        """Points, d x/d theta, d x/d phi of the surface at (theta, phi)."""
        b = self._basis(theta, phi)
        h, h_t, h_p = (b[s] @ a for s in range(3))
        n, n_t, n_p, _, _, _ = _frames(theta, phi)
        x = centre + h[:, None] * n
        return x, h_t[:, None] * n + h[:, None] * n_t, h_p[:, None] * n + h[:, None] * n_p

    def _measure(self, hz, slice_):
        gr, c, a = self.grid, hz.centre, hz.coefficients
        x, e_t, e_p = self._tangents(c, a, gr.theta, gr.phi)
        g, _, k, _ = slice_.at(x)
        qtt = np.einsum("pi,pij,pj->p", e_t, g, e_t)
        qtp = np.einsum("pi,pij,pj->p", e_t, g, e_p)
        qpp = np.einsum("pi,pij,pj->p", e_p, g, e_p)
        da = np.sqrt(qtt * qpp - qtp * qtp) / np.sin(gr.theta)  # dA per dOmega (weights: dOmega)
        hz.area = float(gr.weight @ da)
        hz.M_irr = np.sqrt(hz.area / (16 * np.pi))
        # outward unit normal s^i: along gamma^ij (e_t x e_p)_j, the lowered normal of the tangents
        normal = np.cross(e_t, e_p)
        up = np.einsum("pij,pj->pi", np.linalg.inv(g), normal)
        s = up / np.sqrt(np.einsum("pi,pi->p", up, normal))[:, None]
        rot = np.stack([-(x[:, 1] - c[1]), x[:, 0] - c[0], np.zeros(len(x))], axis=-1)
        hz.J = float(gr.weight @ (np.einsum("pi,pij,pj->p", rot, k, s) * da) / (8 * np.pi))
        hz.M_christodoulou = np.sqrt(hz.M_irr**2 + hz.J**2 / (4 * hz.M_irr**2))
        hz.chi_flat = hz.J / hz.M_christodoulou**2
        hz.chi = self._circumference_spin(slice_, c, a)
        r = gr.basis[0] @ a
        hz.radius_mean = float(gr.weight @ r / (4 * np.pi))
        hz.radius_min, hz.radius_max = float(r.min()), float(r.max())

    def _circumference(self, slice_, c, a, theta, phi, along):
        """Proper length of the surface curve through (theta, phi) points, along 't' or 'p'
        (Gauss-Legendre weights folded into the caller's parameters)."""
        x, e_t, e_p = self._tangents(c, a, theta, phi)
        g = slice_.at(x)[0]
        e = e_t if along == "t" else e_p
        return np.sqrt(np.einsum("pi,pij,pj->p", e, g, e))

    def _circumference_spin(self, slice_, c, a, n=64):
        """chi from C_polar / C_equatorial matched to Kerr's (module doc); nan off its range."""
        u, w = np.polynomial.legendre.leggauss(n)
        t = 0.5 * np.pi * (u + 1)  # theta in (0, pi), weights pi/2 w
        polar = 0.0
        for ph in (0.0, np.pi):
            polar += 0.5 * np.pi * w @ self._circumference(slice_, c, a, t, np.full(n, ph), "t")
        p = np.pi * (u + 1)  # phi in (0, 2 pi), weights pi w
        equator = np.pi * w @ self._circumference(slice_, c, a, np.full(n, 0.5 * np.pi), p, "p")
        return kerr_spin_from_ratio(polar / equator)


def kerr_circumference_ratio(chi):
    """C_polar / C_equatorial of a Kerr horizon of spin chi: with r+ = 1 + sqrt(1 - chi^2)
    (M = 1), C_e = 4 pi, C_p = 4 sqrt(r+^2 + chi^2) E(chi^2 / (r+^2 + chi^2))."""
    rp = 1.0 + np.sqrt(1.0 - chi * chi)
    s = rp * rp + chi * chi
    return 4.0 * np.sqrt(s) * ellipe(chi * chi / s) / (4.0 * np.pi)


def kerr_spin_from_ratio(ratio):
    """chi >= 0 with kerr_circumference_ratio(chi) = ratio (1 at chi = 0, falling); 0 for a
    ratio at or above 1 (within round-off), nan below the extremal value."""
    if ratio >= 1.0 - 1e-12:
        return 0.0
    lo = kerr_circumference_ratio(1.0)
    if ratio < lo:
        return np.nan
    return brentq(lambda c: kerr_circumference_ratio(c) - ratio, 0.0, 1.0, xtol=1e-14)
