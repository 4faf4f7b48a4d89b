"""The TOV metric on the mesh, interpolated to points, and the equilibrium it implies."""

import numpy as np
import pytest

from stages.coupling.hermite import interpolate_fields
from stages.coupling.tmunu import bssn_sources
from stages.evolve.gr_sources import add_gravity
from stages.initial_data.tov import solve_tov
from stages.physics.eos import make_eos
from stages.spacetime import bssn_rhs
from stages.spacetime.frozen import FrozenSpacetime
from stages.spacetime.mesh import ADM_FIELDS, MeshLayout, tensor_parity
from stages.spacetime.tov_metric import tov_adm_fields, tov_bssn, tov_tmunu


@pytest.fixture(scope="module")
def star():
    return solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)


def test_exterior_is_isotropic_schwarzschild(star):
    L = MeshLayout(levels=1, points=16, outer=40.0)
    data = tov_adm_fields(star, L)
    x, y, z = L.coordinates(0)
    r = np.sqrt(x * x + y * y + z * z)
    out = r > star.R_iso
    half = star.M / (2 * r)
    np.testing.assert_allclose(data[0, 0][out], ((1 - half) / (1 + half))[out], rtol=1e-14)
    np.testing.assert_allclose(data[0, 4][out], ((1 + half) ** 4)[out], rtol=1e-14)
    assert np.all(data[0, [1, 2, 3, 5, 6, 8]] == 0.0)


def _metric_error(star, points, pts):
    L = MeshLayout(levels=2, points=points, outer=24.0)
    g, dg, level = interpolate_fields(tov_adm_fields(star, L), L, tensor_parity(ADM_FIELDS), pts)
    r = np.linalg.norm(pts, axis=1)
    return (np.max(np.abs(g[:, 0] - star.at_isotropic_radius(r, "alpha"))),
            np.max(np.abs(g[:, 4] - star.at_isotropic_radius(r, "psi") ** 4)), level)


def test_interpolated_metric_converges(star):
    """Inside the star (away from the surface kink) the Hermite metric converges fast."""
    rng = np.random.default_rng(2)
    d = rng.normal(size=(300, 3))
    pts = d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(0.1, 6.5, (300, 1))
    e1 = _metric_error(star, 24, pts)
    e2 = _metric_error(star, 48, pts)
    assert np.all(e2[2] == 1)  # all on the fine level
    assert e2[0] < 1e-6 and e2[1] < 1e-5
    assert e1[0] / e2[0] > 16 and e1[1] / e2[1] > 16  # at least 4th order


def test_sources_balance_the_pressure_gradient_of_a_static_star(star):
    """Continuum check of METHOD.md 2.3: for v = 0 the gravity source F_i and the pressure
    term -(1/N) d_i(sqrt(-g) P) cancel for the TOV profile, d P/d r = -(n E) d ln alpha/d r."""
    eos = star.eos
    r = np.linspace(0.5, 0.95 * star.R_iso, 40)
    x = np.c_[r, np.zeros_like(r), np.zeros_like(r)]
    L = MeshLayout(levels=2, points=64, outer=24.0)
    sp = FrozenSpacetime(L, tov_adm_fields(star, L))
    g, dg, _, _ = sp.at_particles(x)
    n = star.at_isotropic_radius(r, "rho")
    u = eos.eps_cold(n)
    p = eos.p_cold(n)
    psi6 = g[:, 4] ** 1.5
    N = psi6 * n  # sqrt(-g) Theta n with Theta = 1/alpha
    dS = np.zeros((len(r), 3))
    add_gravity(g, dg, np.zeros((1, 10)), False, np.zeros((len(r), 3)), np.ones(len(r)), n, u,
                p, N, dS, np.zeros(len(r)))
    # pressure term from the profile, differentiated by central differences in r
    eps = 1e-5

    def sgp(rr):
        return (star.at_isotropic_radius(rr, "alpha") * star.at_isotropic_radius(rr, "psi") ** 6
                * star.at_isotropic_radius(rr, "pressure"))

    pressure_term = -(sgp(r + eps) - sgp(r - eps)) / (2 * eps) / N
    scale = np.abs(dS[:, 0])
    np.testing.assert_allclose(dS[:, 0] + pressure_term, 0.0, atol=2e-5 * scale.max())
    assert np.all(dS[:, 0] < 0)  # gravity points inwards


def test_tov_bssn_data_satisfy_the_hamiltonian_constraint_with_their_matter():
    """The static star's BSSN data with its own T_munu as sources: H converges (order ~1.5,
    set by the density's kink at the surface: a C^3 conformal factor), while without the
    matter it stays at the size of 16 pi rho."""
    star = solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    with_matter, vacuum = [], []
    for n in (24, 48, 96):
        lay = MeshLayout(levels=2, points=n, outer=20.0, symmetry="octant")
        u, T, adm = tov_bssn(star, lay), tov_tmunu(star, lay), tov_adm_fields(star, lay)
        g = lay.ghost
        inner = (slice(g, -g),) * 3
        src = bssn_sources(T[1], adm[1])
        h_matter = bssn_rhs.constraints(u[1], lay.dx(1), 4, src)[0][inner]
        h_vacuum = bssn_rhs.constraints(u[1], lay.dx(1), 4)[0][inner]
        with_matter.append(np.sqrt(np.mean(h_matter**2)))
        vacuum.append(np.sqrt(np.mean(h_vacuum**2)))
        assert np.abs(u[1, 14:17]).max() < 1e-12  # Gt^i of a conformally flat metric
    orders = np.log2(np.array(with_matter[:-1]) / np.array(with_matter[1:]))
    assert np.all(orders > 1.3), with_matter
    assert min(vacuum) > 100 * with_matter[-1]
