"""Quintic Hermite mesh -> particle interpolation (stages/coupling/hermite.py, METHOD.md 6)."""

from fractions import Fraction
from itertools import product

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from numpy.polynomial import polynomial as P

from stages.coupling.hermite import covered_box, interpolate, interpolate_fields, stencil_margin
from stages.spacetime.mesh import MeshLayout, tensor_parity

ONES = np.ones((1, 3), dtype=np.int64)


def fill(layout, *funcs):
    """Grid functions (levels, nvar, ...) from analytic f(x, y, z), ghosts included."""
    data = layout.empty(len(funcs))
    for lev in range(layout.levels):
        x, y, z = layout.coordinates(lev)
        for v, f in enumerate(funcs):
            data[lev, v] = f(x, y, z)
    return data


def inside(layout, level, n, rng, shrink=0.0):
    """n uniform points in the region a level covers, pulled in by `shrink` cells."""
    lo, hi = covered_box(layout, level)
    pad = shrink * layout.dx(level)
    return rng.uniform(lo + pad, hi - pad, size=(n, 3))


def smooth(x, y, z):
    return np.exp(0.3 * x - 0.2 * y) * np.sin(0.7 * y + 0.4 * z + 0.3) * np.cos(0.5 * x - 0.3 * z)


def smooth_grad(x, y, z):
    e = np.exp(0.3 * x - 0.2 * y)
    s, cs = np.sin(0.7 * y + 0.4 * z + 0.3), np.cos(0.7 * y + 0.4 * z + 0.3)
    c, sn = np.cos(0.5 * x - 0.3 * z), np.sin(0.5 * x - 0.3 * z)
    return np.stack([e * s * (0.3 * c - 0.5 * sn), e * c * (0.7 * cs - 0.2 * s),
                     e * (0.4 * cs * c + 0.3 * s * sn)], axis=-1)


def order(errors):
    """Observed orders between successive halvings of dx."""
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


# --- 1. exact for quintics ------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["tensor", "total"])
def test_exact_for_quintic_polynomials(kind):
    rng = np.random.default_rng(11)
    layout = MeshLayout(levels=1, points=16, outer=4.0)
    c = rng.normal(size=(6, 6, 6))
    if kind == "total":
        a, b, d = np.indices(c.shape)
        c[a + b + d > 5] = 0.0
    s = 0.25  # scaled coordinates keep every term O(1)

    def f(x, y, z):
        return P.polyval3d(*np.broadcast_arrays(s * x, s * y, s * z), c)

    pos = inside(layout, 0, 300, rng)
    vals, grads, level = interpolate_fields(fill(layout, f), layout, ONES, pos)
    assert np.all(level == 0)
    x, y, z = s * pos.T
    exact = P.polyval3d(x, y, z, c)
    exact_grad = np.stack([s * P.polyval3d(x, y, z, P.polyder(c, axis=ax)) for ax in range(3)],
                          axis=-1)
    scale = np.abs(exact).max()
    assert np.abs(vals[:, 0] - exact).max() < 1e-12 * scale
    assert np.abs(grads[:, :, 0] - exact_grad).max() < 1e-12 * np.abs(exact_grad).max()


# --- 2. convergence order -------------------------------------------------------------------


def test_convergence_order_on_smooth_field():
    # Asymptotically the value error is O(dx^6) (quintic Hermite remainder) and the gradient
    # error O(dx^5); at these spacings the O(dx^7) / O(dx^6) terms of the 6th-order FD node
    # derivatives still dominate (measured ~7 and ~6), so neither may fall below its
    # asymptotic order. A 4th-order FD would give 5 and 4.
    rng = np.random.default_rng(2)
    pos = rng.uniform(-3.5, 3.5, size=(300, 3))
    ev, eg = [], []
    for points in (16, 32, 64):
        layout = MeshLayout(levels=1, points=points, outer=4.0)
        vals, grads, level = interpolate_fields(fill(layout, smooth), layout, ONES, pos)
        assert np.all(level == 0)
        ev.append(np.abs(vals[:, 0] - smooth(*pos.T)).max())
        eg.append(np.abs(grads[:, :, 0] - smooth_grad(*pos.T)).max())
    assert np.all(order(ev) > 5.5), (ev, order(ev))
    assert np.all(order(eg) > 4.5), (eg, order(eg))
    assert ev[-1] < 1e-9 and eg[-1] < 1e-7


# --- 3. continuity across cell faces --------------------------------------------------------


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_continuous_across_cell_faces(axis):
    # Random grid data: a broken C^0 or C^1 join would jump by O(1) there.
    rng = np.random.default_rng(3 + axis)
    layout = MeshLayout(levels=1, points=16, outer=4.0)
    data = rng.normal(size=(1, 2, *layout.shape))
    dx = layout.dx(0)
    base = inside(layout, 0, 40, rng, shrink=1.0)
    face = rng.integers(4, layout.shape[axis] - 5, size=40)
    base[:, axis] = layout.axis(0, axis)[face]  # a node: the face between two cells
    eps = 1e-9 * dx
    lo, hi = base.copy(), base.copy()
    lo[:, axis] -= eps
    hi[:, axis] += eps
    vlo, glo, _ = interpolate_fields(data, layout, np.ones((2, 3), np.int64), lo)
    vhi, ghi, _ = interpolate_fields(data, layout, np.ones((2, 3), np.int64), hi)
    # the value's change is its slope times 2 eps (to O(eps^2)): the rest is round-off
    slope = 0.5 * (glo[:, axis] + ghi[:, axis])
    assert np.abs(vhi - vlo - 2.0 * eps * slope).max() < 1e-12
    # the gradient's change is 2 eps times a second derivative of O(10/dx^2)
    assert np.abs(ghi - glo).max() * dx < 1e-7


# --- 4. level boundaries and level selection ------------------------------------------------


def test_level_selection():
    layout = MeshLayout(levels=3, points=16, outer=4.0)
    # covered |x| < R_l + dx_l/2: 4.25, 2.125, 1.0625 on levels 0, 1, 2
    r = np.array([0.0, 0.5, 1.05, 1.07, 2.1, 2.13, 4.2, 4.26, 9.0])
    want = np.array([2, 2, 2, 1, 1, 0, 0, -1, -1])
    for sign in (1.0, -1.0):
        for axis in range(3):
            pos = np.full((r.size, 3), 0.01)
            pos[:, axis] = sign * r
            _, _, level = interpolate_fields(layout.empty(1), layout, ONES, pos)
            assert np.array_equal(level, want), (sign, axis, level)
    # every axis must fit: inside level 2 along x and y, only level 0 along z
    _, _, level = interpolate_fields(layout.empty(1), layout, ONES, [[0.5, -0.5, -3.0]])
    assert level[0] == 0
    # bitant: z < 0 uses |z|
    bitant = MeshLayout(levels=3, points=16, outer=4.0, symmetry="bitant")
    pos = np.array([[0.1, 0.1, -1.05], [0.1, 0.1, -1.07], [0.1, 0.1, -4.26], [-4.26, 0.1, 0.1]])
    _, _, level = interpolate_fields(bitant.empty(1), bitant, ONES, pos)
    assert np.array_equal(level, [2, 1, -1, -1])


def test_outside_every_level_is_zeroed():
    layout = MeshLayout(levels=2, points=16, outer=4.0)
    data = fill(layout, smooth)
    pos = np.array([[0.3, 0.2, 0.1], [5.0, 0.0, 0.0], [0.0, 0.0, -4.3]])
    origin, dx, mirrored = layout.meta()
    vals, grads = np.full((3, 1), np.nan), np.full((3, 3, 1), np.nan)
    level = np.full(3, 7, dtype=np.int64)
    interpolate(data, origin, dx, mirrored, ONES, pos, vals, grads, level)
    assert np.array_equal(level, [1, -1, -1])
    assert np.all(vals[1:] == 0.0) and np.all(grads[1:] == 0.0)
    assert np.all(np.isfinite(vals)) and np.all(np.isfinite(grads))


def test_stencil_margin_matches_covered_box():
    below, above = stencil_margin()
    assert (below, above) == (3, 4)
    layout = MeshLayout(levels=1, points=16, outer=4.0, symmetry="bitant")
    lo, hi = covered_box(layout, 0)
    dx = layout.dx(0)
    assert np.allclose(lo, layout.origin(0) + below * dx)
    assert np.allclose(hi, layout.origin(0) + (np.array(layout.shape) - above) * dx)
    # ghost = 4 lets a level reach half a cell past its interior (and across a mirror plane)
    assert np.allclose(hi, [4.0 + dx / 2] * 3)
    assert np.allclose(lo, [-4.0 - dx / 2, -4.0 - dx / 2, -dx / 2])
    data = fill(layout, smooth)
    pos = np.array([lo + 1e-9 * dx, hi - 1e-9 * dx, lo - [1e-9 * dx, 0, 0]])
    pos[2, 2] = 0.0
    _, _, level = interpolate_fields(data, layout, ONES, pos)
    assert np.array_equal(level, [0, 0, -1])


def test_level_boundary_jump_is_small_and_converges():
    # Both levels hold the same analytic field, so the jump where a particle changes level is
    # the coarse level's interpolation error: O(dx^6) in values, O(dx^5) in gradients.
    rng = np.random.default_rng(4)
    yz = rng.uniform(-1.5, 1.5, size=(50, 2))
    jv, jg = [], []
    for points in (16, 32, 64):
        layout = MeshLayout(levels=2, points=points, outer=4.0)
        data = fill(layout, smooth)
        hi = covered_box(layout, 1)[1][0]
        delta = 1e-9 * layout.dx(1)
        pos = np.concatenate([np.column_stack([np.full(50, hi - delta), yz]),
                              np.column_stack([np.full(50, hi + delta), yz])])
        vals, grads, level = interpolate_fields(data, layout, ONES, pos)
        assert np.all(level[:50] == 1) and np.all(level[50:] == 0)
        jv.append(np.abs(vals[:50] - vals[50:]).max())
        jg.append(np.abs(grads[:50] - grads[50:]).max())
        # small: at the error of the coarse level, not O(1)
        assert jv[-1] < 1e-3 * np.abs(vals).max()
    assert np.all(order(jv) > 5.5), (jv, order(jv))
    assert np.all(order(jg) > 4.5), (jg, order(jg))


# --- 5. mirror symmetry ---------------------------------------------------------------------

FIELDS = ("alpha", "beta_x", "beta_z", "gamma_xy", "gamma_xz", "gamma_zz")


def _bump(x, y, z):
    # even in every axis, not separable
    return np.exp(-0.05 * x**2 - 0.1 * y**2 - 0.07 * z**2 + 0.002 * x**2 * z**2)


def _bump_grad(x, y, z):
    g = _bump(x, y, z)
    return np.stack([g * (-0.1 * x + 0.004 * x * z**2), g * (-0.2 * y),
                     g * (-0.14 * z + 0.004 * x**2 * z)], axis=-1)


def parity_field(p):
    """Analytic field with parities p (3,): x^a y^b z^c times an even bump, a = (1 - p)/2."""
    e = (1 - np.asarray(p)) // 2

    def f(x, y, z):
        return x ** e[0] * y ** e[1] * z ** e[2] * _bump(x, y, z)

    def grad(x, y, z):
        m = x ** e[0] * y ** e[1] * z ** e[2]
        dm = np.stack([e[0] * y ** e[1] * z ** e[2], e[1] * x ** e[0] * z ** e[2],
                       e[2] * x ** e[0] * y ** e[1]], axis=-1)
        return m[..., None] * _bump_grad(x, y, z) + dm * _bump(x, y, z)[..., None]

    return f, grad


@pytest.mark.parametrize("symmetry", ["bitant", "octant"])
def test_mirror_symmetry(symmetry):
    rng = np.random.default_rng(5)
    parity = tensor_parity(FIELDS)
    funcs = [parity_field(p) for p in parity]
    mirrored = MeshLayout(levels=2, points=16, outer=4.0, symmetry=symmetry)
    full = MeshLayout(levels=2, points=16, outer=4.0)
    pos = rng.uniform(-3.9, 3.9, size=(400, 3))
    pos[:8] = [[sx * 0.3, sy * 0.7, sz * 0.05] for sx, sy, sz in product((1, -1), repeat=3)]
    vm, gm, lm = interpolate_fields(fill(mirrored, *(f for f, _ in funcs)), mirrored, parity, pos)
    vf, gf, lf = interpolate_fields(fill(full, *(f for f, _ in funcs)), full, parity, pos)
    assert np.all(lm >= 0) and np.array_equal(lm, lf)
    # Both layouts' points lie on the same lattice (x = (k + 1/2) dx), the stencil of a
    # mirrored cell is the mirror image of the stencil, and the scheme is reflection
    # symmetric: the mirrored interpolant equals the full one to round-off.
    assert np.abs(vm - vf).max() < 1e-13
    assert np.abs(gm - gf).max() < 1e-13
    # ... and both approximate the analytic field, signs included
    for v, (f, grad) in enumerate(funcs):
        # relative interpolation error at dx = 0.5 is ~1e-5 (~1e-4 for gradients); a wrong
        # sign or a wrong mirror image would be O(1)
        exact, exact_grad = f(*pos.T), grad(*pos.T)
        assert np.abs(vm[:, v] - exact).max() < 1e-4 * np.abs(exact).max()
        assert np.abs(gm[:, :, v] - exact_grad).max() < 1e-3 * np.abs(exact_grad).max()
    neg = pos[:, 2] < 0
    assert neg.sum() > 100


# --- 6. slow readable twin: the 216-coefficient form ----------------------------------------

FD = {1: [Fraction(c) for c in ("-1/60", "3/20", "-3/4", "0", "3/4", "-3/20", "1/60")],
      2: [Fraction(c) for c in ("1/90", "-3/20", "3/2", "-49/18", "3/2", "-3/20", "1/90")]}
PSI = [Polynomial([1, 0, 0, -10, 15, -6]), Polynomial([0, 1, 0, -6, 8, -3]),
       Polynomial([0, 0, 0.5, -1.5, 1.5, -0.5])]


def fd_at_nodes(block, axis, order, h):
    """d^order/dx^order along `axis` at the cell's two nodes (block indices 3 and 4)."""
    block = np.moveaxis(block, axis, 0)
    if order == 0:
        out = block[3:5]
    else:
        out = sum(float(c) * block[3 + o:5 + o] for c, o in zip(FD[order], range(-3, 4),
                                                                 strict=True)) / h**order
    return np.moveaxis(out, 0, axis)


def hermite_1d(a, node, z, deriv):
    """Weight of the a-th derivative at node 0 or 1: psi_a(z), or (-1)^a psi_a(1-z); deriv=1
    gives d/dz of it."""
    p = PSI[a].deriv(deriv)
    return p(z) if node == 0 else (-1) ** a * (-1) ** deriv * p(1.0 - z)


def twin(f, origin, h, x):
    """Value and gradient at x from the 27 derivatives at the 8 corners (216 coefficients)."""
    s = (np.asarray(x) - origin) / h
    i0 = np.floor(s).astype(int)
    z = s - i0
    block = f[i0[0] - 3:i0[0] + 5, i0[1] - 3:i0[1] + 5, i0[2] - 3:i0[2] + 5]
    val, grad = 0.0, np.zeros(3)
    for a, b, c in product(range(3), repeat=3):
        der = fd_at_nodes(fd_at_nodes(fd_at_nodes(block, 0, a, h), 1, b, h), 2, c, h)
        for cx, cy, cz in product(range(2), repeat=3):
            coef = h ** (a + b + c) * der[cx, cy, cz]
            hx = [hermite_1d(a, cx, z[0], k) for k in (0, 1)]
            hy = [hermite_1d(b, cy, z[1], k) for k in (0, 1)]
            hz = [hermite_1d(c, cz, z[2], k) for k in (0, 1)]
            val += coef * hx[0] * hy[0] * hz[0]
            grad += coef * np.array([hx[1] * hy[0] * hz[0], hx[0] * hy[1] * hz[0],
                                     hx[0] * hy[0] * hz[1]]) / h
    return val, grad


def test_matches_216_coefficient_twin():
    rng = np.random.default_rng(6)
    layout = MeshLayout(levels=1, points=16, outer=4.0)
    data = rng.normal(size=(1, 2, *layout.shape))
    pos = inside(layout, 0, 25, rng)
    vals, grads, _ = interpolate_fields(data, layout, np.ones((2, 3), np.int64), pos)
    h = layout.dx(0)
    for n, x in enumerate(pos):
        for v in range(2):
            tv, tg = twin(data[0, v], layout.origin(0), h, x)
            assert abs(vals[n, v] - tv) < 1e-12
            assert np.abs(grads[n, :, v] - tg).max() * h < 1e-12


def test_values_alone_are_those_of_the_full_pass_mirrors_and_off_mesh_included():
    """gradients=False (the metric's rate at the particles) does half the work and returns the
    same values, with the mirror parities and 0 off the mesh."""
    rng = np.random.default_rng(8)
    parity = tensor_parity(FIELDS)
    layout = MeshLayout(levels=2, points=16, outer=4.0, symmetry="bitant")
    data = rng.normal(size=(2, len(FIELDS), *layout.shape))
    pos = rng.uniform(-3.9, 3.9, size=(300, 3))
    pos[:3] = [[0.1, 0.2, 9.0], [0.3, -0.2, -0.4], [-1.0, 2.0, -3.0]]  # off, below the plane
    vals, grads, level = interpolate_fields(data, layout, parity, pos)
    alone, none, level_alone = interpolate_fields(data, layout, parity, pos, gradients=False)
    assert none is None and np.array_equal(level, level_alone) and level[0] == -1
    assert np.all(alone[0] == 0.0)
    assert np.abs(alone - vals).max() <= 1e-14 * np.abs(vals).max()


def test_rejects_bad_shapes():
    layout = MeshLayout(levels=2, points=16, outer=4.0)
    with pytest.raises(ValueError, match="data must have shape"):
        interpolate_fields(np.zeros((1, 1, *layout.shape)), layout, ONES, [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="parity"):
        interpolate_fields(layout.empty(2), layout, ONES, [[0.0, 0.0, 0.0]])
