import numpy as np
import pytest

from stages.errors import UserInputError
from stages.initial_data import apm
from stages.initial_data.tov import StarTarget, solve_tov
from stages.particles.density import density_sum
from stages.particles.neighbours import smoothing_lengths_and_neighbours
from stages.physics.eos import make_eos
from stages.physics.kernels import dw_dr_array, kernel_id

SETTINGS = apm.APMSettings(neighbours=100, max_iterations=30, stall_window=30)


@pytest.fixture(scope="module")
def star():
    return solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3, 800)


@pytest.fixture(scope="module")
def placed(star):
    return apm.build_particles(star, 4000, SETTINGS)


def test_displacement_matches_readable_twin():
    rng = np.random.default_rng(5)
    pos = rng.uniform(-1, 1, size=(600, 3))
    h, off, idx = smoothing_lengths_and_neighbours(pos, 40)
    vol = rng.uniform(0.5, 1.5, 600) * 8 / 600
    pi = rng.uniform(0.5, 2.0, 600)
    fast = apm._displacement(pos, vol, pi, h, off, idx, 0, 0.3, 1e9, 600)
    slow = np.zeros_like(pos)
    for a in range(600):
        nb = idx[off[a]:off[a + 1]]
        d = pos[a] - pos[nb]
        r = np.linalg.norm(d, axis=1)
        grad = (dw_dr_array(r, h[a]) / r)[:, None] * d
        slow[a] = -0.3 * h[a] ** 2 * np.sum((vol[nb] * (pi[a] + pi[nb]))[:, None] * grad, axis=0)
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-15)


def test_displacement_runs_down_the_pressure_gradient():
    """On a lattice with Pi = 1 + g x, the step is -xi h^2 grad(Pi) (R20b eq. 40 to leading order)."""
    c = np.arange(-9, 10, dtype=float)
    pos = np.stack(np.meshgrid(c, c, c, indexing="ij"), -1).reshape(-1, 3)
    kid = kernel_id("wendland_c6")
    h, off, idx = smoothing_lengths_and_neighbours(pos, 100)
    dens = density_sum(pos, np.ones(len(pos)), h, off, idx, kid)
    step = apm._displacement(pos, 1 / dens, 1 + 0.01 * pos[:, 0], h, off, idx, kid, 0.5, 1e9, len(pos))
    inner = np.all(np.abs(pos) < 4, axis=1)
    expected = -0.5 * h[inner] ** 2 * 0.01
    np.testing.assert_allclose(step[inner, 0], expected, rtol=0.02)
    assert np.max(np.abs(step[inner, 1:])) < 1e-12


def test_particle_star_reproduces_tov(star, placed):
    particles, history, attrs = placed
    nu = particles["baryon_number"]
    assert nu.sum() == pytest.approx(star.M_b, rel=1e-12)  # sum nu = M_b (unit baryon rest mass)
    assert nu.max() / nu.min() <= 2.0 + 1e-12
    target = StarTarget(star)
    pos = particles["position"]
    r = np.linalg.norm(pos, axis=1)
    err = np.abs(particles["N_star"] / target.density(pos) - 1)
    inner = r < 0.9 * star.R_iso
    assert np.median(err[inner]) < 5e-3
    assert np.percentile(err[inner], 90) < 3e-2
    order = np.argsort(r)
    enclosed = np.cumsum(nu[order]) - star.M_b * target.enclosed_fraction(r[order])
    assert np.max(np.abs(enclosed)) / star.M_b < 1e-2
    assert r.max() < star.R_iso
    # rest-frame density from N* = psi^6 n and the cold EOS on it
    psi = star.at_isotropic_radius(r, "psi")
    np.testing.assert_allclose(particles["density"] * psi**6, particles["N_star"], rtol=1e-12)
    np.testing.assert_allclose(particles["pressure"], 100 * particles["density"] ** 2, rtol=1e-12)
    assert np.array_equal(np.sort(particles["id"]), np.arange(4000))
    assert 0 < particles["surface"].sum() < 4000
    assert len(history["p90_error"]) == attrs["iterations"] <= 30
    assert history["p90_error"][attrs["relaxed_iteration"]] == history["p90_error"].min()
    # the relaxed particles beat the stretched lattice after the correction (measured at 4000
    # particles, 100 neighbours: interior p90 8e-5 against 4.8e-2), so they are kept
    assert attrs["relaxed_final_p90"] < 0.1 * attrs["start_final_p90"]
    assert attrs["kept_iteration"] == attrs["relaxed_iteration"] > 0


def test_equatorial_symmetry(star):
    s = apm.APMSettings(neighbours=60, max_iterations=5, equatorial=True)
    particles, _, _ = apm.build_particles(star, 2000, s)
    pos = particles["position"]
    np.testing.assert_array_equal(pos[1000:], pos[:1000] * [1, 1, -1])
    np.testing.assert_allclose(particles["baryon_number"][1000:], particles["baryon_number"][:1000],
                               rtol=1e-10)


class _Quadratic:
    """A density a + b r^2 (only what smoothed_density asks of a target)."""

    def density(self, pos):
        return 2.0 + 0.3 * np.sum(pos**2, axis=1)


def test_smoothed_density_is_exact_for_a_quadratic_density():
    """<a + b r^2>_W = a + b r_a^2 + b <|x|^2>_W: the ball rule (8 Gauss-Legendre radii, degree-5
    sphere) integrates the Wendland C6 polynomial times a quadratic exactly."""
    from scipy.integrate import quad

    from stages.physics.kernels import w_array
    rng = np.random.default_rng(2)
    pos = rng.uniform(-1, 1, size=(50, 3))
    h = rng.uniform(0.2, 0.6, 50)
    got = apm.smoothed_density(_Quadratic(), pos, h, kernel_id("wendland_c6"))
    for a in range(0, 50, 7):
        m0, m2 = (quad(lambda r, p=p, ha=h[a]: 4 * np.pi * r**p * w_array(r, ha), 0, 2 * h[a])[0]
                  for p in (2, 4))
        assert got[a] == pytest.approx(2.0 + 0.3 * (pos[a] @ pos[a] + m2 / m0), rel=1e-12)


@pytest.mark.parametrize("start", ["random", "lattice"])
def test_apm_converges_from_a_uniform_start(star, start):
    """From the uniform lattice cut to the star, and from it jittered, the iteration lowers the
    error against the smoothed target to within twice the stretched start's (issue 21; measured
    at 4000 particles, 100 neighbours, 100 iterations: random 7.0e-3 / 1.9e-2, lattice
    6.0e-3 / 1.8e-2, the stretched start 4.0e-3 / 6.4e-2 median / p90), and keeps a late
    iteration."""
    settings = apm.APMSettings(neighbours=100, max_iterations=100, stall_window=100, start=start)
    pos, history, _, kept = apm.relax(StarTarget(star), 4000, settings)
    _, stretched, _, _ = apm.relax(StarTarget(star), 4000, apm.APMSettings(neighbours=100, max_iterations=1))
    assert history["p90_error"][0] > 0.5  # the uniform start is far from the star
    assert kept > 30
    assert history["median_error"][kept] < 2 * stretched["median_error"][0]
    assert history["p90_error"][kept] < 2 * stretched["p90_error"][0]
    assert np.max(StarTarget(star).scaled_radius(pos)) < 1.0


@pytest.mark.parametrize("n,settings,match", [
    (500, apm.APMSettings(), "too few"),
    (5000, apm.APMSettings(kernel="gaussian"), "unknown kernel"),
    (5001, apm.APMSettings(neighbours=60, equatorial=True), "even"),
    (5000, apm.APMSettings(neighbours=3), "at least 8"),
    (5000, apm.APMSettings(start="glass"), "unknown APM start"),
])
def test_bad_requests(n, settings, match):
    with pytest.raises(UserInputError, match=match):
        apm.check_request(n, settings)
