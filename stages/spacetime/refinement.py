"""Ghost zones of the nested mesh: mirror and periodic fills, prolongation and restriction.

METHOD.md 5.5: the fine level's ghost points are filled from the next coarser level by cubic
(4-point Lagrange) interpolation, applied axis by axis; after a step the coarse points covered
by the fine interior take the average of their 2^3 children (cell-centred restriction, exact
for trilinear fields). Mirror ghosts (bitant, octant) are parity times the interior image.

Levels share one array (levels, nvar, nx, ny, nz) (stages/spacetime/mesh.py). Prolongation
uses one (n_fine, n_coarse) weight matrix per axis, so a level is three tensor contractions.
"""

import functools

import numpy as np


def _lagrange4(t):
    """Weights of the cubic through nodes -1, 0, 1, 2 at 0 <= t < 1."""
    return np.array([-t * (t - 1) * (t - 2) / 6, (t + 1) * (t - 1) * (t - 2) / 2,
                     -(t + 1) * t * (t - 2) / 2, (t + 1) * t * (t - 1) / 6])


def prolongation_matrix(layout, fine_level, axis):
    """(n_fine, n_coarse) cubic-Lagrange weights from level fine_level - 1 to fine_level along
    one axis, every fine point included (ghosts too)."""
    xf = layout.axis(fine_level, axis)
    x0 = layout.origin(fine_level - 1)[axis]
    D = layout.dx(fine_level - 1)
    nc = layout.shape[axis]
    s = (xf - x0) / D
    base = np.floor(s).astype(np.int64)
    P = np.zeros((len(xf), nc))
    for row, (b, t) in enumerate(zip(base, s - base, strict=True)):
        if b - 1 < 0 or b + 2 >= nc:  # cannot happen for nested levels with >= 2 ghosts
            raise ValueError(f"fine level {fine_level} reaches beyond its coarse level's "
                             f"points along axis {axis}")
        P[row, b - 1:b + 3] = _lagrange4(t)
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
def _ghost_blocks(layout, level):
    """The fine ghost shell of `level` as disjoint index blocks, each a tensor product of row
    sets, with each axis's prolongation rows trimmed to the coarse columns they touch:
    [(rows (3,), columns (3,), matrices (3,))]. Faces below a mirror plane are left out."""
    g = layout.ghost
    P = [prolongation_matrix(layout, level, d) for d in range(3)]
    ghost_rows, inner_rows = [], []
    for d, mirrored in enumerate(layout.mirrored):
        n = layout.shape[d]
        rows = np.arange(n)
        shell = (rows >= n - g) if mirrored else ((rows < g) | (rows >= n - g))
        ghost_rows.append(rows[shell])
        inner_rows.append(rows[~shell])
    blocks = []
    for d in range(3):  # axis d in its ghost rows, earlier axes inside, later axes anywhere
        rows = [inner_rows[e] if e < d else ghost_rows[e] if e == d else np.arange(layout.shape[e])
                for e in range(3)]
        if any(len(r) == 0 for r in rows):
            continue
        cols, mats = [], []
        for e in range(3):
            sub = P[e][rows[e]]
            used = np.nonzero(np.any(sub != 0.0, axis=0))[0]
            c = slice(int(used[0]), int(used[-1]) + 1)
            cols.append(c)
            mats.append(np.ascontiguousarray(sub[:, c]))
        blocks.append((rows, cols, mats))
    return blocks


def fill_fine_ghosts(data, layout, level):
    """Outer ghost shell of `level` (faces that are not mirror planes) from level - 1: the
    cubic prolongation evaluated only on the shell, face block by face block."""
    prolong_ghosts(data[level - 1], data[level], layout, level)


def prolong_ghosts(coarse, fine, layout, level):
    """fill_fine_ghosts from a coarse level array (nvar, nx, ny, nz) given apart from the
    mesh's array: the coarse level at another time (subcycling's time interpolation)."""
    for rows, cols, mats in _ghost_blocks(layout, level):
        t = coarse[:, cols[0], cols[1], cols[2]]
        t = np.tensordot(mats[0], t, axes=([1], [1]))  # (fx, v, cy, cz)
        t = np.tensordot(mats[1], t, axes=([1], [2]))  # (fy, fx, v, cz)
        t = np.tensordot(mats[2], t, axes=([1], [3]))  # (fz, fy, fx, v)
        fine[:, rows[0][:, None, None], rows[1][None, :, None], rows[2][None, None, :]] = \
            t.transpose(3, 2, 1, 0)


def restrict(data, layout, level):
    """Coarse points of level - 1 whose 2^3 children lie in the interior of `level` take the
    children's average."""
    g = layout.ghost
    fine = data[level]
    sl = tuple(slice(g, layout.shape[d] - g) for d in range(3))
    inner = fine[(slice(None), *sl)]
    nv = inner.shape[0]
    m = [s // 2 for s in inner.shape[1:]]
    avg = inner.reshape(nv, m[0], 2, m[1], 2, m[2], 2).mean(axis=(2, 4, 6))
    # the first interior fine cell's parent in coarse index space
    start = []
    for d in range(3):
        xf0 = layout.axis(level, d)[g]
        xc = layout.axis(level - 1, d)
        start.append(int(np.argmin(np.abs(xc - (xf0 + 0.5 * layout.dx(level))))))
    target = tuple(slice(s, s + n) for s, n in zip(start, m, strict=True))
    data[level - 1][(slice(None), *target)] = avg


def fill_mirror_ghosts(level_data, layout, parity):
    """Ghosts below each mirror plane of one level (nvar, nx, ny, nz): parity x interior image."""
    g = layout.ghost
    for d, mirrored in enumerate(layout.mirrored):
        if not mirrored:
            continue
        src = [slice(None)] * 4
        dst = [slice(None)] * 4
        dst[d + 1] = slice(0, g)
        src[d + 1] = slice(2 * g - 1, g - 1, -1)  # interior g .. 2g-1, reversed
        level_data[tuple(dst)] = level_data[tuple(src)] * parity[:, d].reshape(-1, 1, 1, 1)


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
