"""Prolongation, restriction and ghost fills of the nested mesh against exact polynomials."""

import numpy as np
import pytest

from stages.spacetime.mesh import MeshLayout, tensor_parity
from stages.spacetime.refinement import (
    fill_fine_ghosts,
    fill_mirror_ghosts,
    fill_periodic_ghosts,
    prolong,
    restrict,
)


def sample(layout, f):
    data = layout.empty(1)
    for level in range(layout.levels):
        data[level, 0] = f(*layout.coordinates(level))
    return data


def cubic(x, y, z):
    return 1 + x - 0.3 * y**2 + 0.05 * x**3 + 0.02 * x * y * z**2 - 0.01 * z**3


@pytest.mark.parametrize("symmetry", ["none", "bitant", "octant"])
def test_prolongation_is_exact_for_cubics(symmetry):
    L = MeshLayout(levels=3, points=16, outer=8.0, symmetry=symmetry)
    f = cubic if symmetry == "none" else (lambda x, y, z: 1 + 0.3 * y**2 + 0.05 * x**2 * z**2
                                          if symmetry == "bitant" else
                                          1 + 0.3 * x**2 * y**2 - 0.02 * z**2)
    data = sample(L, f)
    exact = data.copy()
    for level in (1, 2):
        np.testing.assert_allclose(prolong(L, data[level - 1], level), exact[level],
                                   rtol=0, atol=1e-12)
        data[level, 0, :, :, :] = 0.0
        data[level, 0][tuple(slice(L.ghost, s - L.ghost) for s in L.shape)] = \
            exact[level, 0][tuple(slice(L.ghost, s - L.ghost) for s in L.shape)]
        fill_fine_ghosts(data, L, level)
        if symmetry != "none":
            fill_mirror_ghosts(data[level], L, np.ones((1, 3), dtype=np.int64))
        np.testing.assert_allclose(data[level], exact[level], rtol=0, atol=1e-12)


def test_prolongation_converges_at_fourth_order():
    errs = []
    for points in (16, 32, 64):
        L = MeshLayout(levels=2, points=points, outer=8.0)
        data = sample(L, lambda x, y, z: np.sin(0.7 * x) * np.cos(0.5 * y + 0.3 * z))
        errs.append(np.max(np.abs(prolong(L, data[0], 1) - data[1])))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(order > 3.7), order


@pytest.mark.parametrize("order, symmetry, field", [
    (2, "none", lambda x, y, z: 1 + x + 2 * y - z + 0.5 * x * y * z),
    (4, "none", lambda x, y, z: 1 + x**3 - 2 * y**2 * z + 0.3 * x * y**3 * z**2 + z**3),
    (4, "octant", lambda x, y, z: 1 + x**2 - 2 * y**2 * z**2 + 0.3 * x**2 * y**2 * z**2),
])
def test_restriction_is_exact_for_its_polynomials_and_touches_only_covered_points(
        order, symmetry, field):
    """Order 2 (the average) is exact for trilinear fields, order 4 (cubic interpolation,
    with the mirror images at a symmetry plane and one-sided at the outer edge) for tricubic
    ones; the fine ghosts it reads are garbage here, so it must not read the outer ones."""
    L = MeshLayout(levels=2, points=16, outer=8.0, symmetry=symmetry)
    data = sample(L, field)
    exact = data[0].copy()
    g = L.ghost
    interior = data[1, :, g:-g, g:-g, g:-g].copy()
    data[1] = np.nan
    data[1, :, g:-g, g:-g, g:-g] = interior
    data[0] += 7.0  # restriction must overwrite the covered points with the exact values
    restrict(data, L, 1, order=order, parity=np.ones((1, 3)))
    inner = (slice(g, -g),) * 3  # the coarse level's interior (its mirror ghosts are not)
    x, y, z = (c[inner] for c in np.broadcast_arrays(*L.coordinates(0)))
    R = L.half_width(1)
    covered = (np.abs(x) < R) & (np.abs(y) < R) & (np.abs(z) < R)
    got, want = data[0, 0][inner], exact[0][inner]
    np.testing.assert_allclose(got[covered], want[covered], atol=1e-11, rtol=1e-13)
    np.testing.assert_allclose(got[~covered], want[~covered] + 7.0, atol=1e-12)


def test_restriction_converges_at_its_order():
    """On a smooth field the error at the covered points falls as dx^2 and dx^4."""
    for order in (2, 4):
        errs = []
        for points in (16, 32, 64):
            L = MeshLayout(levels=2, points=points, outer=8.0)
            data = sample(L, lambda x, y, z: np.sin(0.7 * x) * np.cos(0.5 * y + 0.3 * z))
            exact = data[0].copy()
            restrict(data, L, 1, order=order, parity=np.ones((1, 3)))
            errs.append(np.max(np.abs(data[0] - exact)))
        measured = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        assert np.all(np.abs(measured - order) < 0.3), (order, measured)


def test_mirror_ghosts_carry_the_parity():
    L = MeshLayout(levels=1, points=16, outer=4.0, symmetry="octant")
    fields = ("alpha", "beta_z", "gamma_xy")
    f = [lambda x, y, z: 1 + x**2 + y**2 + z**2, lambda x, y, z: z * (1 + x**2),
         lambda x, y, z: x * y]
    lev = np.zeros((3, *L.shape))
    x, y, z = L.coordinates(0)
    for v in range(3):
        lev[v] = np.broadcast_to(f[v](x, y, z), L.shape)
    exact = lev.copy()
    for d in range(3):
        sl = [slice(None)] * 4
        sl[d + 1] = slice(0, L.ghost)
        lev[tuple(sl)] = np.nan
    fill_mirror_ghosts(lev, L, tensor_parity(fields))
    np.testing.assert_allclose(lev, exact, atol=1e-14)


def test_periodic_ghosts():
    L = MeshLayout(levels=1, points=16, outer=1.0)
    x, y, z = L.coordinates(0)  # the box [-1, 1) has period 2, that of sin(pi x)
    lev = np.broadcast_to(np.sin(np.pi * x) + np.cos(np.pi * y) * np.sin(np.pi * z),
                          L.shape)[None].copy()
    exact = lev.copy()
    g = L.ghost
    lev[:, :g] = lev[:, -g:] = np.nan
    lev[:, :, :g] = lev[:, :, -g:] = np.nan
    lev[:, :, :, :g] = lev[:, :, :, -g:] = np.nan
    fill_periodic_ghosts(lev, g)
    np.testing.assert_allclose(lev, exact, atol=1e-12)


@pytest.mark.parametrize("symmetry", ["none", "bitant", "octant"])
def test_the_ghost_shell_kernel_is_the_dense_prolongation_on_the_shell(symmetry):
    """The banded numba kernel of fill_fine_ghosts against the dense per-axis matrices of
    `prolong` on random data: every shell point (mirror faces left out) equal to round-off,
    and the fine interior untouched."""
    L = MeshLayout(levels=2, points=16, outer=8.0, symmetry=symmetry)
    rng = np.random.default_rng(3)
    data = rng.standard_normal((2, 3, *L.shape))
    before = data[1].copy()
    fill_fine_ghosts(data, L, 1)
    dense = prolong(L, data[0], 1)
    g = L.ghost
    shell = np.zeros(L.shape, dtype=bool)
    for d, m in enumerate(L.mirrored):
        idx = [slice(None)] * 3
        idx[d] = slice(L.shape[d] - g, None)
        shell[tuple(idx)] = True
        if not m:
            idx[d] = slice(0, g)
            shell[tuple(idx)] = True
    np.testing.assert_allclose(data[1][:, shell], dense[:, shell], rtol=0, atol=1e-13)
    np.testing.assert_array_equal(data[1][:, ~shell], before[:, ~shell])
