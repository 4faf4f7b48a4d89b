"""BSSN right-hand side (stages.spacetime.bssn_rhs), its stencils (fd) and variables (bssn_vars).

* a slow NumPy twin of the RHS and the constraints (whole-array expressions, the same stencils,
  an independent algebraic route: phi = -ln(W)/2 and the physical Christoffels) against the
  numba passes on random smooth data, to 1e-10;
* flat space gives exactly zero; 1e-10 noise on it stays within the stencils' bound;
* exact solutions at the FD order: the gauge wave with harmonic slicing (Alcubierre et al. 2004,
  "apples with apples"), a static Kerr-Schild black hole (every non-gauge variable stationary,
  shift terms included), Schwarzschild's conformally flat slice (Hamiltonian constraint);
* Kreiss-Oliger: polynomials of degree < 2p untouched, the Nyquist mode damped at 1/dx per axis.
Exact time and space derivatives of the exact solutions come from complex steps, f'(x) =
Im f(x + i h) / h with h = 1e-30, exact to rounding.
"""

import math

import numpy as np
import pytest

from stages.spacetime import bssn_rhs as br
from stages.spacetime import bssn_vars as bv
from stages.spacetime import fd
from stages.spacetime.mesh import tensor_parity

G = br.GHOST
SYM = bv.SYM
W, GT, K, AT, GAM, ALPHA, BETA = bv.W, bv.GT, bv.K, bv.AT, bv.GAM, bv.ALPHA, bv.BETA
CS = 1e-30  # complex step
ein = np.einsum


def coords(n, h, corner):
    """Broadcastable (x, y, z), ghosts included, of a block of n[d] interior points with spacing
    h[d] whose first interior point is at corner[d]."""
    return tuple((corner[d] + h[d] * (np.arange(n[d] + 2 * G) - G)).reshape(
        [-1 if e == d else 1 for e in range(3)]) for d in range(3))


def interior(f):
    return f[..., G:-G, G:-G, G:-G]


def order_of(errors, hs):
    e, h = np.asarray(errors), np.asarray(hs)
    return np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])


# ---------------------------------------------------------------- slow twin


class Stencils:
    """The stencils of fd.py as whole-array sums over shifted copies of a field (interior out)."""

    C1 = {4: (8.0, -1.0), 6: (45.0, -9.0, 1.0)}
    DEN1 = {4: 12.0, 6: 60.0}
    C2 = {4: (-30.0, 16.0, -1.0), 6: (-490.0, 270.0, -27.0, 2.0)}
    DEN2 = {4: 12.0, 6: 180.0}
    UP = {4: (-1, (-3.0, -10.0, 18.0, -6.0, 1.0)), 6: (-2, (2.0, -24.0, -35.0, 80.0, -30.0, 8.0,
                                                             -1.0))}

    def __init__(self, order, h):
        self.o = order
        self.h = np.broadcast_to(np.asarray(h, dtype=float), (3,))

    @staticmethod
    def at(f, off):
        return f[tuple(slice(G + o, n - G + o) for o, n in zip(off, f.shape, strict=True))]

    @staticmethod
    def e(a, m, b=None, n=0):
        off = [0, 0, 0]
        off[a] += m
        if b is not None:
            off[b] += n
        return off

    def d1(self, f, a):
        s = sum(c * (self.at(f, self.e(a, m)) - self.at(f, self.e(a, -m)))
                for m, c in enumerate(self.C1[self.o], 1))
        return s / (self.DEN1[self.o] * self.h[a])

    def d2(self, f, a, b):
        if a == b:
            c = self.C2[self.o]
            s = c[0] * self.at(f, (0, 0, 0)) + sum(
                c[m] * (self.at(f, self.e(a, m)) + self.at(f, self.e(a, -m)))
                for m in range(1, len(c)))
            return s / (self.DEN2[self.o] * self.h[a] ** 2)
        c = self.C1[self.o]
        s = sum(cm * cn * (self.at(f, self.e(a, m, b, n)) - self.at(f, self.e(a, m, b, -n))
                           - self.at(f, self.e(a, -m, b, n)) + self.at(f, self.e(a, -m, b, -n)))
                for m, cm in enumerate(c, 1) for n, cn in enumerate(c, 1))
        return s / (self.DEN1[self.o] ** 2 * self.h[a] * self.h[b])

    def upwind(self, f, a, beta_a):
        start, w = self.UP[self.o]
        fwd = sum(c * self.at(f, self.e(a, start + q)) for q, c in enumerate(w))
        bwd = -sum(c * self.at(f, self.e(a, -(start + q))) for q, c in enumerate(w))
        return np.where(beta_a > 0, fwd, bwd) / (self.DEN1[self.o] * self.h[a])

    def ko(self, f, a):
        p = self.o // 2 + 1
        s = sum((-1) ** (q + p) * math.comb(2 * p, q + p) * self.at(f, self.e(a, q))
                for q in range(-p, p + 1))
        return (-1) ** (p + 1) * s / (4**p * self.h[a])


def inv3(g):
    return np.moveaxis(np.linalg.inv(np.moveaxis(g, (0, 1), (-2, -1))), (-2, -1), (0, 1))


def twin_geometry(u, S):
    """Interior fields, their derivatives and the Ricci tensor the slow way."""
    t = {}
    I = lambda v: S.at(u[v], (0, 0, 0))  # noqa: E731
    d = lambda v: np.array([S.d1(u[v], a) for a in range(3)])  # noqa: E731
    dd = lambda v: np.array([[S.d2(u[v], a, b) for b in range(3)] for a in range(3)])  # noqa: E731
    sym = lambda first: np.array([[I(first + SYM[i, j]) for j in range(3)]  # noqa: E731
                                  for i in range(3)])
    t["W"], t["K"], t["alpha"] = I(W), I(K), I(ALPHA)
    t["gt"], t["At"] = sym(GT), sym(AT)
    t["Gt"] = np.array([I(GAM + i) for i in range(3)])
    t["beta"] = np.array([I(BETA + i) for i in range(3)])
    dW, ddW = d(W), dd(W)
    dgt = np.array([[d(GT + SYM[i, j]) for j in range(3)] for i in range(3)])  # [i, j, k]
    ddgt = np.array([[dd(GT + SYM[i, j]) for j in range(3)] for i in range(3)])
    dAt = np.array([[d(AT + SYM[i, j]) for j in range(3)] for i in range(3)])
    t["dGt"] = np.array([d(GAM + k) for k in range(3)])  # [k, a] = d_a Gt^k
    t["dK"], t["dalpha"], t["ddalpha"] = d(K), d(ALPHA), dd(ALPHA)
    t["dbeta"] = np.array([d(BETA + k) for k in range(3)])  # [k, a] = d_a beta^k
    t["ddbeta"] = np.array([dd(BETA + k) for k in range(3)])
    gt, gtu, Wc = t["gt"], inv3(t["gt"]), t["W"]
    t["gtu"] = gtu
    Gl = 0.5 * (dgt + ein("ikj...->ijk...", dgt) - ein("jki...->ijk...", dgt))  # Gt_ijk
    Chr = ein("il...,ljk...->ijk...", gtu, Gl)
    Gd = ein("jk...,ijk...->i...", gtu, Chr)
    # phi-form of the conformal-factor Ricci part (Baumgarte & Shapiro 1999), phi = -ln(W)/2
    dphi = -dW / (2 * Wc)
    ddphi = -ddW / (2 * Wc) + ein("i...,j...->ij...", dW, dW) / (2 * Wc**2)
    DDphi = ddphi - ein("kij...,k...->ij...", Chr, dphi)
    lap_phi = ein("ij...,ij...->...", gtu, DDphi)
    dphi2 = ein("ij...,i...,j...->...", gtu, dphi, dphi)
    Rphi = (-2 * DDphi - 2 * gt * lap_phi + 4 * ein("i...,j...->ij...", dphi, dphi)
            - 4 * gt * dphi2)
    Rt = (-0.5 * ein("lm...,ijlm...->ij...", gtu, ddgt)
          + 0.5 * (ein("ki...,kj...->ij...", gt, t["dGt"])
                   + ein("kj...,ki...->ij...", gt, t["dGt"]))
          + 0.5 * ein("k...,ijk...->ij...", Gd, Gl + ein("jik...->ijk...", Gl))
          + ein("lm...,kli...,jkm...->ij...", gtu, Chr, Gl)
          + ein("lm...,klj...,ikm...->ij...", gtu, Chr, Gl)
          + ein("lm...,kim...,klj...->ij...", gtu, Chr, Gl))
    t.update(dW=dW, dphi=dphi, Chr=Chr, Gd=Gd, R=Rt + Rphi, dAt=dAt)
    # physical metric and Christoffels
    delta = np.eye(3).reshape(3, 3, *([1] * Wc.ndim))
    t["gam"], t["gamu"] = gt / Wc**2, Wc**2 * gtu
    t["Gam"] = Chr + 2 * (ein("ki,j...->kij...", np.eye(3), dphi)
                          + ein("kj,i...->kij...", np.eye(3), dphi)
                          - ein("ij...,kl...,l...->kij...", gt, gtu, dphi))
    t["delta"] = delta
    return t


def twin_sources(src, S):
    if src is None:
        return 0.0, np.zeros((3, 1, 1, 1)), np.zeros((3, 3, 1, 1, 1))
    I = lambda v: S.at(src[v], (0, 0, 0))  # noqa: E731
    rho = I(bv.RHO)
    svec = np.array([I(bv.S_VEC + i) for i in range(3)])
    sij = np.array([[I(bv.S_TEN + SYM[i, j]) for j in range(3)] for i in range(3)])
    return rho, svec, sij


def twin_rhs(u, h, order, eta=1.0, eps=0.0, src=None, hf=2.0, hn=1.0, C=0.75, adv_lapse=False,
             adv_shift=False):
    S = Stencils(order, h)
    t = twin_geometry(u, S)
    rho, Svec, Sij = twin_sources(src, S)
    Wc, trK, al, gt, At, gtu = t["W"], t["K"], t["alpha"], t["gt"], t["At"], t["gtu"]
    beta, dbeta, ddbeta, dal = t["beta"], t["dbeta"], t["ddbeta"], t["dalpha"]
    adv = lambda v: sum(beta[a] * S.upwind(u[v], a, beta[a]) for a in range(3))  # noqa: E731
    divb = ein("kk...->...", dbeta)
    Atu = ein("ik...,jl...,kl...->ij...", gtu, gtu, At)
    Atm = ein("ik...,kj...->ij...", gtu, At)
    AtAt = ein("ij...,ij...->...", At, Atu)
    DDal = t["ddalpha"] - ein("kij...,k...->ij...", t["Gam"], dal)
    trS = ein("ij...,ij...->...", t["gamu"], Sij)
    X = -DDal + al * (t["R"] - 8 * np.pi * Sij)
    Xtf = X - t["gam"] * ein("ij...,ij...->...", t["gamu"], X) / 3
    out = np.zeros((bv.NVAR, *Wc.shape))
    out[W] = Wc * (al * trK - divb) / 3 + adv(W)
    r_gt = (-2 * al * At + ein("ik...,kj...->ij...", gt, dbeta)
            + ein("jk...,ki...->ij...", gt, dbeta) - 2 / 3 * gt * divb)
    r_At = (Wc**2 * Xtf + al * (trK * At - 2 * ein("ik...,kj...->ij...", At, Atm))
            + ein("ik...,kj...->ij...", At, dbeta) + ein("jk...,ki...->ij...", At, dbeta)
            - 2 / 3 * At * divb)
    for p, (i, j) in enumerate(bv.PAIRS):
        out[GT + p] = r_gt[i, j] + adv(GT + p)
        out[AT + p] = r_At[i, j] + adv(AT + p)
    out[K] = (-ein("ij...,ij...->...", t["gamu"], DDal) + al * (AtAt + trK**2 / 3)
              + 4 * np.pi * al * (rho + trS) + adv(K))
    r_Gt = (-2 * ein("ij...,j...->i...", Atu, dal)
            + 2 * al * (ein("ijk...,jk...->i...", t["Chr"], Atu)
                        - 2 / 3 * ein("ij...,j...->i...", gtu, t["dK"])
                        - 8 * np.pi * ein("ij...,j...->i...", gtu, Svec)
                        + 6 * ein("ij...,j...->i...", Atu, t["dphi"]))
            - ein("j...,ij...->i...", t["Gd"], dbeta) + 2 / 3 * t["Gd"] * divb
            + ein("il...,l...->i...", gtu, ein("jlj...->l...", ddbeta)) / 3
            + ein("lj...,ilj...->i...", gtu, ddbeta))
    for i in range(3):
        out[GAM + i] = r_Gt[i] + adv(GAM + i)
        out[BETA + i] = C * (t["Gt"][i] - eta * beta[i]) + (adv(BETA + i) if adv_shift else 0)
    out[ALPHA] = -hf * al**hn * trK + (adv(ALPHA) if adv_lapse else 0)
    if eps:
        for v in range(bv.NVAR):
            out[v] += eps * sum(S.ko(u[v], a) for a in range(3))
    return out


def twin_constraints(u, h, order, src=None):
    S = Stencils(order, h)
    t = twin_geometry(u, S)
    rho, Svec, _ = twin_sources(src, S)
    gtu, At, Chr = t["gtu"], t["At"], t["Chr"]
    Atu = ein("ik...,jl...,kl...->ij...", gtu, gtu, At)
    H = (ein("ij...,ij...->...", t["gamu"], t["R"]) + 2 / 3 * t["K"] ** 2
         - ein("ij...,ij...->...", At, Atu) - 16 * np.pi * rho)
    DAt = (t["dAt"] - ein("lki...,lj...->ijk...", Chr, At)
           - ein("lkj...,il...->ijk...", Chr, At))  # [i, j, k] = Dt_k At_ij
    M = (ein("jk...,ijk...->i...", gtu, DAt) + 6 * ein("jk...,ij...,k...->i...", gtu, At, t["dphi"])
         - 2 / 3 * t["dK"] - 8 * np.pi * Svec)
    return np.concatenate([H[None], M, t["Gt"] - t["Gd"]])


def smooth_random(rng, n, h, corner, amp=0.05):
    """Flat values plus a few random low-wavenumber sines per variable (metric stays valid)."""
    x, y, z = coords(n, h, corner)
    L = np.asarray(n) * np.asarray(h)
    u = bv.flat(np.broadcast(x, y, z).shape)
    for v in range(bv.NVAR):
        for _ in range(3):
            k = 2 * np.pi * rng.integers(-2, 3, 3) / L
            u[v] += amp * rng.uniform(0.3, 1.0) * np.sin(k[0] * x + k[1] * y + k[2] * z
                                                         + rng.uniform(0, 2 * np.pi))
    return u


@pytest.fixture(scope="module")
def random_level():
    rng = np.random.default_rng(20240601)
    n, h = (13, 11, 12), (0.1, 0.12, 0.09)
    u = smooth_random(rng, n, h, (0.3, -0.2, 0.1))
    src = 0.02 * smooth_random(rng, n, h, (0.3, -0.2, 0.1))[: bv.NSOURCE]
    return u, h, src


def rel_err(a, b):
    scale = np.max(np.abs(b), axis=(1, 2, 3))
    return np.max(np.abs(a - b), axis=(1, 2, 3)) / np.where(scale > 0, scale, 1.0)


@pytest.mark.parametrize("order", [4, 6])
def test_numba_rhs_equals_the_slow_twin(random_level, order):
    u, h, src = random_level
    opts = dict(eta=1.3, eps_ko=0.2, harmonic_f=2.0, harmonic_n=1.0, shift_gamma_coeff=0.75,
                advect_lapse=True, advect_shift=True)
    got = br.rhs(u, h, order, sources=src, **opts)
    want = twin_rhs(u, h, order, eta=1.3, eps=0.2, src=src, adv_lapse=True, adv_shift=True)
    assert np.max(rel_err(interior(got), want)) < 1e-10
    assert np.all(got[:, :G] == 0) and np.all(got[:, -G:] == 0)  # ghosts untouched
    # vacuum, harmonic slicing, no advection in the gauge, no dissipation, a workspace given
    ws = br.Workspace(u.shape[1:])
    got = br.rhs(u, h, order, eta=0.5, harmonic_f=1.0, harmonic_n=2.0, workspace=ws)
    want = twin_rhs(u, h, order, eta=0.5, hf=1.0, hn=2.0)
    assert np.max(rel_err(interior(got), want)) < 1e-10


@pytest.mark.parametrize("order", [4, 6])
def test_numba_constraints_equal_the_slow_twin(random_level, order):
    u, h, src = random_level
    got = br.constraints(u, h, order, sources=src)
    assert np.max(rel_err(interior(got), twin_constraints(u, h, order, src))) < 1e-10


# ---------------------------------------------------------------- flat space


@pytest.mark.parametrize("order", [4, 6])
def test_minkowski_is_exactly_stationary(order):
    u = bv.flat((16, 17, 18))
    out = br.rhs(u, 0.1, order, eta=2.0, eps_ko=0.3, advect_lapse=True, advect_shift=True)
    assert np.all(out == 0.0)
    assert np.all(br.constraints(u, 0.1, order) == 0.0)


@pytest.mark.parametrize("order", [4, 6])
def test_noise_on_minkowski_stays_at_noise_level(order):
    """The RHS is linear in a tiny perturbation of flat space, and each variable's RHS is a sum of
    a dozen second-derivative stencils whose weights add up (in absolute value) to at most
    ~9/dx^2 (6th order: (980 + 540 + 54 + 4)/180): |RHS| <= 100 eps / dx^2 bounds it."""
    rng = np.random.default_rng(7)
    dx, eps = 0.1, 1e-10
    noise = rng.uniform(-1, 1, (bv.NVAR, 14, 14, 14))
    flat = bv.flat(noise.shape[1:])
    r1 = br.rhs(flat + eps * noise, dx, order, eps_ko=0.2)
    r2 = br.rhs(flat + 2 * eps * noise, dx, order, eps_ko=0.2)
    bound = 100 * eps / dx**2
    assert 1e-3 * bound < np.max(np.abs(r1)) < bound
    # linear: doubling the noise doubles the RHS, up to the rounding of the stored flat values
    # (2.2e-16 through the same stencils)
    np.testing.assert_allclose(r2, 2 * r1, rtol=1e-6, atol=100 * np.finfo(float).eps / dx**2)


# ---------------------------------------------------------------- exact solutions


def adm_to_bssn_exact(alpha, beta, gam6, k6):
    """BSSN values (without Gt^i) from ADM fields, complex-safe (for complex steps)."""
    shape = np.broadcast(alpha, *gam6).shape
    g = np.array([[np.broadcast_to(gam6[SYM[i, j]], shape) for j in range(3)] for i in range(3)])
    det = ein("ijk...,i...,j...,k...->...", np.array(levi_civita()), g[0], g[1], g[2])
    gu = complex_inv3(g)
    w = det ** (-1 / 6)
    trk = sum(gu[i, j] * k6[SYM[i, j]] for i in range(3) for j in range(3))
    u = np.zeros((bv.NVAR, *shape), dtype=np.result_type(g, trk, alpha))
    u[W] = w
    for p in range(6):
        u[GT + p] = w * w * gam6[p]
        u[AT + p] = w * w * (k6[p] - gam6[p] * trk / 3)
    u[K] = trk
    u[ALPHA] = alpha
    for i in range(3):
        u[BETA + i] = beta[i]
    return u


def levi_civita():
    e = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        e[i, j, k], e[i, k, j] = 1.0, -1.0
    return e


def complex_inv3(g):
    """Inverse of (3, 3, ...) by cofactors (np.linalg.inv has no complex-step-safe path here)."""
    c = np.array([[g[(j + 1) % 3, (i + 1) % 3] * g[(j + 2) % 3, (i + 2) % 3]
                   - g[(j + 1) % 3, (i + 2) % 3] * g[(j + 2) % 3, (i + 1) % 3]
                   for j in range(3)] for i in range(3)])
    return c / (g[0, 0] * c[0, 0] + g[0, 1] * c[1, 0] + g[0, 2] * c[2, 0])


def gauge_wave(x, y, z, t, A=0.1, d=1.0, n=(1.0, 1.0, 1.0)):
    """BSSN values of ds^2 = -H dt^2 + H dX^2 + (transverse)^2, H = 1 - A sin(2 pi (X - t)/d),
    X = n.x (Alcubierre et al. 2004), an exact vacuum solution with harmonic slicing and zero
    shift: alpha = sqrt(H), gamma_ij = delta_ij + (H - 1) n_i n_j, K_ij = -d_t gamma_ij / 2 alpha,
    Gt^i = -d_j gt^ij = (2/3) H^(-5/3) dH/dX n_i."""
    n = np.asarray(n) / np.linalg.norm(n)
    ph = 2 * np.pi * (n[0] * x + n[1] * y + n[2] * z - t) / d
    H = 1 - A * np.sin(ph)
    HX = -A * 2 * np.pi / d * np.cos(ph)  # dH/dX = -dH/dt
    gam6 = [(1.0 if i == j else 0.0) + (H - 1) * n[i] * n[j] for i, j in bv.PAIRS]
    k6 = [HX * n[i] * n[j] / (2 * np.sqrt(H)) for i, j in bv.PAIRS]
    u = adm_to_bssn_exact(np.sqrt(H), [0 * H] * 3, gam6, k6)
    for i in range(3):
        u[GAM + i] = 2 / 3 * H ** (-5 / 3) * HX * n[i]
    return u


def gauge_wave_dt(x, y, z, t, **kw):
    return np.imag(gauge_wave(x, y, z, t + 1j * CS, **kw)) / CS


def kerr_schild_adm(x, y, z, M=1.0):
    """Schwarzschild in Kerr-Schild coordinates: alpha = (1 + 2M/r)^(-1/2), beta_i = (2M/r) n_i,
    gamma_ij = delta_ij + (2M/r) n_i n_j (complex-safe)."""
    r = np.sqrt(x * x + y * y + z * z)
    n = (x / r, y / r, z / r)
    Hs = 2 * M / r
    gam6 = [(1.0 if i == j else 0.0) + Hs * n[i] * n[j] for i, j in bv.PAIRS]
    beta_low = [Hs * n[i] for i in range(3)]
    return (1 + Hs) ** -0.5, beta_low, gam6


def kerr_schild(x, y, z, M=1.0):
    """BSSN values of the static Kerr-Schild slice; K_ij = (D_i beta_j + D_j beta_i) / 2 alpha
    (d_t gamma_ij = 0) and Gt^i = -d_j gt^ij from complex-step derivatives."""
    X = np.broadcast_arrays(x, y, z)
    X = [np.asarray(c, dtype=float) for c in X]

    def stepped(a):
        Y = [c.astype(complex) for c in X]
        Y[a] = Y[a] + 1j * CS
        return Y

    alpha, bl, gam6 = kerr_schild_adm(*X, M)
    d_gam = [np.imag(np.array(kerr_schild_adm(*stepped(a), M)[2])) / CS for a in range(3)]
    d_bl = [np.imag(np.array(kerr_schild_adm(*stepped(a), M)[1])) / CS for a in range(3)]
    g = np.array([[gam6[SYM[i, j]] for j in range(3)] for i in range(3)])
    gu = inv3(g)
    dg = np.array([[[d_gam[k][SYM[i, j]] for k in range(3)] for j in range(3)] for i in range(3)])
    # Gamma^k_ij = gamma^kl (d_i gamma_lj + d_j gamma_li - d_l gamma_ij) / 2
    chr_ = 0.5 * ein("kl...,lij...->kij...", gu, ein("lji...->lij...", dg) + dg
                     - ein("ijl...->lij...", dg))
    bl = np.array(bl)
    dbl = np.array([[d_bl[i][j] for i in range(3)] for j in range(3)])  # [j, i] = d_i beta_j
    Dbl = ein("ji...->ij...", dbl) - ein("kij...,k...->ij...", chr_, bl)  # D_i beta_j
    kij = (Dbl + ein("ij...->ji...", Dbl)) / (2 * alpha)
    beta_up = ein("ij...,j...->i...", gu, bl)
    u = adm_to_bssn_exact(alpha, beta_up, gam6, [kij[i, j] for i, j in bv.PAIRS])

    def gtu_of(Y):
        a, b, g6 = kerr_schild_adm(*Y, M)
        gg = np.array([[g6[SYM[i, j]] for j in range(3)] for i in range(3)])
        det = ein("ijk...,i...,j...,k...->...", levi_civita(), gg[0], gg[1], gg[2])
        return det ** (1 / 3) * complex_inv3(gg)

    d_gtu = [np.imag(gtu_of(stepped(a))) / CS for a in range(3)]
    for i in range(3):
        u[GAM + i] = -sum(d_gtu[j][i, j] for j in range(3))
    return u


GW_BOX = (0.1, 0.05, -0.2)


@pytest.mark.parametrize("order, ns, min_order", [(4, (10, 14, 20), 3.5), (6, (10, 14, 20), 5.3)])
def test_gauge_wave_rhs_converges_to_the_exact_time_derivative(order, ns, min_order):
    """Harmonic slicing (f = 1, n = 2) and a frozen zero shift (C = 0): every variable's RHS
    tends to the exact d_t at the FD order; the constraints tend to zero at the same order."""
    L, t = 0.5, 0.3
    errs, cerrs, hs = [], [], []
    for n in ns:
        h = (L / n,) * 3
        x, y, z = coords((n,) * 3, h, GW_BOX)
        u = np.real(gauge_wave(x, y, z, t))
        r = br.rhs(u, h, order, harmonic_f=1.0, harmonic_n=2.0, shift_gamma_coeff=0.0)
        errs.append(np.max(np.abs(interior(r - gauge_wave_dt(x, y, z, t)))))
        cerrs.append(np.max(np.abs(interior(br.constraints(u, h, order)))))
        hs.append(h[0])
    assert errs[-1] < 1e-3 and cerrs[-1] < 1e-3
    assert np.all(order_of(errs, hs) > min_order), (errs, order_of(errs, hs))
    assert np.all(order_of(cerrs, hs) > min_order), (cerrs, order_of(cerrs, hs))


def test_gauge_wave_connection_is_the_metric_derivative():
    x, y, z = coords((6, 6, 6), (0.05,) * 3, GW_BOX)
    X = [np.broadcast_to(c, (14, 14, 14)).astype(complex) for c in (x, y, z)]
    u = gauge_wave(*X, 0.3)
    for i in range(3):
        d = 0.0
        for j in range(3):
            Y = list(X)
            Y[j] = Y[j] + 1j * CS
            uj = gauge_wave(*Y, 0.3)
            g = np.array([[uj[GT + SYM[a, b]] for b in range(3)] for a in range(3)])
            d = d + np.imag(complex_inv3(g)[i, j]) / CS
        np.testing.assert_allclose(np.real(u[GAM + i]), -d, atol=1e-13)


KS_BOX, KS_L = (1.2, 0.4, 0.3), 0.6


@pytest.mark.parametrize("order, ns, min_order", [(4, (10, 14, 20), 3.5), (6, (10, 14, 20), 5.3)])
def test_kerr_schild_is_stationary_at_the_fd_order(order, ns, min_order):
    """Schwarzschild in Kerr-Schild form is static with a non-zero shift: d_t of W, gt_ij, K,
    At_ij, Gt^i vanishes (the gauge variables do move under 1+log and the Gamma driver); the
    RHS of those variables and the constraints tend to zero at the FD order."""
    errs, cerrs, hs = [], [], []
    for n in ns:
        h = (KS_L / n,) * 3
        u = kerr_schild(*coords((n,) * 3, h, KS_BOX))
        r = br.rhs(u, h, order, eta=1.0, advect_lapse=True, advect_shift=True)
        errs.append(np.max(np.abs(interior(r[:ALPHA]))))
        cerrs.append(np.max(np.abs(interior(br.constraints(u, h, order)))))
        hs.append(h[0])
    assert errs[-1] < 1e-3 and cerrs[-1] < 1e-3
    assert np.all(order_of(errs, hs) > min_order), (errs, order_of(errs, hs))
    assert np.all(order_of(cerrs, hs) > min_order), (cerrs, order_of(cerrs, hs))


@pytest.mark.parametrize("order, min_order", [(4, 3.5), (6, 5.3)])
def test_schwarzschild_conformally_flat_slice_satisfies_the_hamiltonian_constraint(order,
                                                                                   min_order):
    """psi = 1 + M/2r, gamma_ij = psi^4 delta_ij, K_ij = 0 (time-symmetric Brill-Lindquist
    slice): H = -8 psi^-5 lap psi = 0 away from r = 0, to the FD order."""
    M, L, corner = 1.0, 0.8, (0.7, -0.3, 0.2)
    errs, hs = [], []
    for n in (10, 14, 20):
        h = (L / n,) * 3
        x, y, z = coords((n,) * 3, h, corner)
        psi = 1 + M / (2 * np.sqrt(x * x + y * y + z * z))
        u = bv.flat(psi.shape)
        u[W] = psi**-2
        errs.append(np.max(np.abs(interior(br.constraints(u, h, order)[0]))))
        hs.append(h[0])
    assert errs[-1] < 1e-3
    assert np.all(order_of(errs, hs) > min_order), (errs, order_of(errs, hs))


# ---------------------------------------------------------------- variables


def test_variable_names_parities_and_flat_values():
    assert bv.NVAR == 21 and bv.BSSN_FIELDS[bv.GAM] == "Gt_x" and bv.BSSN_FIELDS[ALPHA] == "alpha"
    par = tensor_parity(bv.BSSN_FIELDS)
    assert np.all(par[[W, K, ALPHA]] == 1)
    assert list(par[bv.BSSN_FIELDS.index("gt_xy")]) == [-1, -1, 1]
    assert list(par[bv.BSSN_FIELDS.index("beta_z")]) == [1, 1, -1]
    u = bv.flat((2, 3, 4))
    adm, kij = bv.bssn_to_adm(u)
    np.testing.assert_array_equal(adm[:, 0, 0, 0], [1, 0, 0, 0, 1, 0, 0, 1, 0, 1])
    assert np.all(kij == 0)


@pytest.mark.parametrize("order", [4, 6])
def test_adm_to_bssn_and_back(order):
    """Kerr-Schild ADM data -> BSSN matches the exact values (Gt^i to the FD order, ghosts
    included, by the one-sided stencils near the faces) and comes back to the ADM data."""
    errs, hs = [], []
    for n in (10, 20):
        h = (KS_L / n,) * 3
        X = np.broadcast_arrays(*coords((n,) * 3, h, KS_BOX))
        exact = kerr_schild(*X)
        adm, kij = bv.bssn_to_adm(exact)
        u = bv.adm_to_bssn(adm, kij, h, order)
        np.testing.assert_allclose(u[:GAM], exact[:GAM], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(u[ALPHA:], exact[ALPHA:], rtol=1e-12, atol=1e-14)
        adm2, kij2 = bv.bssn_to_adm(u)
        np.testing.assert_allclose(adm2, adm, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(kij2, kij, rtol=1e-12, atol=1e-14)
        errs.append(np.max(np.abs(u[GAM:GAM + 3] - exact[GAM:GAM + 3])))
        hs.append(h[0])
    assert order_of(errs, hs)[0] > order - 0.7, errs


def test_enforce_makes_gt_unimodular_and_at_trace_free(random_level):
    u = random_level[0].copy()
    bv.enforce_constraints(u)
    g = np.array([[u[GT + SYM[i, j]] for j in range(3)] for i in range(3)])
    a = np.array([[u[AT + SYM[i, j]] for j in range(3)] for i in range(3)])
    np.testing.assert_allclose(np.linalg.det(np.moveaxis(g, (0, 1), (-2, -1))), 1.0, atol=1e-14)
    np.testing.assert_allclose(ein("ij...,ij...->...", inv3(g), a), 0.0, atol=1e-14)
    v = u.copy()
    bv.enforce_constraints(v)  # already constrained: unchanged
    np.testing.assert_allclose(v, u, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(v[[W, K, ALPHA]], random_level[0][[W, K, ALPHA]])


# ---------------------------------------------------------------- stencils


@pytest.mark.parametrize("order", [4, 6])
def test_stencils_are_exact_on_polynomials_of_their_order(order):
    rng = np.random.default_rng(3)
    h = (0.3, 0.25, 0.2)
    x, y, z = np.broadcast_arrays(*coords((5, 5, 5), h, (-0.4, 0.3, 0.1)))
    powers = [(a, b, c) for a in range(order + 1) for b in range(order + 1)
              for c in range(order + 1) if a + b + c <= order]
    coef = rng.uniform(-1, 1, len(powers))
    f = sum(cf * x**a * y**b * z**c for cf, (a, b, c) in zip(coef, powers, strict=True))

    def deriv(dx_, dy_, dz_):
        s = 0.0
        for cf, (a, b, c) in zip(coef, powers, strict=True):
            pa, pb, pc = (math.perm(a, dx_), math.perm(b, dy_), math.perm(c, dz_))
            if pa and pb and pc:
                s = s + cf * pa * pb * pc * x ** (a - dx_) * y ** (b - dy_) * z ** (c - dz_)
        return interior(s + 0 * x)

    e = np.eye(3, dtype=int)
    for a in range(3):
        want = deriv(*e[a])
        for op in (fd.D1, fd.UPWIND_FORWARD, fd.UPWIND_BACKWARD):
            np.testing.assert_allclose(fd.stencil(f, op, a, order=order, dx=h), want, atol=1e-9)
        for b in range(3):
            np.testing.assert_allclose(fd.stencil(f, fd.D2, a, b, order=order, dx=h),
                                       deriv(*(e[a] + e[b])), atol=1e-8)


@pytest.mark.parametrize("order", [4, 6])
def test_kreiss_oliger(order):
    """Q = (-1)^(p+1) 2^(-2p) delta^(2p) / dx, 2p = order + 2: zero on polynomials of degree < 2p,
    (-1)^(p+1) (2p)! dx^(2p-1) / 4^p on x^(2p), -1/dx on the Nyquist mode of each axis."""
    p = order // 2 + 1
    dx = 0.1
    x, y, z = np.broadcast_arrays(*coords((6, 6, 6), (dx,) * 3, (0.2, -0.1, 0.3)))
    poly = ((x - 0.1) ** (2 * p - 1) + 3 * y ** (2 * p - 2) * z + (x * y * z) ** 2
            - 0.5 * z ** (2 * p - 1))
    for a in range(3):
        assert np.max(np.abs(fd.stencil(poly, fd.KO, a, order=order, dx=dx))) < 1e-10
    top = fd.stencil(x ** (2 * p), fd.KO, 0, order=order, dx=dx)
    np.testing.assert_allclose(top, (-1) ** (p + 1) * math.factorial(2 * p) * dx ** (2 * p - 1)
                               / 4**p, rtol=1e-6)
    i, j, k = np.indices(x.shape)
    nyq = (-1.0) ** (i + j + k)
    for a in range(3):
        np.testing.assert_allclose(fd.stencil(nyq, fd.KO, a, order=order, dx=dx),
                                   -interior(nyq) / dx, rtol=1e-14)
    # through the RHS: eps sum_a Q_a u is added to every variable; on flat + Nyquist noise the
    # Nyquist part of each variable is damped at 3 eps / dx (a forward-Euler step by dt multiplies
    # it by 1 - 3 eps dt / dx)
    u = bv.flat(x.shape) + 1e-8 * nyq
    eps = 0.2
    diff = br.rhs(u, dx, order, eps_ko=eps) - br.rhs(u, dx, order, eps_ko=0.0)
    np.testing.assert_allclose(interior(diff), -3 * eps / dx * 1e-8 * interior(nyq)[None]
                               * np.ones((bv.NVAR, 1, 1, 1)), rtol=1e-6)


@pytest.mark.parametrize("order", [4, 6])
def test_lapse_dependent_dissipation_follows_the_fermi_step(order):
    """With ko_lapse the Kreiss-Oliger strength at each point is the Fermi step of the lapse
    there: on a lapse ramp from 0 to 1 (which Q annihilates) plus Nyquist noise, the
    dissipation part of the RHS is -3 eps(alpha) / dx times the noise, with eps = 0.2 far out
    (alpha = 1), 0.6 at the threshold, and 0.2 + 0.8 / (1 + e^-1) at alpha = 0."""
    dx = 0.1
    x, y, z = np.broadcast_arrays(*coords((30, 10, 10), (dx,) * 3, (0.0, 0.0, 0.0)))
    i, j, k = np.indices(x.shape)
    nyq = (-1.0) ** (i + j + k)
    u = bv.flat(x.shape) + 1e-8 * nyq
    alpha = (x - x.min()) / (x.max() - x.min())
    u[bv.ALPHA] = alpha + 1e-8 * nyq
    eps, eps_max, threshold, width = 0.2, 1.0, 0.1, 1.0
    diff = (br.rhs(u, dx, order, eps_ko=eps, ko_lapse=(eps_max, threshold, width))
            - br.rhs(u, dx, order, eps_ko=0.0))
    expected = eps + (eps_max - eps) / (1.0 + np.exp((alpha - threshold) / (width * threshold)))
    np.testing.assert_allclose(interior(diff), -3 * interior(expected)[None] / dx * 1e-8
                               * interior(nyq)[None] * np.ones((bv.NVAR, 1, 1, 1)), rtol=1e-5)
    field = br.lapse_dissipation(np.array([0.0, 0.1, 1.0]), eps, eps_max, threshold, width)
    np.testing.assert_allclose(field, [0.2 + 0.8 / (1 + np.exp(-1)), 0.6, 0.2 + 0.8 / (1 + np.exp(9))])
