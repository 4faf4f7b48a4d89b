"""The apparent-horizon finder on analytic data sampled on the mesh: Schwarzschild off-centre in
isotropic coordinates, Kerr-Schild at spins 0, 0.5 and 0.9, a boosted hole, Brill-Lindquist
pairs with and without a common horizon. Each at several resolutions: the finder's errors are
the mesh interpolation's, and fall with dx."""

import numpy as np
import pytest

from stages.spacetime import horizon as hz
from stages.spacetime import kerr_schild as ks
from stages.spacetime import vacuum_data as vd
from stages.spacetime.mesh import MeshLayout


def sampled(layout, fn):
    """(levels, 12, ...) gamma_ij, K_ij of fn(x, y, z) -> (gamma (6, ...), K (6, ...))."""
    out = np.zeros((layout.levels, 12, *layout.shape))
    for level in range(layout.levels):
        g, k = fn(*np.broadcast_arrays(*layout.coordinates(level)))
        out[level, :6], out[level, 6:] = g, k
    return out


def conformally_flat(holes):
    """Brill-Lindquist: psi = 1 + sum m / (2 |x - c|), K_ij = 0."""
    def fn(x, y, z):
        psi = 1.0 + sum(m / (2.0 * np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2))
                        for m, c in holes)
        g = np.zeros((6, *x.shape))
        g[0] = g[3] = g[5] = psi**4
        return g, np.zeros_like(g)
    return fn


def kerr(spin, boost=0.0):
    return lambda x, y, z: ks.adm(x, y, z, 1.0, spin, boost)[:2]


def test_readable_expansion_of_a_sphere_in_flat_space_and_schwarzschild():
    """Theta of the coordinate sphere r = R: 2 / R in flat space; in isotropic Schwarzschild
    2 (1 - M / 2R) / (R psi^3): zero at R = M / 2. The formula is evaluated with made-up metric
    data at the points, so this checks the geometry (frames, chain rule, Christoffels)."""
    grid = hz.SurfaceGrid.make(4)
    R, M = 0.8, 1.0
    n = grid.theta.size
    q = np.zeros((6, n))
    q[0] = R
    flat = np.broadcast_to(np.eye(3), (n, 3, 3))
    zero = np.zeros((n, 3, 3))
    assert np.allclose(hz.expansion(q, grid.theta, grid.phi, flat, np.zeros((n, 3, 3, 3)), zero),
                       2.0 / R, rtol=1e-12)
    x = R * hz._frames(grid.theta, grid.phi)[0]
    psi = 1.0 + M / (2.0 * R)
    dpsi4 = 4.0 * psi**3 * (-M / (2.0 * R * R)) * x / R  # d_k psi^4
    dg = dpsi4[:, :, None, None] * np.eye(3)
    theta = hz.expansion(q, grid.theta, grid.phi, psi**4 * flat, dg, zero)
    assert np.allclose(theta, 2.0 * (1.0 - M / (2.0 * R)) / (R * psi**3), rtol=1e-12)


@pytest.fixture(scope="module")
def schwarzschild():
    """Off-centre hole (M = 1 at c) on 3 levels, finest dx = 0.067, 0.05, 0.033."""
    c = np.array([0.1, -0.05, 0.07])
    out = {}
    for n in (24, 32, 48):
        lay = MeshLayout(levels=3, points=n, outer=3.2)
        out[n] = (hz.Slice(lay, sampled(lay, conformally_flat([(1.0, c)]))), c)
    return out


def test_off_centre_schwarzschild_horizon_converges_with_the_mesh(schwarzschild):
    """r = M/2 about the hole, area 16 pi M^2, no spin; the residual max |Theta| and the area
    error fall with dx (measured 2.1e-3, 3.0e-4, 9.6e-6 and 8e-6, 2e-8, 2e-8)."""
    finder = hz.Finder(l_max=6)
    res, area = [], []
    for slice_, c in schwarzschild.values():
        h = finder.find(slice_, c, 0.6)
        assert h.found, h.message
        res.append(h.residual)
        area.append(abs(h.area / (16 * np.pi) - 1.0))
        assert abs(h.radius_min - 0.5) < 3e-4 and abs(h.radius_max - 0.5) < 3e-4
        assert abs(h.M_irr - 1.0) < 1e-5 and abs(h.J) < 1e-10 and h.chi < 1e-2
    assert res[0] > 4 * res[1] > 16 * res[2]
    assert area[0] > 10 * area[2] and area[2] < 1e-7


def test_seeds_from_half_to_three_times_the_radius_find_the_same_surface(schwarzschild):
    slice_, c = schwarzschild[32]
    finder = hz.Finder(l_max=6)
    found = [finder.find(slice_, c, r) for r in (0.25, 0.4, 0.8, 1.5)]
    assert all(h.found for h in found)
    ref = found[0].coefficients
    assert all(np.abs(h.coefficients - ref).max() < 1e-8 for h in found)
    r = finder.scan(slice_, c, 0.2, 1.5)  # the scan's seed: near M/2
    assert abs(r - 0.5) < 0.01


@pytest.mark.parametrize("spin", [0.0, 0.5, 0.9])
def test_kerr_schild_area_and_spin(spin):
    """Area 8 pi M r+ and chi from both the circumference ratio and the flat rotational
    vector, converging with dx (bitant mesh; r+ = 2, 1.87, 1.44)."""
    finder = hz.Finder(l_max=8)
    rp = ks.horizon_radius(1.0, spin)
    errs = []
    for n in (32, 48, 64):
        lay = MeshLayout(levels=2, points=n, outer=8.0, symmetry="bitant")
        h = finder.find(hz.Slice(lay, sampled(lay, kerr(spin))), np.zeros(3), 2.5)
        assert h.found, h.message
        errs.append(max(abs(h.area / (8 * np.pi * rp) - 1), abs(h.chi_flat - spin),
                        abs(h.M_christodoulou - 1)))
        assert abs(h.chi - spin) < 0.01
    assert errs[-1] < 2e-4 and errs[-1] < errs[0] / 4, errs


def test_boosted_hole_keeps_its_area():
    """A Schwarzschild hole boosted to v = 0.5 along x: the coordinate horizon is contracted
    by the Lorentz factor along x, its area still 16 pi M^2; the d_t gamma_ij part of K_ij is
    what makes it so (without it the area is off by far more)."""
    lay = MeshLayout(levels=2, points=48, outer=8.0, symmetry="bitant")
    finder = hz.Finder(l_max=8)
    h = finder.find(hz.Slice(lay, sampled(lay, kerr(0.0, 0.5))), np.zeros(3), 2.5)
    assert h.found and abs(h.area / (16 * np.pi) - 1) < 1e-4
    assert abs(h.radius_min - 2.0 * np.sqrt(0.75)) < 0.01 and abs(h.radius_max - 2.0) < 0.01

    def no_dt(x, y, z):  # K_ij from the shift alone, d_t gamma_ij dropped
        g, k, alpha, _ = ks.adm(x, y, z, 1.0, 0.0, 0.5)
        return g, k + ks.time_derivative(x, y, z, 1.0, 0.0, 0.5) / (2.0 * alpha)

    wrong = finder.find(hz.Slice(lay, sampled(lay, no_dt)), np.zeros(3), 2.5)
    assert not wrong.found or abs(wrong.area / (16 * np.pi) - 1) > 1e-2


@pytest.mark.parametrize("separation,common", [(0.5, True), (1.0, False)])
def test_brill_lindquist_common_horizon_only_when_close(separation, common):
    """Two holes of mass m = 1/2 on the z axis: a common horizon about the midpoint below the
    critical coordinate separation 1.53 m (Alcubierre et al. 2000, CQG 17, 2159; 0.766 here),
    none above. Measured: found up to d = 0.7 (neck radius 0.36), not at 0.75 (the pinching
    neck needs l > 10), nowhere from 0.8; where it exists its irreducible mass lies between
    the parts' sum and the total mass (0.9982 at d = 0.5)."""
    d = 0.5 * separation
    lay = MeshLayout(levels=3, points=32, outer=4.8, symmetry="octant")
    slice_ = hz.Slice(lay, sampled(lay, conformally_flat([(0.5, (0, 0, d)), (0.5, (0, 0, -d))])))
    finder = hz.Finder(l_max=8)
    h = finder.find(slice_, np.zeros(3), 1.2)
    assert h.found == common, h.message
    if common:
        assert h.radius_max > d and 0.7 < h.M_irr < 1.0


def test_kerr_schild_is_a_vacuum_data_kind():
    """data = "kerr-schild" puts the hole on the mesh as BSSN variables; the horizon finder
    reads it back from them (bssn -> gamma_ij, K_ij) and finds area 8 pi M r+."""
    lay = MeshLayout(levels=2, points=48, outer=8.0, symmetry="bitant")
    u = vd.initial_bssn("kerr-schild", {"mass": 1.0, "spin": 0.5, "amplitude": 0.0}, lay, 4)
    h = hz.Finder(l_max=8).find(hz.Slice.from_bssn(lay, u), np.zeros(3), 2.5)
    assert h.found and abs(h.area / (8 * np.pi * ks.horizon_radius(1.0, 0.5)) - 1) < 1e-3
