"""The metric of a BSSN state at the particles: values, gradients and time derivatives."""

import numpy as np

from stages.coupling.tmunu import bssn_sources
from stages.initial_data.tov import solve_tov
from stages.physics.eos import make_eos
from stages.spacetime import bssn_vars as bv
from stages.spacetime.bssn_evolution import BSSNEvolution, BSSNParams
from stages.spacetime.evolving import EvolvingSpacetime, adm_of, adm_rate
from stages.spacetime.frozen import FrozenSpacetime
from stages.spacetime.mesh import MeshLayout
from stages.spacetime.tov_metric import tov_adm_fields, tov_bssn, tov_tmunu


def test_adm_rate_is_the_time_derivative_of_the_adm_fields():
    rng = np.random.default_rng(2)
    u = bv.flat((6, 5, 4))[None] + 0.05 * rng.uniform(-1, 1, (1, bv.NVAR, 6, 5, 4))
    k = rng.uniform(-1, 1, u.shape)
    eps = 1e-6
    numeric = (adm_of(u + eps * k) - adm_of(u - eps * k)) / (2 * eps)
    assert np.allclose(adm_rate(u, k), numeric, rtol=1e-7, atol=1e-8)


def test_a_static_star_seen_through_its_bssn_state():
    """TOV data as BSSN variables: at the particles the metric equals the frozen TOV metric and
    its time derivative vanishes (K = At = beta = 0 at t = 0), and the star is in equilibrium in
    the BSSN equations with its own matter: d_t K = 4 pi alpha (rho + S) - D^i D_i alpha and
    d_t At are truncation error that falls with resolution."""
    star = solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (200, 3)) * 7.0
    rates = []
    for n in (24, 48):
        lay = MeshLayout(levels=2, points=n, outer=20.0)
        u = tov_bssn(star, lay)
        system = BSSNEvolution(lay, BSSNParams(eps_ko=0.0))
        system.fill_ghosts(u)
        adm, T = tov_adm_fields(star, lay), tov_tmunu(star, lay)
        src = np.stack([bssn_sources(T[level], adm[level]) for level in range(lay.levels)])
        k = system.rhs(u, np.zeros_like(u), src)
        space = EvolvingSpacetime(lay, u)
        space.update(u, k)
        g, dg, dtg, level = space.at_particles(x)
        g0, dg0, _, level0 = FrozenSpacetime(lay, adm).at_particles(x)
        assert np.array_equal(level, level0) and np.all(level >= 0)
        assert np.abs(g - g0).max() < 1e-12 and np.abs(dg - dg0).max() < 1e-10
        assert np.abs(dtg).max() < 1e-14
        g_ = lay.ghost
        inner = (1, slice(None), *(slice(g_, -g_),) * 3)
        rates.append(np.sqrt(np.mean(k[inner][[bv.K, bv.AT, bv.AT + 3]] ** 2)))
    # L2 order ~1.5 (the density's kink at the surface), as for the Hamiltonian constraint
    assert rates[1] < rates[0] / 2.4 and rates[0] < 1e-4, rates


def test_the_rate_at_the_particles_is_the_time_derivative_of_their_metric():
    """On an octant mesh of two levels the particles near the mirror planes and near the fine
    level's edge read ghost points: the interpolated d_t g must still be the derivative of the
    metric they are given, d/de g(u + e k) at e = 0, with the state's ghosts filled as a step
    fills them (a rate with empty ghosts is off by up to 75 % of its largest value there)."""
    star = solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    lay = MeshLayout(levels=2, points=24, outer=20.0, symmetry="octant")
    system = BSSNEvolution(lay, BSSNParams())
    u = tov_bssn(star, lay)
    x, y, z = lay.coordinates(1)
    u[:, bv.K] += 1e-3 * np.exp(-((x - 2.0) ** 2 + y * y + (z - 1.0) ** 2) / 8.0)  # k != 0
    u[:, bv.BETA] += 1e-3 * x * np.exp(-(x * x + y * y + z * z) / 20.0)
    system.finish_substep(u)
    k = system.rhs(u, np.zeros_like(u))
    rng = np.random.default_rng(3)
    pts = np.concatenate([rng.uniform(0.0, 1.5, (100, 3)) * [1, 6, 6],  # near x = 0
                          rng.uniform(-1.0, 1.0, (100, 3)) * 0.6 + 9.0])  # near the fine edge
    space = EvolvingSpacetime(lay, u)
    space.update(u, k)
    dtg = space.rate_at(pts)

    def metric(e):
        v = u + e * k
        system.fill_ghosts(v)
        return EvolvingSpacetime(lay, v).at_particles(pts)[0]

    eps = 1e-4
    numeric = (metric(eps) - metric(-eps)) / (2 * eps)
    assert np.abs(dtg).max() > 1e-5  # the test sees a real rate
    assert np.abs(dtg - numeric).max() < 1e-6 * np.abs(numeric).max(), np.abs(dtg - numeric).max()
