"""Ghost zones of the nested mesh: mirror and periodic fills, prolongation and restriction.

METHOD.md 5.5: the fine level's ghost points are filled from the next coarser level by cubic
(4-point Lagrange) interpolation, applied axis by axis; after a step the coarse points covered
by the fine interior take the average of their 2^3 children (cell-centred restriction, exact
for trilinear fields). Mirror ghosts (bitant, octant) are parity times the interior image.

Levels share one array (levels, nvar, nx, ny, nz) (stages/spacetime/mesh.py). Prolongation
takes 4 coarse columns per fine point and axis (prolongation_band): the ghost shell by a numba
kernel axis after axis, a whole level (`prolong`, for checks) by three tensor contractions.
"""

import dataclasses
import functools

import numba
import numpy as np
from numba import prange


def _lagrange4(t):
    """Weights of the cubic through nodes -1, 0, 1, 2 at 0 <= t < 1."""
    return np.array([-t * (t - 1) * (t - 2) / 6, (t + 1) * (t - 1) * (t - 2) / 2,
                     -(t + 1) * t * (t - 2) / 2, (t + 1) * t * (t - 1) / 6])


def prolongation_band(layout, fine_level, axis):
    """(first (n_fine,) int64, weights (n_fine, 4)): the cubic-Lagrange weights from level
    fine_level - 1 to fine_level along one axis on coarse columns first .. first + 3, for
    every fine point (ghosts too)."""
    xf = layout.axis(fine_level, axis)
    s = (xf - layout.origin(fine_level - 1)[axis]) / layout.dx(fine_level - 1)
    base = np.floor(s).astype(np.int64)
    if base.min() - 1 < 0 or base.max() + 2 >= layout.shape[axis]:
        # cannot happen for nested levels with >= 2 ghosts
        raise ValueError(f"fine level {fine_level} reaches beyond its coarse level's "
                         f"points along axis {axis}")
    return base - 1, _lagrange4(s - base).T


def prolongation_matrix(layout, fine_level, axis):
    """(n_fine, n_coarse) cubic-Lagrange weights from level fine_level - 1 to fine_level along
    one axis, every fine point included (ghosts too)."""
    first, wts = prolongation_band(layout, fine_level, axis)
    P = np.zeros((len(first), layout.shape[axis]))
    for m in range(4):
        P[np.arange(len(first)), first + m] = wts[:, m]
    return P


def prolong(layout, coarse, fine_level):
    """The fine level's grid functions (nvar, nx, ny, nz) interpolated from `coarse`, the
    level below it, with its ghosts filled."""
    out = coarse
    for d in range(3):
        P = prolongation_matrix(layout, fine_level, d)
        out = np.moveaxis(np.tensordot(out, P, axes=([d + 1], [1])), -1, d + 1)
    return out


@functools.lru_cache(maxsize=64)
def _stencils(layout, level):
    """prolongation_band of the three axes as kernel arrays ((3, n) int64, (3, n, 4))."""
    n = max(layout.shape)
    col = np.zeros((3, n), dtype=np.int64)
    wt = np.zeros((3, n, 4))
    for d in range(3):
        first, wts = prolongation_band(layout, level, d)
        col[d, :len(first)] = first
        wt[d, :len(first)] = wts
    return col, wt


@functools.lru_cache(maxsize=64)
def _ghost_faces(layout, level):
    """The fine ghost shell of `level` as disjoint boxes of fine indices, (nbox, 2, 3) int64
    [lo, hi): on each axis in turn its low and high ghost slabs, the axes before it restricted
    to their inner rows, those after it whole. Faces below a mirror plane are left out."""
    g = layout.ghost
    shape = layout.shape
    boxes = []
    for d, mirrored in enumerate(layout.mirrored):
        slabs = [(shape[d] - g, shape[d])] if mirrored else [(0, g), (shape[d] - g, shape[d])]
        for lo_d, hi_d in slabs:
            lo = [g if e < d and not layout.mirrored[e] else 0 for e in range(3)]
            hi = [shape[e] - g if e < d else shape[e] for e in range(3)]
            lo[d], hi[d] = lo_d, hi_d
            if all(h > l for l, h in zip(lo, hi, strict=True)):
                boxes.append((lo, hi))
    return np.array(boxes, dtype=np.int64).reshape(-1, 2, 3)


@numba.njit(cache=True, parallel=True)
def _prolong_boxes(coarse, fine, boxes, col, wt):
    """fine[:, box] = the tensor-product cubic of coarse, axis by axis (z, then y, then x), on
    the coarse columns each box needs."""
    nv = coarse.shape[0]
    for task in prange(nv * boxes.shape[0]):
        v = task % nv
        b = task // nv
        lo, hi = boxes[b, 0], boxes[b, 1]
        nfx, nfy, nfz = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
        cx0, cy0 = col[0, lo[0]], col[1, lo[1]]
        ncx = col[0, hi[0] - 1] + 4 - cx0
        ncy = col[1, hi[1] - 1] + 4 - cy0
        tz = np.empty((ncx, ncy, nfz))
        for i in range(ncx):
            for j in range(ncy):
                for c in range(nfz):
                    f = lo[2] + c
                    k0 = col[2, f]
                    s = 0.0
                    for m in range(4):
                        s += wt[2, f, m] * coarse[v, cx0 + i, cy0 + j, k0 + m]
                    tz[i, j, c] = s
        ty = np.empty((ncx, nfy, nfz))
        for i in range(ncx):
            for bb in range(nfy):
                f = lo[1] + bb
                j0 = col[1, f] - cy0
                for c in range(nfz):
                    s = 0.0
                    for m in range(4):
                        s += wt[1, f, m] * tz[i, j0 + m, c]
                    ty[i, bb, c] = s
        for a in range(nfx):
            f = lo[0] + a
            i0 = col[0, f] - cx0
            for bb in range(nfy):
                for c in range(nfz):
                    s = 0.0
                    for m in range(4):
                        s += wt[0, f, m] * ty[i0 + m, bb, c]
                    fine[v, lo[0] + a, lo[1] + bb, lo[2] + c] = s


def fill_fine_ghosts(data, layout, level):
    """Outer ghost shell of `level` (faces that are not mirror planes) from level - 1: the
    cubic prolongation evaluated only on the shell, face slab by face slab, with each axis's
    4-point band (a numba kernel; the dense per-axis matrices of `prolong` cost 8x more here)."""
    prolong_ghosts(data[level - 1], data[level], layout, level)


def prolong_ghosts(coarse, fine, layout, level):
    """fill_fine_ghosts from a coarse level array (nvar, nx, ny, nz) given apart from the
    mesh's array: the coarse level at another time (subcycling's time interpolation)."""
    col, wt = _stencils(layout, level)
    _prolong_boxes(np.ascontiguousarray(coarse), fine, _ghost_faces(layout, level), col, wt)


@functools.lru_cache(maxsize=64)
def parent_box(layout, level):
    """([lo, hi) (2, 3) int64): the box of level - 1's points that the prolongation into
    `level` reads (its whole extent, ghosts included, with the cubic's columns)."""
    col, _ = _stencils(layout, level)
    n = np.array(layout.shape)
    return np.array([col[np.arange(3), 0], col[np.arange(3), n - 1] + 4], dtype=np.int64)


# cubic Lagrange weights at the midpoint of fine points 1 and 2 of four (centred), and of
# points 2 and 3 (the last pair before an edge) or 0 and 1 (the first): 4th order either way
_CENTRED = np.array([-1.0, 9.0, 9.0, -1.0]) / 16.0
_LAST = np.array([1.0, -5.0, 15.0, 5.0]) / 16.0
_FIRST = _LAST[::-1].copy()


def restrict(data, layout, level, order=4, parity=None):
    """Coarse points of level - 1 whose 2^3 children lie in the interior of `level` take the
    fine level's value at their centre. Order 4: the tensor product of cubic interpolations
    along each axis from four fine points (centred where they are interior or mirror images,
    one-sided at the level's outer edge, whose ghosts are not yet filled after a step; the
    mirror ghosts are filled here first, with `parity` (nvar, 3)), exact for tricubic fields.
    Order 2: the children's average, exact for trilinear fields and positive for positive
    ones (the matter sources). The average capped the metric's nested-mesh convergence at
    second order, and near a black hole it made the horizon's area drift: M_irr of the
    bssn-puncture mesh fell by 1.1e-2 in 60 M, and stays within 3e-5 from 24 M to 60 M with
    the cubic (README, Horizons)."""
    g = layout.ghost
    m = [(layout.shape[d] - 2 * g) // 2 for d in range(3)]
    if order == 4 and any(layout.mirrored):
        if parity is None:
            raise ValueError("a 4th-order restriction on a mirrored mesh needs the parity")
        fill_mirror_ghosts(data[level], layout, parity)
    if order not in (2, 4):
        raise ValueError(f"restriction order must be 2 or 4, not {order}")
    base = np.empty((3, max(m)), np.int64)
    weights = np.zeros((3, max(m), order))
    start = np.empty(3, np.int64)
    for d in range(3):
        xf0 = layout.axis(level, d)[g]
        xc = layout.axis(level - 1, d)
        start[d] = int(np.argmin(np.abs(xc - (xf0 + 0.5 * layout.dx(level)))))
        i = np.arange(m[d])
        if order == 2:  # the two children
            base[d, : m[d]], weights[d, : m[d]] = g + 2 * i, 0.5
        else:
            base[d, : m[d]], weights[d, : m[d]] = g + 2 * i - 1, _CENTRED
            weights[d, m[d] - 1], base[d, m[d] - 1] = _LAST, g + 2 * m[d] - 4
            if not layout.mirrored[d]:
                weights[d, 0], base[d, 0] = _FIRST, g
    _restrict(data[level], data[level - 1], start, np.array(m, np.int64), base, weights)


@numba.njit(cache=True, parallel=True)
def _restrict(fine, coarse, start, m, base, w):
    """coarse[:, start + (i, j, k)] = sum over a, b, c < taps of w[0, i, a] w[1, j, b]
    w[2, k, c] fine[:, base[0, i] + a, base[1, j] + b, base[2, k] + c]."""
    nv = fine.shape[0]
    taps = w.shape[2]
    for task in prange(nv * m[0]):
        v = task // m[0]
        i = task - v * m[0]
        fi = base[0, i]
        for j in range(m[1]):
            fj = base[1, j]
            for k in range(m[2]):
                fk = base[2, k]
                acc = 0.0
                for a in range(taps):
                    for b in range(taps):
                        row = 0.0
                        for c in range(taps):
                            row += w[2, k, c] * fine[v, fi + a, fj + b, fk + c]
                        acc += w[0, i, a] * w[1, j, b] * row
                coarse[v, start[0] + i, start[1] + j, start[2] + k] = acc


def fill_mirror_ghosts(level_data, layout, parity):
    """Ghosts below each mirror plane of one level (nvar, nx, ny, nz): parity x interior image."""
    g = layout.ghost
    for d, mirrored in enumerate(layout.mirrored):
        if not mirrored:
            continue
        _mirror(level_data, d, g, np.ascontiguousarray(parity[:, d], dtype=np.float64))


@numba.njit(cache=True, parallel=True)
def _mirror(data, d, g, sign):
    """data[v] at index q < g along axis d = sign[v] x data[v] at 2g - 1 - q (the interior
    g .. 2g - 1, reversed)."""
    nv, nx, ny, nz = data.shape
    for task in prange(nv * g):
        v = task // g
        q = task - v * g
        src = 2 * g - 1 - q
        sv = sign[v]
        if d == 0:
            for j in range(ny):
                for k in range(nz):
                    data[v, q, j, k] = sv * data[v, src, j, k]
        elif d == 1:
            for i in range(nx):
                for k in range(nz):
                    data[v, i, q, k] = sv * data[v, i, src, k]
        else:
            for i in range(nx):
                for j in range(ny):
                    data[v, i, j, q] = sv * data[v, i, j, src]


def fill_periodic_ghosts(level_data, ghost, axes=(0, 1, 2)):
    """Ghosts of one level (nvar, nx, ny, nz) from the opposite interior faces (periodic box)."""
    g = ghost
    for d in axes:
        n = level_data.shape[d + 1] - 2 * g
        lo = [slice(None)] * 4
        hi = [slice(None)] * 4
        lo[d + 1], hi[d + 1] = slice(0, g), slice(n, n + g)
        level_data[tuple(lo)] = level_data[tuple(hi)]
        lo[d + 1], hi[d + 1] = slice(n + g, n + 2 * g), slice(g, 2 * g)
        level_data[tuple(lo)] = level_data[tuple(hi)]


def drop_finest_level(layout, u):
    """(layout, u) without the finest level: the level below already holds its restriction
    at every covered point, so nothing is lost outside it (issue 18: the finest level of a
    collapse, once the horizon outgrows it)."""
    return dataclasses.replace(layout, levels=layout.levels - 1), np.ascontiguousarray(u[:-1])


def add_finest_level(layout, u):
    """(layout, u) with one more level inside the finest: half its extent, the same points,
    every value (ghosts too) the cubic prolongation of the old finest level, as a collapse
    needs (issue 18; METHOD.md 5.5: finer levels switched on as the lapse falls). The caller
    enforces the algebraic constraints and fills the ghosts."""
    new = dataclasses.replace(layout, levels=layout.levels + 1)
    out = np.empty((new.levels, *u.shape[1:]))
    out[:-1] = u
    out[-1] = prolong(new, u[-1], new.levels - 1)
    return new, out
