"""Diagnostics of a BSSN state on the nested mesh: constraint norms, lapse, ADM mass, errors.

Norms are over the composite grid: each level contributes its interior points that no finer
level's interior covers, weighted by the cell volume dx^3 (a mirrored octant or half stands
for the whole by symmetry, and the weight cancels in the mean), optionally without the points
inside `mask_radius` (a black hole's interior, where the constraints are not meant to converge).
L2 norm = sqrt(sum f^2 dV / sum dV).

ADM mass estimate: M = -(1/2 pi) oint d_i psi dS^i with psi = W^(-1/2), on the faces of a cube
about the origin on the coarsest level (exact for Brill-Lindquist data at any radius;
the ADM mass wherever the conformal metric is flat to O(1/r^2), far from the sources).
"""

import numpy as np

from stages.spacetime import bssn_rhs
from stages.spacetime import bssn_vars as bv
from stages.spacetime.vacuum_data import exact_adm


def composite_weights(layout, mask_radius=0.0):
    """(levels, nx, ny, nz) cell volumes of the points each level owns in the composite grid
    (0 on ghosts, on points a finer level covers, and within mask_radius of the origin)."""
    g = layout.ghost
    wts = np.zeros((layout.levels, *layout.shape))
    for level in range(layout.levels):
        x, y, z = layout.coordinates(level)
        inside = np.ones(layout.shape, dtype=bool)
        for d, c in enumerate((x, y, z)):
            idx = np.arange(layout.shape[d]).reshape(c.shape)
            inside &= (idx >= g) & (idx < layout.shape[d] - g)
        if level + 1 < layout.levels:
            R = layout.half_width(level + 1)
            covered = np.ones(layout.shape, dtype=bool)
            for c in (x, y, z):
                covered &= np.abs(c) < R
            inside &= ~covered
        if mask_radius > 0.0:
            inside &= x * x + y * y + z * z >= mask_radius**2
        wts[level][inside] = layout.dx(level) ** 3
    return wts


def _l2(f2, wts):
    total = wts.sum()
    return float(np.sqrt(np.sum(f2 * wts) / total)) if total > 0 else 0.0


def constraint_norms(u, layout, params, wts, sources=None):
    """{'H_L2', 'M_L2', 'G_L2', 'H_max'} over the composite grid; M and G as vector lengths."""
    con = np.zeros((layout.levels, bssn_rhs.NCON, *layout.shape))
    for level in range(layout.levels):
        bssn_rhs.constraints(u[level], layout.dx(level), params.fd_order,
                             None if sources is None else sources[level], con[level],
                             ghost=layout.ghost)
    H2 = con[:, 0] ** 2
    owned = wts > 0
    return {"H_L2": _l2(H2, wts), "M_L2": _l2(np.sum(con[:, 1:4] ** 2, axis=1), wts),
            "G_L2": _l2(np.sum(con[:, 4:7] ** 2, axis=1), wts),
            "H_max": float(np.sqrt(H2[owned].max())) if owned.any() else 0.0}


def min_lapse(u, layout):
    g = layout.ghost
    return float(u[:, bv.ALPHA, g:-g, g:-g, g:-g].min())


def adm_mass(u, layout, radius):
    """ADM mass estimate from the conformal factor on the cube |x_i| = a (level 0), a the cell
    face nearest `radius`: the flux through each face is (psi_out - psi_in) / dx summed over the
    cells inside the cube, so the faces close exactly (a discrete Gauss theorem)."""
    g = layout.ghost
    dx = layout.dx(0)
    a = dx * max(1, round(radius / dx))
    psi = u[0, bv.W] ** -0.5
    origin = layout.origin(0)
    axes = [layout.axis(0, d) for d in range(3)]
    total = 0.0
    for d in range(3):
        others = [e for e in range(3) if e != d]
        m = [(np.abs(axes[e]) < a) & (np.arange(layout.shape[e]) >= g)
             & (np.arange(layout.shape[e]) < layout.shape[e] - g) for e in others]
        # a mirrored axis holds the + face only (its mirror twin carries the same flux), and
        # a face cut by a mirror plane stands for twice itself
        copies = np.prod([2 if layout.mirrored[e] else 1 for e in range(3)])
        for sign in (1.0,) if layout.mirrored[d] else (1.0, -1.0):
            inner = int(round((sign * (a - 0.5 * dx) - origin[d]) / dx))
            outer = inner + int(sign)
            if min(inner, outer) < g or max(inner, outer) >= layout.shape[d] - g:
                raise ValueError(f"the mass surface at {radius:g} is outside level 0's interior")
            grad = (np.take(psi, outer, axis=d) - np.take(psi, inner, axis=d)) / dx
            total += copies * grad[np.ix_(m[0], m[1])].sum() * dx * dx
    return -total / (2.0 * np.pi)


def solution_error(u, layout, kind, p, t):
    """L2 over level 0's interior of the ADM fields (alpha, beta^i, gamma_ij) minus the exact
    solution at time t (the plane-wave tests)."""
    g = layout.ghost
    adm, _ = bv.bssn_to_adm(u[0])
    exact, _ = exact_adm(kind, p, layout, 0, t)
    diff = (adm - exact)[:, g:-g, g:-g, g:-g]
    return float(np.sqrt(np.mean(np.sum(diff * diff, axis=0))))
