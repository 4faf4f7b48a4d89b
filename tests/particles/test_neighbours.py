"""Tree neighbour search, smoothing lengths and density against brute-force O(N^2) twins."""

import numpy as np
import pytest

from stages.particles.density import density_sum
from stages.particles.neighbours import (
    VerletLists,
    _radix_plan,
    _sort_row,
    build_tree,
    neighbour_lists,
    smoothing_lengths,
    smoothing_lengths_and_neighbours,
)
from stages.physics.kernels import kernel_id, w_array


def uniform_points(n=2000, seed=1):
    return np.random.default_rng(seed).random((n, 3))


def clustered_points(n=3000, seed=2):
    """log10 r uniform in [-2.5, 0]: number density ~ r^-3 spans 7.5 orders of magnitude."""
    rng = np.random.default_rng(seed)
    r = 10.0 ** rng.uniform(-2.5, 0.0, n)
    direction = rng.normal(size=(n, 3))
    return r[:, None] * direction / np.linalg.norm(direction, axis=1)[:, None]


def lattice_points(side=12, jitter=0.0, seed=3):
    """Cubic lattice of unit spacing, each point moved by up to `jitter` per axis."""
    grid = np.arange(side, dtype=np.float64)
    pos = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    return pos + np.random.default_rng(seed).uniform(-jitter, jitter, pos.shape)


CASES = {
    "uniform": uniform_points,
    "clustered": clustered_points,
    "jittered_lattice": lambda: lattice_points(jitter=1e-3),
}


# --- brute-force twins ----------------------------------------------------------------------


def brute_distances(pos):
    """All pairwise distances, summing squares in the same order as the tree code."""
    return np.sqrt(sum((pos[:, None, k] - pos[None, :, k]) ** 2 for k in range(3)))


def brute_smoothing_lengths(d, n_nb):
    """2h = mean of the distances to the n_nb-th and (n_nb+1)-th nearest other particle."""
    others = d.copy()
    np.fill_diagonal(others, np.inf)
    nearest = np.partition(others, [n_nb - 1, n_nb], axis=1)
    return 0.25 * (nearest[:, n_nb - 1] + nearest[:, n_nb])


def brute_neighbours(d, h, mode):
    reach = 2.0 * (h[:, None] if mode == "gather" else np.maximum(h[:, None], h[None, :]))
    inside = d < reach
    np.fill_diagonal(inside, False)
    return [np.flatnonzero(row) for row in inside]


def brute_density(d, nu, h):
    """N_a = sum_b nu_b W(r_ab, h_a), self included (d_aa = 0)."""
    return (nu[None, :] * w_array(d, h[:, None], "wendland_c6")).sum(axis=1)


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    pos = CASES[request.param]()
    return request.param, pos, brute_distances(pos)


def others_inside(d, h):
    return (d < 2.0 * h[:, None]).sum(axis=1) - 1


# --- tests ------------------------------------------------------------------------------------


@pytest.mark.parametrize("n_nb", [50, 300])
def test_smoothing_lengths_give_exact_neighbour_number(case, n_nb):
    name, pos, d = case
    h = smoothing_lengths(pos, n_nb)
    np.testing.assert_allclose(h, brute_smoothing_lengths(d, n_nb), rtol=1e-12, atol=0)
    assert np.all(others_inside(d, h) == n_nb)


def test_clustered_case_spans_six_orders_of_magnitude_in_density():
    h = smoothing_lengths(clustered_points(), 50)
    assert (h.max() / h.min()) ** 3 > 1e6


def test_exact_lattice_with_ties():
    pos = lattice_points()
    d = brute_distances(pos)
    tree = build_tree(pos, leaf_size=4)  # deep tree over many equal coordinates
    for n_nb in [50, 300]:
        h = smoothing_lengths(pos, n_nb, tree=tree)
        np.testing.assert_allclose(h, brute_smoothing_lengths(d, n_nb), rtol=1e-12, atol=0)
        others = np.sort(np.where(np.eye(len(pos), dtype=bool), np.inf, d), axis=1)
        separated = others[:, n_nb - 1] < others[:, n_nb]
        assert 0 < separated.sum() < len(pos)  # both tied and untied shells occur
        assert np.all(others_inside(d, h)[separated] == n_nb)


@pytest.mark.parametrize("mode", ["gather", "symmetric"])
def test_neighbour_lists_match_brute_force(case, mode):
    name, pos, d = case
    tree = build_tree(pos)
    h = smoothing_lengths(pos, 50, tree=tree)
    offsets, indices = neighbour_lists(pos, h, tree=tree, mode=mode)
    assert offsets.dtype == np.int64 and indices.dtype == np.int64
    expected = brute_neighbours(d, h, mode)
    assert offsets[-1] == sum(len(row) for row in expected)
    for a, row in enumerate(expected):
        np.testing.assert_array_equal(indices[offsets[a] : offsets[a + 1]], row)


def assert_fused_matches_pair(pos, n_nb, tree):
    h, offsets, indices = smoothing_lengths_and_neighbours(pos, n_nb, tree=tree)
    expected_h = smoothing_lengths(pos, n_nb, tree=tree)
    expected_offsets, expected_indices = neighbour_lists(pos, expected_h, tree=tree)
    assert offsets.dtype == np.int64 and indices.dtype == np.int64
    np.testing.assert_array_equal(h, expected_h)
    np.testing.assert_array_equal(offsets, expected_offsets)
    np.testing.assert_array_equal(indices, expected_indices)
    return offsets


@pytest.mark.parametrize("n_nb", [50, 300])
def test_fused_search_equals_smoothing_lengths_then_gather_lists(case, n_nb):
    name, pos, d = case
    offsets = assert_fused_matches_pair(pos, n_nb, build_tree(pos))
    assert np.all(np.diff(offsets) == n_nb)


@pytest.mark.parametrize("n_nb", [50, 300])
def test_fused_search_on_exact_lattice_with_ties(n_nb):
    pos = lattice_points()
    offsets = assert_fused_matches_pair(pos, n_nb, build_tree(pos, leaf_size=4))
    lengths = np.diff(offsets)
    # Ties at d_n give rows shorter than n_nb (from the k-NN heap); ties at d_{n+1} that the
    # midpoint's round-off puts inside 2h give longer ones (from the ball-query fallback).
    assert np.any(lengths < n_nb) and np.any(lengths > n_nb)


# --- queries of the first n_query particles (periodic images appended after the real ones) ---


def assert_leading_rows(offsets, indices, full_offsets, full_indices, n_query):
    assert offsets.dtype == np.int64 and indices.dtype == np.int64
    np.testing.assert_array_equal(offsets, full_offsets[: n_query + 1])
    np.testing.assert_array_equal(indices, full_indices[: full_offsets[n_query]])


def assert_fused_query_matches_full(pos, n_nb, tree, n_query):
    full_h, full_offsets, full_indices = smoothing_lengths_and_neighbours(pos, n_nb, tree=tree)
    h, offsets, indices = smoothing_lengths_and_neighbours(pos, n_nb, tree=tree, n_query=n_query)
    assert h.shape == (n_query,) and offsets.shape == (n_query + 1,)
    np.testing.assert_array_equal(h, full_h[:n_query])
    assert_leading_rows(offsets, indices, full_offsets, full_indices, n_query)
    np.testing.assert_array_equal(
        smoothing_lengths(pos, n_nb, tree=tree, n_query=n_query), full_h[:n_query]
    )
    return offsets, indices


@pytest.mark.parametrize("n_nb", [50, 300])
def test_fused_query_subset_equals_leading_rows(case, n_nb):
    name, pos, d = case
    n_query = len(pos) // 3
    offsets, indices = assert_fused_query_matches_full(pos, n_nb, build_tree(pos), n_query)
    assert indices.max() >= n_query  # neighbours come from all particles, not only the queried


@pytest.mark.parametrize("n_nb", [50, 300])
def test_fused_query_subset_on_exact_lattice_with_ties(n_nb):
    pos = lattice_points()
    n_query = len(pos) // 3
    offsets, _ = assert_fused_query_matches_full(pos, n_nb, build_tree(pos, leaf_size=4), n_query)
    lengths = np.diff(offsets)
    # Both tie paths occur among the queried rows: short k-NN rows and ball-query rows.
    assert np.any(lengths < n_nb) and np.any(lengths > n_nb)


@pytest.mark.parametrize("mode", ["gather", "symmetric"])
def test_neighbour_lists_query_subset_equals_leading_rows(case, mode):
    name, pos, d = case
    tree = build_tree(pos)
    # Varying h over all particles, so that the symmetric test uses the unqueried ones' h.
    h = smoothing_lengths(pos, 50, tree=tree) * np.random.default_rng(6).uniform(0.7, 1.3, len(pos))
    full_offsets, full_indices = neighbour_lists(pos, h, tree=tree, mode=mode)
    n_query = len(pos) // 3
    offsets, indices = neighbour_lists(pos, h, tree=tree, mode=mode, n_query=n_query)
    assert_leading_rows(offsets, indices, full_offsets, full_indices, n_query)


def test_query_subset_with_periodic_images():
    """Face images of a periodic unit box appended after the real particles: the queried rows
    match the full search on the extended set, and take neighbours from the images."""
    real = uniform_points(n=1500, seed=7)
    shifts = [(real[:, k] < 0.3, k, 1.0) for k in range(3)] + [
        (real[:, k] >= 0.7, k, -1.0) for k in range(3)
    ]
    images = []
    for near, k, sign in shifts:
        image = real[near].copy()
        image[:, k] += sign
        images.append(image)
    ext = np.concatenate([real, *images])
    n_real = len(real)
    tree = build_tree(ext)
    _, indices = assert_fused_query_matches_full(ext, 50, tree, n_real)
    assert indices.max() >= n_real
    h_ext = smoothing_lengths(ext, 50, tree=tree)
    for mode in ["gather", "symmetric"]:
        full = neighbour_lists(ext, h_ext, tree=tree, mode=mode)
        part = neighbour_lists(ext, h_ext, tree=tree, mode=mode, n_query=n_real)
        assert_leading_rows(*part, *full, n_real)


@pytest.mark.parametrize("n_query", [0, 1, 100])
def test_query_subset_edge_sizes(n_query):
    pos = uniform_points(n=100)
    tree = build_tree(pos)
    assert_fused_query_matches_full(pos, 10, tree, n_query)
    h = smoothing_lengths(pos, 10, tree=tree)
    full = neighbour_lists(pos, h, tree=tree, mode="symmetric")
    part = neighbour_lists(pos, h, tree=tree, mode="symmetric", n_query=n_query)
    assert_leading_rows(*part, *full, n_query)


def test_bad_query_sizes_are_clear_errors():
    pos = uniform_points(n=100)
    h = smoothing_lengths(pos, 10)
    for bad in [-1, 101]:
        with pytest.raises(ValueError, match="n_query must lie in \\[0, 100\\]"):
            smoothing_lengths_and_neighbours(pos, 10, n_query=bad)
        with pytest.raises(ValueError, match="n_query must lie in \\[0, 100\\]"):
            neighbour_lists(pos, h, n_query=bad)
    for bad in [2.5, True]:
        with pytest.raises(ValueError, match="n_query must be an integer or None"):
            smoothing_lengths_and_neighbours(pos, 10, n_query=bad)


# --- guessed smoothing lengths: a speed-up only, results bit-identical ----------------------


def guesses(h, seed=4):
    """Per particle: exact, +-3 % (as between RK stages), too small (x0.5, x0.9), too large
    (x1.3, and x3, which overflows the candidate buffer), and 0."""
    rng = np.random.default_rng(seed)
    factor = rng.choice([1.0, 0.5, 0.9, 1.3, 3.0, 0.0], size=h.size)
    mixed = np.where(rng.random(h.size) < 0.5, factor, 1.0 + rng.uniform(-0.03, 0.03, h.size))
    return {
        "exact": h,
        "perturbed": h * (1.0 + rng.uniform(-0.03, 0.03, h.size)),
        "mixed": h * mixed,
        "too_small": 0.5 * h,
        "too_large": 3.0 * h,
    }


def assert_guesses_change_nothing(pos, n_nb, tree, n_query=None):
    expected = smoothing_lengths_and_neighbours(pos, n_nb, tree=tree, n_query=n_query)
    for name, h_guess in guesses(expected[0]).items():
        got = smoothing_lengths_and_neighbours(
            pos, n_nb, tree=tree, n_query=n_query, h_guess=h_guess
        )
        for want, have in zip(expected, got, strict=True):
            assert have.dtype == want.dtype, name
            np.testing.assert_array_equal(have, want, err_msg=name)
    return expected


@pytest.mark.parametrize("n_nb", [50, 300])
def test_guess_gives_identical_results(case, n_nb):
    name, pos, d = case
    tree = build_tree(pos)
    assert_guesses_change_nothing(pos, n_nb, tree)
    assert_guesses_change_nothing(pos, n_nb, tree, n_query=len(pos) // 3)


@pytest.mark.parametrize("n_nb", [50, 300])
def test_guess_on_exact_lattice_with_ties(n_nb):
    pos = lattice_points()
    tree = build_tree(pos, leaf_size=4)
    _, offsets, _ = assert_guesses_change_nothing(pos, n_nb, tree)
    lengths = np.diff(offsets)
    assert np.any(lengths < n_nb) and np.any(lengths > n_nb)  # both tie paths occur
    assert_guesses_change_nothing(pos, n_nb, tree, n_query=len(pos) // 3)


def test_guess_with_query_subset_edge_sizes():
    pos = uniform_points(n=100)
    tree = build_tree(pos)
    for n_query in [0, 1, 100]:
        assert_guesses_change_nothing(pos, 10, tree, n_query=n_query)


def test_bad_guesses_are_clear_errors():
    pos = uniform_points(n=100)
    h = smoothing_lengths(pos, 10)
    with pytest.raises(ValueError, match="h_guess must have shape \\(50,\\)"):
        smoothing_lengths_and_neighbours(pos, 10, n_query=50, h_guess=h)
    for bad in [np.nan, np.inf, -1.0]:
        with pytest.raises(ValueError, match="h_guess must be finite and non-negative"):
            smoothing_lengths_and_neighbours(pos, 10, h_guess=np.where(np.arange(100) == 7, bad, h))


def _fresh(pos, n_nb):
    h, _, _ = smoothing_lengths_and_neighbours(pos, n_nb)
    return (h, *neighbour_lists(pos, h, mode="symmetric"))


@pytest.mark.parametrize("name", list(CASES))
def test_verlet_lists_equal_a_fresh_search_while_valid_and_rebuild_when_not(name):
    """Small moves reuse the candidates and give bit for bit the h and symmetric lists of a new
    tree search; a move beyond the skin, or a changed particle number, rebuilds them."""
    pos = CASES[name]()
    rng = np.random.default_rng(7)
    lists = VerletLists(40)
    scale = np.median(_fresh(pos, 40)[0])
    steps = [0.0, 1e-3, 2e-3, 3e-3, 0.5]  # displacement per particle in units of the median h
    for k, amp in enumerate(steps):
        moved = pos + amp * scale * rng.uniform(-1.0, 1.0, pos.shape) / np.sqrt(3.0)
        got, want = lists(moved), _fresh(moved, 40)
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
        assert (lists.builds, lists.reuses) == ((1, k) if k < len(steps) - 1 else (2, k - 1))
    lists(pos[:-1])
    assert lists.builds == 3


def test_verlet_lists_bad_skin_is_a_clear_error():
    with pytest.raises(ValueError, match="skin must be positive"):
        VerletLists(40, skin=0.0)


@pytest.mark.parametrize("n", [100, 100_000, 10_000_000])  # 1, 2 and 3 radix passes
def test_row_sort(n):
    width, n_pass = _radix_plan(n)
    assert 2 ** (width * n_pass) >= n and width <= 9
    rng = np.random.default_rng(5)
    tmp, hist = np.empty(300, np.int64), np.empty(2**width + 1, np.int64)
    for size in [0, 1, 15, 16, 17, 300]:
        row = rng.choice(n, min(size, n), replace=False).astype(np.int64)
        expected = np.sort(row)
        _sort_row(row, tmp, hist, width, n_pass)
        np.testing.assert_array_equal(row, expected)


def test_density_matches_brute_force(case):
    name, pos, d = case
    nu = np.random.default_rng(4).uniform(0.5, 2.0, len(pos))
    h = smoothing_lengths(pos, 50)
    offsets, indices = neighbour_lists(pos, h)
    density = density_sum(pos, nu, h, offsets, indices, kernel_id("wendland_c6"))
    np.testing.assert_allclose(density, brute_density(d, nu, h), rtol=1e-12, atol=0)


def test_density_is_a_partition_of_unity_on_a_unit_lattice():
    side = 16
    pos = lattice_points(side=side, jitter=1e-3)
    h = smoothing_lengths(pos, 300)
    offsets, indices = neighbour_lists(pos, h)
    density = density_sum(pos, np.ones(len(pos)), h, offsets, indices, kernel_id("wendland_c6"))
    # Interior: the support lies within the lattice's volume [-1/2, side - 1/2]^3.
    interior = np.all((pos - 2 * h[:, None] > -0.5) & (pos + 2 * h[:, None] < side - 0.5), axis=1)
    assert interior.sum() > 100
    assert np.max(np.abs(density[interior] - 1.0)) < 2e-3


def test_tree_structure():
    pos = clustered_points(n=1000)
    tree = build_tree(pos, leaf_size=8)
    np.testing.assert_array_equal(np.sort(tree.perm), np.arange(len(pos)))
    np.testing.assert_array_equal(tree.pos, pos[tree.perm])
    first_leaf = (tree.start.size - 1) // 2
    sizes = tree.end[first_leaf:] - tree.start[first_leaf:]
    assert sizes.sum() == len(pos) and sizes.min() >= 4 and sizes.max() <= 8
    for node in range(tree.start.size):
        inside = tree.pos[tree.start[node] : tree.end[node]]
        np.testing.assert_array_equal(inside.min(axis=0), tree.lo[node])
        np.testing.assert_array_equal(inside.max(axis=0), tree.hi[node])


def test_too_few_particles_is_a_clear_error():
    with pytest.raises(ValueError, match="need at least n_nb\\+2 = 52 particles"):
        smoothing_lengths(uniform_points(n=51), 50)
    with pytest.raises(ValueError, match="need at least n_nb\\+2 = 52 particles"):
        smoothing_lengths_and_neighbours(uniform_points(n=51), 50)


def test_bad_inputs_are_clear_errors():
    pos = uniform_points(n=100)
    h = smoothing_lengths(pos, 10)
    with pytest.raises(ValueError, match="unknown neighbour mode 'scatter'"):
        neighbour_lists(pos, h, mode="scatter")
    with pytest.raises(ValueError, match="the tree was built from other positions"):
        neighbour_lists(pos + 1.0, h, tree=build_tree(pos))
    with pytest.raises(ValueError, match="positions must have shape"):
        smoothing_lengths(pos[:, :2], 10)


def test_spatial_order_permutes_every_array_alike_and_brings_neighbours_together():
    from stages.particles.tree import in_spatial_order

    rng = np.random.default_rng(3)
    x = rng.uniform(-1.0, 1.0, size=(4000, 3))
    arrays = {"position": x, "id": np.arange(4000), "h": np.linalg.norm(x, axis=1)}
    out = in_spatial_order(arrays)
    assert sorted(out["id"]) == list(range(4000))  # a permutation, nothing lost
    np.testing.assert_array_equal(out["position"], x[out["id"]])
    np.testing.assert_array_equal(out["h"], arrays["h"][out["id"]])
    # consecutive particles: a random order puts them ~1 box apart, the tree's order about a
    # spacing (0.125 here) apart
    step = np.median(np.linalg.norm(np.diff(out["position"], axis=0), axis=1))
    assert step < 0.25 < np.median(np.linalg.norm(np.diff(x, axis=0), axis=1))
