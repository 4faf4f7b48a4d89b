"""Stress-energy per particle, its BSSN sources, and the mapping to a mirrored mesh."""

import numpy as np
import pytest

from stages.coupling import lre_mood
from stages.coupling import tmunu as tm
from stages.initial_data.tov import solve_tov
from stages.particles.neighbours import smoothing_lengths
from stages.physics.eos import make_eos
from stages.spacetime import bssn_vars as bv
from stages.spacetime.bssn_evolution import BSSNEvolution, BSSNParams
from stages.spacetime.mesh import MeshLayout
from stages.spacetime.refinement import restrict
from stages.spacetime.tov_metric import tov_adm_fields, tov_bssn, tov_tmunu
from tests.physics.test_metric import four_metric, random_metric

IJ = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]


def test_tmunu_and_sources_against_four_dimensional_algebra():
    rng = np.random.default_rng(4)
    m = 20
    g = random_metric(rng, m)
    # time-like for every such metric: the velocity relative to the shift stays small
    v = -g[:, 1:4] + rng.uniform(-0.03, 0.03, (m, 3))
    n, u, p = rng.uniform(0.1, 2, m), rng.uniform(0.01, 0.5, m), rng.uniform(0.01, 0.5, m)
    T = tm.particle_tmunu(g, v, n, u, p)
    src = tm.bssn_sources(T.T.reshape(10, m, 1, 1), g.T.reshape(10, m, 1, 1))[:, :, 0, 0]
    for a in range(m):
        G = four_metric(g[a])
        U = np.array([1.0, *v[a]])
        U /= np.sqrt(-U @ G @ U)
        Ul = G @ U
        T4 = (n[a] * (1 + u[a]) + p[a]) * np.outer(Ul, Ul) + p[a] * G
        want = [T4[0, 0], *T4[0, 1:], *(T4[1 + i, 1 + j] for i, j in IJ)]
        assert np.allclose(T[a], want, rtol=1e-12, atol=1e-14)
        alpha, beta = g[a, 0], g[a, 1:4]
        nu = np.array([1.0, *(-beta)]) / alpha  # n^mu
        rho = nu @ T4 @ nu
        proj = np.eye(4)[1:] + np.outer(G[1:] @ nu, nu)  # gamma_i^mu = delta_i^mu + n_i n^mu
        S = -proj @ T4 @ nu
        assert src[bv.RHO, a] == pytest.approx(rho, rel=1e-11)
        assert np.allclose(src[bv.S_VEC:bv.S_VEC + 3, a], S, rtol=1e-10, atol=1e-13)
        assert np.allclose(src[bv.S_TEN:, a], want[4:], rtol=1e-12)


def test_fluid_at_rest_gives_energy_density_and_isotropic_stress():
    m = 5
    g = np.zeros((m, 10))
    g[:, 0] = 0.7
    g[:, 4] = g[:, 7] = g[:, 9] = 1.3
    n, u, p = np.full(m, 0.5), np.full(m, 0.2), np.full(m, 0.05)
    T = tm.particle_tmunu(g, np.zeros((m, 3)), n, u, p)
    src = tm.bssn_sources(T.T.reshape(10, m, 1, 1), g.T.reshape(10, m, 1, 1))[:, :, 0, 0]
    assert np.allclose(src[bv.RHO], 0.5 * 1.2) and np.all(src[bv.S_VEC:bv.S_VEC + 3] == 0)
    assert np.allclose(src[bv.S_TEN + 0], 0.05 * 1.3) and np.all(src[bv.S_TEN + 1] == 0)


def test_mirror_ghosts_see_the_images():
    """An octant mesh over a lattice of particles with the field v^x = 0.1 x (odd in x): on the
    mirror ghosts below x = 0 the mapped T_tx (odd) and T_tt (even) are the parity images of
    the interior values, which needs the image particles."""
    lay = MeshLayout(levels=1, points=16, outer=4.0, symmetry="octant")
    s = 0.25
    c = (np.arange(0, 20) + 0.5) * s
    pos = np.stack(np.meshgrid(c, c, c, indexing="ij"), -1).reshape(-1, 3)
    m = len(pos)
    g = np.zeros((m, 10))
    g[:, 0] = 1.0
    g[:, 4] = g[:, 7] = g[:, 9] = 1.0
    v = np.zeros((m, 3))
    v[:, 0] = 0.1 * pos[:, 0]
    T = tm.particle_tmunu(g, v, np.ones(m), np.full(m, 0.1), np.full(m, 0.01))
    grid, counts = tm.map_to_mesh(lay, pos, T, np.full(m, s**3), np.full(m, 1.5 * s))
    gh = lay.ghost
    inner = grid[0, :, gh:gh + 2, gh:-gh, gh:-gh]  # the first two interior planes in x
    ghost = grid[0, :, gh - 1:gh - 3:-1, gh:-gh, gh:-gh]  # their mirror ghosts
    assert np.abs(inner[0]).min() > 0.5  # matter is there
    assert np.allclose(ghost[0], inner[0], rtol=1e-10)
    assert np.allclose(ghost[1], -inner[1], rtol=1e-10, atol=1e-14)
    assert np.abs(inner[1]).max() > 1e-3  # T_tx is not trivially zero
    assert sum(v for k, v in counts.items() if k.startswith("order_") or k == "vacuum") == \
        counts["points"]


def _ball(rng, m, radius):
    pos = rng.uniform(-radius, radius, (4 * m, 3))
    return pos[np.linalg.norm(pos, axis=1) < radius][:m]


def _flat_fluid(pos, vel):
    m = len(pos)
    g = np.zeros((m, 10))
    g[:, 0] = g[:, 4] = g[:, 7] = g[:, 9] = 1.0
    return tm.particle_tmunu(g, vel, np.ones(m), np.full(m, 0.1), np.full(m, 0.01))


def test_a_symmetric_full_set_folds_onto_its_octant(monkeypatch):
    """Particles placed with octant symmetry: the full set folded onto an octant mesh maps
    exactly as the kept octant with its mirror images (the 8 copies coincide; parities of the
    odd components cancel consistently), for a field with odd and even components. The fit
    ball's shrink for folded sets is left out here: with it the two would fit different balls."""
    monkeypatch.setattr(tm, "fold_radius_factor", lambda layout: 1.0)
    rng = np.random.default_rng(4)
    octant = np.abs(_ball(rng, 700, 3.0))
    signs = np.array([[sx, sy, sz] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)])
    full = np.concatenate([octant * sg for sg in signs])
    vel = full * (0.05 + 0.02 * full[:, [1, 2, 0]] ** 2)  # v^i odd in x^i, even in the others
    lay = MeshLayout(levels=1, points=12, outer=3.0, symmetry="octant")
    h_o, h_f = np.full(len(octant), 0.6), np.full(len(full), 0.6)
    vol = 4.0 / 3.0 * np.pi * 27.0 / len(full)
    kept, _ = tm.map_to_mesh(lay, octant, _flat_fluid(octant, vel[:len(octant)]),
                             np.full(len(octant), vol), h_o, sph_kernel="wendland_c6")
    whole, _ = tm.map_to_mesh(lay, full, _flat_fluid(full, vel), np.full(len(full), vol), h_f,
                              full_set=True, sph_kernel="wendland_c6")
    assert np.abs(kept[0, 1]).max() > 1e-3  # a real current
    # inside, where both reach p = 4 (the 8 coincident copies count 8 times towards the
    # "enough particles" rule, so at the thin edge the folded set may keep a higher order)
    x, y, z = np.broadcast_arrays(*lay.coordinates(0))
    inside = np.sqrt(x * x + y * y + z * z) < 2.0
    assert np.allclose(whole[0][:, inside], kept[0][:, inside], rtol=1e-9, atol=1e-13)


def test_the_folded_fit_ball_holds_the_unfolded_count(monkeypatch):
    """A full random ball (100 neighbours) folded onto the octant mesh, 8 overlaid copies per
    particle: the fit ball shrunk by 2^(-1/3) per folded axis (fold_radius_factor) holds the
    particles an unfolded set would. On a smooth energy density (a Gaussian times
    1 + 0.3 cos 2x) it smooths less than the unshrunk ball (measured: median error 4e-6
    against 6e-5 in r < 1). With 1e-3 noise on every value both stay below the noise (the
    shrunk ball averages fewer values: 1.6e-4 to 4e-4 against 2e-4, by the draw)."""
    lay = MeshLayout(levels=1, points=12, outer=3.0, symmetry="octant")
    assert tm.fold_radius_factor(lay) == pytest.approx(0.5)
    rng = np.random.default_rng(6)
    pos = _ball(rng, 8000, 3.0)
    f = np.exp(-np.sum(pos**2, axis=1) / 1.5**2) * (1.0 + 0.3 * np.cos(2.0 * pos[:, 0]))
    noisy = f * (1.0 + 1e-3 * rng.normal(size=len(pos)))
    vol = np.full(len(pos), 4.0 / 3.0 * np.pi * 27.0 / len(pos))
    h = smoothing_lengths(pos, 100)
    gh = lay.ghost
    x, y, z = (c[gh:-gh, gh:-gh, gh:-gh] for c in np.broadcast_arrays(*lay.coordinates(0)))
    r = np.sqrt(x * x + y * y + z * z)
    truth = np.exp(-r**2 / 1.5**2) * (1.0 + 0.3 * np.cos(2.0 * x))

    def error(values):
        T = _flat_fluid(pos, np.zeros_like(pos))
        T[:, 0] = values  # at rest in flat space T_tt is the energy density n (1 + u)
        grid, _ = tm.map_to_mesh(lay, pos, T, vol, h, full_set=True)
        return np.median((np.abs(grid[0, 0, gh:-gh, gh:-gh, gh:-gh] - truth) / truth)[r < 1.0])

    shrunk, shrunk_noisy = error(f), error(noisy)
    monkeypatch.setattr(tm, "fold_radius_factor", lambda layout: 1.0)
    whole, whole_noisy = error(f), error(noisy)
    assert shrunk < 0.2 * whole
    assert max(shrunk_noisy, whole_noisy) < 0.6e-3


def test_a_uniformly_moving_star_gives_the_mirrored_mesh_no_current():
    """A ball moving as a whole along x is not mirror symmetric; its symmetric part, all a
    mirrored metric can hold, is at rest: folded, T_tx averages to ~0 over the octant (measured
    -9 % of the current, -2 % with the unshrunk ball; point values scatter by 37 %, a fit to
    two interleaved halves of opposite sign), while the energy density stays that of the
    fluid. Unfolded (the kept octant's particles only) the mesh would see the full current."""
    rng = np.random.default_rng(5)
    pos = _ball(rng, 6000, 3.0)
    vel = np.zeros_like(pos)
    vel[:, 0] = 0.1
    T = _flat_fluid(pos, vel)
    lay = MeshLayout(levels=1, points=12, outer=3.0, symmetry="octant")
    vol = np.full(len(pos), 4.0 / 3.0 * np.pi * 27.0 / len(pos))
    grid, _ = tm.map_to_mesh(lay, pos, T, vol, np.full(len(pos), 0.5), full_set=True)
    gh = lay.ghost
    x, y, z = np.broadcast_arrays(*lay.coordinates(0))
    inside = (np.sqrt(x * x + y * y + z * z) < 2.0)[gh:-gh, gh:-gh, gh:-gh]
    t_tt = grid[0, 0, gh:-gh, gh:-gh, gh:-gh][inside]
    t_tx = grid[0, 1, gh:-gh, gh:-gh, gh:-gh][inside]
    assert np.allclose(t_tt, T[0, 0], rtol=1e-10)  # every particle has the same T_tt
    assert abs(np.mean(t_tx)) < 0.15 * abs(T[0, 1])  # 35 points: 0.37 / sqrt(35) = 6 %


def test_the_metric_rate_does_not_read_the_sources_at_ghost_points():
    """map_to_mesh fits only the interior points: that is exact only because the BSSN rate
    takes the sources at the interior points (its ghosts are filled from the rate itself). On
    a two-level octant mesh with a star, sources changed at every ghost point leave the rate
    unchanged to the last bit, while a change at one interior point does not."""
    star = solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    lay = MeshLayout(levels=2, points=16, outer=16.0, symmetry="octant")
    system = BSSNEvolution(lay, BSSNParams())
    u = tov_bssn(star, lay)
    system.finish_substep(u)
    src = np.stack([tm.bssn_sources(T, adm) for T, adm in
                    zip(tov_tmunu(star, lay), tov_adm_fields(star, lay), strict=True)])
    k = system.rhs(u, np.zeros_like(u), src)
    changed = src + np.random.default_rng(6).normal(size=src.shape)
    inner = (slice(None), slice(None), *(lay.interior(d) for d in range(3)))
    changed[inner] = src[inner]
    assert np.array_equal(system.rhs(u, np.zeros_like(u), changed), k)
    g = lay.ghost
    changed[1, bv.RHO, g + 2, g + 2, g + 2] += 1e-3
    assert not np.array_equal(system.rhs(u, np.zeros_like(u), changed), k)


def test_only_reached_uncovered_points_are_fitted_and_covered_ones_restricted():
    """map_to_mesh fits only the interior points within some particle's kernel support that no
    finer level covers: there its result equals LRE-MOOD run at every interior point, to the
    last bit; the covered points hold the 2^3 average of the finer level (a ball off centre on
    a bitant mesh whose finest level holds it only in part), and the counters add up."""
    rng = np.random.default_rng(7)
    lay = MeshLayout(levels=3, points=16, outer=16.0, symmetry="bitant")
    pos = _ball(rng, 3000, 2.5) + np.array([3.0, -1.0, 0.5])
    m = len(pos)
    T = rng.uniform(0.5, 1.0, (m, 10))
    vol = np.full(m, 4.0 / 3.0 * np.pi * 2.5**3 / m)
    h = np.full(m, 0.45)
    grid, counts = tm.map_to_mesh(lay, pos, T, vol, h)
    p, v, vl, hh = tm.with_mirror_images(lay, pos, T, vol, h)
    est, order, _ = lre_mood.map_to_level(p, v, vl, hh, tm.interior_points(lay), positive=(0,))
    inner = tuple(lay.interior(d) for d in range(3))
    got = grid[(slice(None), slice(None), *inner)].swapaxes(0, 1).reshape(10, -1).T
    covered = tm.covered_points(lay).reshape(-1)
    np.testing.assert_array_equal(got[~covered], est[~covered])
    for level in (2, 1):  # the covered points are the children's average
        want = grid.copy()
        restrict(want, lay, level, order=2)
        np.testing.assert_array_equal(want[level - 1], grid[level - 1])
    assert np.abs(got[covered]).max() > 0.5  # the ball is in the covered part too
    fitted = ~covered & (order >= 0)
    assert counts["points"] == len(covered) and counts["restricted"] == covered.sum()
    assert counts["vacuum"] + sum(counts[f"order_{q}"] for q in range(5)) + \
        counts["restricted"] == counts["points"]
    assert sum(counts[f"order_{q}"] for q in range(5)) == fitted.sum()
