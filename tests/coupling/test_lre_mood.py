"""Particle -> mesh LRE + MOOD mapping (stages/coupling/lre_mood.py, METHOD.md 7.2)."""

from itertools import product

import numpy as np
import pytest

from stages.coupling.lre_mood import map_to_level, map_to_mesh
from stages.physics.kernels import w_array
from stages.spacetime.mesh import MeshLayout

NO_MOOD = {"positive": (), "extrema_tol": None}  # only the count and condition checks left


def lattice(n, lo=0.0, hi=1.0, jitter=0.3, seed=0):
    """Cubic lattice of n^3 particles on [lo, hi]^3, each moved by up to jitter spacings per
    axis; (pos, spacing)."""
    dx = (hi - lo) / n
    g = lo + (np.arange(n) + 0.5) * dx
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return pos + np.random.default_rng(seed).uniform(-jitter * dx, jitter * dx, pos.shape), dx


def cell_volumes(pos, dx):
    return np.full(pos.shape[0], dx**3)


def exponents(p):
    """All (i, j, k) of total degree <= p, lowest degree first (independent of the module's)."""
    return sorted((e for e in product(range(p + 1), repeat=3) if sum(e) <= p),
                  key=lambda e: (sum(e), [-x for x in e]))


def polynomial(k, seed):
    """A random polynomial of degree exactly k in (r - 0.5), as a function of (n, 3) arrays."""
    terms = exponents(k)
    coef = dict(zip(terms, np.random.default_rng(seed).normal(size=len(terms)), strict=True))

    def f(r):
        s = r - 0.5
        return sum(c * s[:, 0] ** e[0] * s[:, 1] ** e[1] * s[:, 2] ** e[2]
                   for e, c in coef.items())
    return f


def smooth(r):
    x, y, z = r.T
    return np.exp(0.3 * x - 0.2 * y) * np.sin(2.1 * y + 1.3 * z + 0.3) * np.cos(1.7 * x - 0.9 * z)


def star(n=24, radius=0.4, seed=1):
    """A uniform sphere of jittered-lattice particles (nothing outside), h = 1.5 spacings, with
    T0 = 1 - 0.9 (r/radius)^2 (0.1 at the surface, a sharp drop to vacuum) and T1 = x."""
    pos, dx = lattice(n, -0.5, 0.5, seed=seed)
    pos = pos[np.linalg.norm(pos, axis=1) < radius]
    r = np.linalg.norm(pos, axis=1)
    values = np.stack([1.0 - 0.9 * (r / radius) ** 2, pos[:, 0]], axis=1)
    return pos, values, cell_volumes(pos, dx), np.full(r.size, 1.5 * dx)


def rays(n, r_max, seed):
    """n points in random directions at radii evenly spread over [0, r_max]; (points, radii)."""
    u = np.random.default_rng(seed).normal(size=(n, 3))
    radii = np.linspace(0.0, r_max, n)
    return u / np.linalg.norm(u, axis=1)[:, None] * radii[:, None], radii


# --- 1. exactness and convergence -------------------------------------------------------------


@pytest.mark.parametrize("p", [0, 1, 2, 3, 4])
def test_polynomials_of_degree_up_to_p_are_reproduced(p):
    pos, dx = lattice(14)
    h = np.full(pos.shape[0], 1.5 * dx)  # R_g = 3 dx: about 110 particles, 70 needed for p = 4
    points = np.random.default_rng(3).uniform(0.3, 0.7, (60, 3))
    for k in range(p + 2):
        f = polynomial(k, seed=10 * p + k)
        out, order, _ = map_to_level(pos, f(pos)[:, None], cell_volumes(pos, dx), h, points,
                                     p_max=p, **NO_MOOD)
        assert np.all(order == p)
        err = np.abs(out[:, 0] - f(points)).max() / np.abs(f(pos)).max()
        if k <= p:
            assert err < 1e-10, (k, err)
        else:  # degree p + 1 lies outside the basis: the error is truncation, not round-off
            assert err > 1e-6, (k, err)


# Max error at 64 points of `smooth`, spacing 1/12, 1/24, 1/48, R_g = 3 spacings, measured:
#   p=0: 2.7e-2 1.0e-2 2.7e-3 (orders 1.35 1.93: the near-symmetric lattice beats O(R))
#   p=1: 2.3e-2 5.6e-3 1.4e-3 (2.05 1.98)      p=2: 5.4e-4 5.4e-5 4.6e-6 (3.33 3.55)
#   p=3: 2.2e-4 1.3e-5 9.2e-7 (4.13 3.76)      p=4: 5.3e-6 2.1e-7 4.6e-9 (4.66 5.51)
# i.e. O(R^{p+1}) (Stone 1977), with a little extra for even p.
CONVERGENCE = {0: (1.2, 4e-3), 1: (1.8, 2e-3), 2: (3.0, 7e-6), 3: (3.5, 1.4e-6), 4: (4.3, 7e-9)}


@pytest.mark.parametrize("p", sorted(CONVERGENCE))
def test_convergence_on_a_smooth_field(p):
    min_order, max_error = CONVERGENCE[p]
    points = np.random.default_rng(5).uniform(0.35, 0.65, (64, 3))
    errors = []
    for n in (12, 24, 48):
        pos, dx = lattice(n, seed=n)
        out, order, _ = map_to_level(pos, smooth(pos)[:, None], cell_volumes(pos, dx),
                                     np.full(pos.shape[0], 1.5 * dx), points, p_max=p,
                                     **NO_MOOD)
        assert np.all(order == p)
        errors.append(np.abs(out[:, 0] - smooth(points)).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > min_order), rates
    assert errors[-1] < max_error, errors


# --- 2. MOOD at a stellar surface and at a jump ---------------------------------------------


def test_sharp_surface_no_new_extrema_no_negatives_vacuum_is_zero():
    pos, values, volume, h = star()
    r_star = np.linalg.norm(pos, axis=1).max()
    reach = (np.linalg.norm(pos, axis=1) + 2.0 * h).max()  # beyond: no particle's support
    points, radii = rays(400, 0.6, seed=2)
    far = np.array([[0.0, 0.0, 0.8], [2.0, -1.0, 0.5], [1e3, 0.0, 0.0]])
    points, radii = np.vstack([points, far]), np.concatenate([radii, np.linalg.norm(far, axis=1)])
    out, order, counters = map_to_level(pos, values, volume, h, points)

    filled = order >= 0
    slack = 0.01 * np.abs(values).max(axis=0)  # extrema_tol times the largest |T_b|
    assert np.all(out[:, 0] >= 0.0)
    assert np.all(out[filled] >= values.min(axis=0) - slack)
    assert np.all(out[filled] <= values.max(axis=0) + slack)

    # Vacuum: exactly the points inside no particle's support 2 h_b; all beyond `reach`.
    dist = np.linalg.norm(points[:, None, :] - pos[None, :, :], axis=2)
    vacuum = ~np.any(dist < 2.0 * h, axis=1)
    assert np.all(vacuum[radii >= reach]) and vacuum.sum() > 50
    np.testing.assert_array_equal(order == -1, vacuum)
    assert np.all(out[vacuum] == 0.0)

    # Full order deep inside, lower orders in the shell where the fit turns one-sided.
    assert np.all(order[radii < r_star - 3.0 * h[0]] == 4)
    shell = (radii > r_star) & ~vacuum
    assert np.all(order[shell] < 4) and np.mean(order[shell]) < 1.0
    assert counters["rejected_negative"] > 0 and counters["rejected_too_few"] > 0

    assert counters["points"] == points.shape[0]
    assert counters["vacuum"] == np.count_nonzero(order == -1) == vacuum.sum()
    assert counters["vacuum"] + sum(counters[f"order_{p}"] for p in range(5)) == points.shape[0]
    for p in range(5):
        assert counters[f"order_{p}"] == np.count_nonzero(order == p)

    # The same fits without the a posteriori checks extrapolate below zero outside the star.
    raw, raw_order, _ = map_to_level(pos, values, volume, h, points, **NO_MOOD)
    assert raw[:, 0].min() < -0.1
    assert np.any(raw_order[shell] > order[shell])


def test_surface_fill_ends_the_matter_with_the_particles():
    # A regression alone returns the surface layer's value out to 2h beyond the last particle
    # (a shell of spurious matter); times the volume fraction the matter ends as the SPH
    # density does, the interior is untouched, and the mapped T0 integrates to sum V_b T0_b.
    pos, values, volume, h = star(n=20)
    h = 1.4 * h  # 2.1 spacings (~300 neighbours): a kernel sum as even as a relaxed star's
    dx = volume[0] ** (1.0 / 3.0)
    g = (np.arange(-32, 32) + 0.5) * (1.2 / 64)
    points = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    radii = np.linalg.norm(points, axis=1)
    plain, order, _ = map_to_level(pos, values, volume, h, points)
    filled, order_f, _ = map_to_level(pos, values, volume, h, points, fill_kernel="wendland_c6")
    np.testing.assert_array_equal(order, order_f)
    r_star = np.linalg.norm(pos, axis=1).max()
    inner = radii < r_star - 2.5 * h[0]
    # inside, only where the kernel sum dips below 1 (lattice noise), and little on average
    assert np.mean(filled[inner, 0] / plain[inner, 0]) > 0.98  # measured 0.989
    cell = (1.2 / 64) ** 3
    particles = np.sum(volume * values[:, 0])
    assert abs(np.sum(filled[:, 0]) * cell / particles - 1.0) < 0.01  # measured -0.4 %
    assert np.sum(plain[:, 0]) * cell / particles - 1.0 > 0.5  # the shell: measured +87 %
    outside = radii > r_star + dx
    assert filled[outside, 0].max() < 0.25 * plain[outside, 0].max()  # measured 0.13


def test_jump_is_mapped_without_gibbs_overshoot():
    pos, dx = lattice(24, -0.5, 0.5, seed=4)
    r = np.linalg.norm(pos, axis=1)
    values = np.where(r < 0.25, 1.0, 0.1)[:, None]
    h = np.full(r.size, 1.5 * dx)
    points = np.random.default_rng(6).uniform(-0.3, 0.3, (1500, 3))
    args = (pos, values, cell_volumes(pos, dx), h, points)
    out, order, counters = map_to_level(*args, extrema_tol=0.01)
    assert out.min() >= 0.1 - 0.01 - 1e-12 and out.max() <= 1.0 + 0.01 + 1e-12
    away = np.abs(np.linalg.norm(points, axis=1) - 0.25) > 3.5 * dx  # no particle across
    assert np.all(order[away] == 4)
    assert counters["rejected_new_extremum"] > 0 and np.any(order[~away] < 4)
    # p = 4 unlimited overshoots by ~30% of the jump (measured 0.28 above 1, 0.19 below 0.1).
    raw, _, _ = map_to_level(*args, **NO_MOOD)
    assert raw.max() > 1.15 and raw.min() < 0.0


@pytest.mark.parametrize("spread", [0.0, 1e-5])
def test_degenerate_cloud_is_refused_as_ill_conditioned(spread):
    # On a sphere about r_g, x^2 + y^2 + z^2 = const ties the quadratics to 1: exactly (a
    # failed pivot) or nearly (condition bound ~5e10 > cond_max), though 300 >= 70 particles.
    rng = np.random.default_rng(12)
    u = rng.normal(size=(300, 3))
    radius = 0.5 * (1.0 + spread * rng.uniform(-1.0, 1.0, (300, 1)))
    pos = radius * u / np.linalg.norm(u, axis=1)[:, None]
    values = (1.0 + pos[:, 0])[:, None]
    out, order, counters = map_to_level(pos, values, np.ones(300), np.full(300, 0.5),
                                        np.zeros((1, 3)))
    assert order[0] == 1 and counters["rejected_ill_conditioned"] == 1
    assert abs(out[0, 0] - 1.0) < 1e-10  # the linear fit is well posed and exact


# --- 3. against a slow, readable twin ---------------------------------------------------------


def twin(pos, values, volume, h, points, p_max=4, positive=(0,), extrema_tol=0.01,
         cond_max=1e8):
    """map_to_level written out with numpy: brute-force search, lstsq, the MOOD loop."""
    out = np.zeros((points.shape[0], values.shape[1]))
    order = np.full(points.shape[0], -1)
    for g, rg in enumerate(points):
        d = np.linalg.norm(pos - rg, axis=1)
        reach = d < 2.0 * h
        if not reach.any():
            continue
        radius = 2.0 * h[reach].mean()
        near = d < radius
        xi = (pos[near] - rg) / radius
        wts = volume[near] * w_array(d[near] / radius, 0.5, "wendland_c2")
        t = values[near]
        for p in range(p_max, -1, -1):
            basis = np.stack([np.prod(xi ** np.array(e), axis=1) for e in exponents(p)], axis=1)
            if p > 0:
                if near.sum() < 2 * basis.shape[1]:
                    continue
                mom = basis.T @ (wts[:, None] * basis)
                scale = 1.0 / np.sqrt(np.diag(mom))
                if np.linalg.cond(mom * np.outer(scale, scale)) > cond_max:
                    continue
            sw = np.sqrt(wts)[:, None]
            est = np.linalg.lstsq(sw * basis, sw * t, rcond=None)[0][0]
            if p > 0:
                if any(est[c] < 0.0 for c in positive):
                    continue
                slack = extrema_tol * np.abs(t).max(axis=0)
                if np.any(est < t.min(axis=0) - slack) or np.any(est > t.max(axis=0) + slack):
                    continue
            out[g], order[g] = est, p
            break
    return out, order


def test_matches_the_slow_twin_with_varying_h_and_volumes():
    rng = np.random.default_rng(7)
    pos, values, volume, h = star(n=16, radius=0.35, seed=8)
    r = np.linalg.norm(pos, axis=1)
    h = h * (1.0 + 0.6 * r)  # h grows outwards as at a real surface
    volume = volume * rng.uniform(0.5, 1.5, r.size)
    values[:, 1] += 0.2 * rng.normal(size=r.size)  # noise: some MOOD rejections inside too
    points = rays(200, 0.6, seed=9)[0]
    out, order, counters = map_to_level(pos, values, volume, h, points)
    ref, ref_order = twin(pos, values, volume, h, points)
    assert len(set(order.tolist())) >= 4  # the comparison covers several orders and vacuum
    np.testing.assert_array_equal(order, ref_order)
    np.testing.assert_allclose(out, ref, rtol=0.0, atol=1e-10)
    # A gather: the particles' order changes nothing but round-off.
    rev = slice(None, None, -1)
    out_rev, order_rev, _ = map_to_level(pos[rev], values[rev], volume[rev], h[rev], points)
    np.testing.assert_array_equal(order_rev, order)
    np.testing.assert_allclose(out_rev, out, rtol=0.0, atol=1e-12)


# --- 4. the mesh helper and input checks --------------------------------------------------------


def test_map_to_mesh_fills_a_level_ghosts_included():
    pos, dx = lattice(16, -1.0, 1.0, seed=11)
    f = lambda r: 1.0 + 0.5 * r[:, 0] - 0.3 * r[:, 1] + 0.2 * r[:, 2]  # noqa: E731
    values = np.stack([f(pos), 2.0 * f(pos)], axis=1)
    h = np.full(pos.shape[0], 1.5 * dx)
    layout = MeshLayout(levels=2, points=8, outer=1.0)
    grid, order, counters = map_to_mesh(layout, 1, pos, values, cell_volumes(pos, dx), h)
    assert grid.shape == (2, *layout.shape) and order.shape == layout.shape
    x, y, z = np.broadcast_arrays(*layout.coordinates(1))
    points = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    flat, flat_order, _ = map_to_level(pos, values, cell_volumes(pos, dx), h, points)
    np.testing.assert_array_equal(grid[1].ravel(), flat[:, 1])
    np.testing.assert_array_equal(order.ravel(), flat_order)
    assert counters["points"] == np.prod(layout.shape)
    fitted = order >= 1  # linear fields are exact from p = 1 on
    assert fitted.sum() > 0.9 * order.size
    np.testing.assert_allclose(grid[0][fitted], f(points)[fitted.ravel()], atol=1e-12)


def test_no_points_and_all_vacuum():
    pos, dx = lattice(4)
    args = (pos, np.ones((pos.shape[0], 1)), cell_volumes(pos, dx), np.full(pos.shape[0], dx))
    out, order, counters = map_to_level(*args, np.empty((0, 3)))
    assert out.shape == (0, 1) and order.shape == (0,) and counters["points"] == 0
    out, order, counters = map_to_level(*args, np.full((3, 3), 5.0))
    assert np.all(out == 0.0) and np.all(order == -1) and counters["vacuum"] == 3


def _good():
    pos, dx = lattice(4)
    n = pos.shape[0]
    return {"pos": pos, "values": np.ones((n, 2)), "volume": np.full(n, dx**3),
            "h": np.full(n, dx), "points": np.zeros((5, 3))}


@pytest.mark.parametrize("change, message", [
    ({"pos": np.zeros((64, 2))}, "positions must have shape"),
    ({"values": np.ones((63, 2))}, r"values must have shape \(64, ncomp\)"),
    ({"values": np.ones(64)}, "values must have shape"),
    ({"values": np.full((64, 2), np.nan)}, "NaN"),
    ({"volume": np.ones(63)}, r"volumes must have shape \(64,\)"),
    ({"volume": -np.ones(64)}, "volumes must be finite and > 0"),
    ({"h": np.zeros(64)}, "smoothing lengths must be finite and > 0"),
    ({"points": np.zeros((5, 2))}, r"grid points must have shape \(m, 3\)"),
    ({"p_max": 5}, "p_max must lie in 0..4"),
    ({"p_max": -1}, "p_max must lie in 0..4"),
    ({"p_max": 2.0}, "p_max must be an integer"),
    ({"positive": (2,)}, "positive components must be indices in 0..1"),
    ({"extrema_tol": -0.1}, "extrema_tol must be None or a finite number >= 0"),
    ({"cond_max": 0.5}, "cond_max must be > 1"),
    ({"kernel": "gauss"}, "unknown kernel"),
])
def test_bad_input_is_refused(change, message):
    kwargs = _good() | change
    with pytest.raises(ValueError, match=message):
        map_to_level(**kwargs)


def test_map_to_mesh_refuses_a_missing_level():
    kwargs = _good()
    del kwargs["points"]
    with pytest.raises(ValueError, match=r"level must lie in \[0, 1\]"):
        map_to_mesh(MeshLayout(levels=2, points=8, outer=1.0), 2, **kwargs)
