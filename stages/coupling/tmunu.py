"""The perfect fluid's stress-energy: per particle, mapped to the mesh, and as BSSN sources.

Per particle (METHOD.md 7): with U^mu = Theta (1, v^i), v^i the coordinate velocity and
Theta = U^0 (stages.physics.metric.theta_of_velocity),

    U_0 = Theta (-alpha^2 + beta_i (beta^i + v^i)),   U_i = Theta gamma_ij (v^j + beta^j),
    T_munu = n E U_mu U_nu + P g_munu,   E = 1 + u + P / n  (specific enthalpy),

stored as the 10 components TMUNU_FIELDS (T_tt, T_tx, T_ty, T_tz, T_xx, ..., T_zz).
On the mesh (METHOD.md 7.2): every level's interior points get T_munu by the LRE with MOOD
order selection (stages.coupling.lre_mood), its ghosts are filled as the metric's; on a
mirrored axis the particles near the plane are added as mirror images with each component's
parity (one sign per spatial index on the axis).
A full particle set (an evolved star, not one octant of it) on a mirrored mesh is first folded
into the kept part (`folded`): the metric can only hold the symmetric part of the matter, and
without the fold the kept octant's own particles (whose mass-energy wanders by +-1.5 % between
octants in the tov-dynamic run, as particles cross the planes) would source it, with matter
appearing and vanishing at the planes and no current to account for it: the Hamiltonian
constraint then grew from the star's centre (measured: 2.4e-2 there after 100 M).
BSSN sources (METHOD.md 5.2), with n_mu = (-alpha, 0, 0, 0):

    rho = alpha^-2 (T_00 - 2 beta^i T_0i + beta^i beta^j T_ij),
    S_i = alpha^-1 (-T_0i + beta^j T_ij),          S_ij = T_ij,

in the order of stages.spacetime.bssn_vars.SOURCE_FIELDS.
"""

import functools

import numba
import numpy as np
from numba import prange

from stages.coupling import lre_mood
from stages.physics import metric as mt
from stages.spacetime import bssn_vars as bv
from stages.spacetime.mesh import tensor_parity
from stages.spacetime.refinement import fill_fine_ghosts, fill_mirror_ghosts, restrict

TMUNU_FIELDS = ("T_tt", "T_tx", "T_ty", "T_tz", "T_xx", "T_xy", "T_xz", "T_yy", "T_yz", "T_zz")
PARITY = tensor_parity(TMUNU_FIELDS)  # 't' is no axis letter: only spatial indices flip
assert bv.NSOURCE == len(TMUNU_FIELDS)  # mesh_sources turns a T_munu grid into the sources
# spatial index pairs of the six T_ij, as in bssn_vars.PAIRS
_I = np.array([0, 0, 0, 1, 1, 2], dtype=np.int64)
_J = np.array([0, 1, 2, 1, 2, 2], dtype=np.int64)


@numba.njit(cache=True, parallel=True)
def _particle_tmunu(g, v, n, u, p, out):
    for a in prange(len(n)):
        ga = g[a]
        theta = mt.theta_of_velocity(ga, v[a])
        w = np.empty(3)  # v^i + beta^i
        for i in range(3):
            w[i] = v[a, i] + ga[1 + i]
        low = np.empty(4)  # U_mu
        bl = np.empty(3)  # beta_i
        mt.lower(ga, ga[1:4], bl)
        low[0] = theta * (-ga[0] * ga[0] + bl[0] * w[0] + bl[1] * w[1] + bl[2] * w[2])
        wl = np.empty(3)
        mt.lower(ga, w, wl)
        for i in range(3):
            low[1 + i] = theta * wl[i]
        enth = n[a] * (1.0 + u[a]) + p[a]  # n E
        g00 = -ga[0] * ga[0] + bl[0] * ga[1] + bl[1] * ga[2] + bl[2] * ga[3]
        out[a, 0] = enth * low[0] * low[0] + p[a] * g00
        for i in range(3):
            out[a, 1 + i] = enth * low[0] * low[1 + i] + p[a] * bl[i]
        for q in range(6):
            i, j = _I[q], _J[q]
            out[a, 4 + q] = enth * low[1 + i] * low[1 + j] + p[a] * ga[4 + q]


def particle_tmunu(g, v, n, u, p):
    """(npart, 10) covariant T_munu of each particle from its metric row g (npart, 10),
    coordinate velocity v (npart, 3), rest-frame density n, specific internal energy u and
    pressure p."""
    g, v = (np.ascontiguousarray(a, dtype=np.float64) for a in (g, v))
    n, u, p = (np.ascontiguousarray(a, dtype=np.float64) for a in (n, u, p))
    out = np.empty((len(n), 10))
    _particle_tmunu(g, v, n, u, p, out)
    return out


def with_mirror_images(layout, pos, values, volume, h, reach=4.0):
    """Particles plus their images across each mirror plane of the layout, for those within
    reach * h of it (the LRE support is at most 2 mean h, twice the kernel radius of 2 h)."""
    for d, mirrored in enumerate(layout.mirrored):
        if not mirrored:
            continue
        near = np.abs(pos[:, d]) < reach * h
        img = pos[near].copy()
        img[:, d] *= -1.0
        pos = np.concatenate([pos, img])
        values = np.concatenate([values, values[near] * PARITY[:, d]])
        volume = np.concatenate([volume, volume[near]])
        h = np.concatenate([h, h[near]])
    return pos, values, volume, h


def folded(layout, pos, values, volume, h):
    """A full particle set as a mirrored mesh sees it: on each mirrored axis every particle at
    x_d < 0 moves to -x_d with each component times its parity, and since the two halves now
    overlay each other, every particle's volume halves (the fill volume fraction stays ~1).
    The LRE of the folded set is the symmetric average of the particles' fields. The smoothing
    lengths stay: shrunk by 2^(1/3) per axis to keep the neighbour number, the overlaid copies
    are too irregular for the fill (tov-dynamic star: mapped mass-energy 4.7 % low, against
    0.85 % with h kept). The fit's ball shrinks instead (`fold_radius_factor`)."""
    pos, values = pos.copy(), values.copy()
    volume = volume.copy()
    for d, mirrored in enumerate(layout.mirrored):
        if not mirrored:
            continue
        neg = pos[:, d] < 0.0
        pos[neg, d] *= -1.0
        values[neg] *= PARITY[:, d]
        volume *= 0.5
    return pos, values, volume, h


def fold_radius_factor(layout):
    """The LRE fit radius of a folded set relative to 2 hbar_g: 2^(-k/3) for k mirrored axes,
    so that the fit's ball holds as many particles as the unfolded set's (each fold doubles
    the density). Measured on the 2000-particle collapse star folded into the octant (8x, a
    ball of ~1000 particles at factor 1): the mapping took 3.9x less time at 0.5. On a smooth
    field given at the particles (a Gaussian of width 1.5 times 1 + 0.3 sin x) the smaller
    ball smooths less: median error 9e-6 against 7e-5 (r < R/2). With 1e-3 noise on every
    particle's value it averages less: median 4.0e-4 against 1.6e-4 in the core (r < 1.5),
    but p90 1.3e-3 against 3.9e-3 farther out (1.5 < r < 3), where the large ball's bias
    shows."""
    return 0.5 ** (sum(layout.mirrored) / 3.0)


def vacuum_counts(layout, p_max=4):
    """The counters map_to_mesh reports for a mesh without matter (a collapse's tail): every
    point covered by a finer level restricted, every other one vacuum."""
    totals = lre_mood.counters(np.empty(0, np.int64), np.empty(0, np.int64), p_max)
    covered = covered_points(layout)
    totals["restricted"] = int(np.count_nonzero(covered))
    totals["points"] = int(covered.size)
    totals["vacuum"] = totals["points"] - totals["restricted"]
    return totals


def map_to_mesh(layout, pos, tmunu, volume, h, p_max=4, full_set=False, sph_kernel=None,
                out=None):
    """(levels, 10, nx, ny, nz) T_munu on every level and the summed MOOD counters.

    The LRE-MOOD fit runs at the interior points only, and only where no finer level's
    interior covers them: the BSSN right-hand side and the constraints use the sources there;
    covered points take the average of their 2^3 children (restriction, counted as
    "restricted"), and a level's ghosts are filled as the metric's are
    (the coarser level's values prolonged, then mirror images with each component's parity;
    level 0's outer ghosts, in vacuum by the mesh's fit check, stay 0). On the tov-dynamic mesh
    the ghosts were 60 % of the points with matter. full_set: the particles fill the whole
    space, not only the mesh's kept part, and are folded into it first (`folded`). The
    particles near a mirror plane get their images, which the points next to the plane reach.
    sph_kernel: the particles' kernel, to let the matter end at their surface (lre_mood,
    "Surface"). out: a (levels, 10, nx, ny, nz) array to fill and return (every point is
    written), instead of a new one."""
    pos, vals, vol, hh = (np.asarray(a, dtype=np.float64) for a in (pos, tmunu, volume, h))
    factor = 1.0
    if full_set:
        pos, vals, vol, hh = folded(layout, pos, vals, vol, hh)
        factor = fold_radius_factor(layout)
    pos, vals, vol, hh = with_mirror_images(layout, pos, vals, vol, hh)
    # every level's interior points in one LRE-MOOD call: one tree and one pass for the mesh;
    # fitted are the points that some particle reaches (the others are vacuum, exactly 0) and
    # that no finer level covers (those take the average of their 2^3 children below, as the
    # metric does after a step: the sources where the mesh evolves them, and where a finer
    # level holds the matter they agree with it)
    points = interior_points(layout)
    origin, dx, _ = layout.meta()
    g = layout.ghost
    reached = np.zeros((layout.levels, *(n - 2 * g for n in layout.shape)), dtype=np.bool_)
    _mark_reached(pos, hh, origin + g * dx[:, None], dx, reached)
    covered = covered_points(layout)
    fit = (reached & ~covered).reshape(-1)
    fitted = np.flatnonzero(fit)
    est, _, totals = lre_mood.map_to_level(pos, vals, vol, hh, points[fitted], p_max=p_max,
                                           positive=(0,), fill_kernel=sph_kernel,
                                           radius_factor=factor)
    totals["restricted"] = int(np.count_nonzero(covered))
    skipped = len(points) - totals["restricted"] - fitted.size
    totals["points"] += skipped + totals["restricted"]
    totals["vacuum"] += skipped
    shape = (layout.levels, 10, *layout.shape)
    if out is None:
        out = np.zeros(shape)
    elif out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape {shape}")
    else:
        out.fill(0.0)
    _scatter(out, fitted, est, reached.shape[1:], g)
    for level in range(layout.levels - 1, 0, -1):  # the average: positive, and no ghosts yet
        restrict(out, layout, level, order=2)
    for level in range(layout.levels):
        if level > 0:
            fill_fine_ghosts(out, layout, level)
        fill_mirror_ghosts(out[level], layout, PARITY)
    return out, totals


@functools.lru_cache(maxsize=8)
def interior_points(layout):
    """(levels * interior points, 3) coordinates of every level's interior points, level by
    level in C order (read-only; made once per layout)."""
    inner = tuple(layout.interior(d) for d in range(3))
    points = np.concatenate([np.stack(np.broadcast_arrays(*layout.coordinates(level)),
                                      axis=-1)[inner].reshape(-1, 3)
                             for level in range(layout.levels)])
    points.flags.writeable = False
    return points


@functools.lru_cache(maxsize=8)
def covered_points(layout):
    """(levels, interior points per axis) True at the interior points of a level that lie in
    the next finer level's interior: the points that restriction overwrites (read-only)."""
    g = layout.ghost
    out = np.zeros((layout.levels, *(n - 2 * g for n in layout.shape)), dtype=np.bool_)
    for level in range(layout.levels - 1):
        r = layout.half_width(level + 1)
        x, y, z = (np.abs(c[tuple(layout.interior(d) if e == d else slice(None)
                                  for e in range(3))]) < r
                   for d, c in enumerate(layout.coordinates(level)))
        out[level] = x & y & z
    out.flags.writeable = False
    return out


@numba.njit(cache=True, parallel=True)
def _mark_reached(pos, h, first, dx, out):
    """out[level, i, j, k] = True at the interior points within the index box of some
    particle's kernel support |r - r_b| < 2 h_b (a superset of the points it reaches, which
    lre_mood's support rule fits); first (levels, 3): the first interior point of each level."""
    for level in prange(out.shape[0]):
        for b in range(len(h)):
            i0, i1 = _index_range(pos[b, 0], h[b], first[level, 0], dx[level], out.shape[1])
            j0, j1 = _index_range(pos[b, 1], h[b], first[level, 1], dx[level], out.shape[2])
            k0, k1 = _index_range(pos[b, 2], h[b], first[level, 2], dx[level], out.shape[3])
            for i in range(i0, i1):
                for j in range(j0, j1):
                    for k in range(k0, k1):
                        out[level, i, j, k] = True


@numba.njit(cache=True, inline="always")
def _index_range(x, h, first, dx, n):
    """[lo, hi) of the indices 0 .. n - 1 of points first + i dx within the box x +- 2 h
    (widened to whole points; empty when the box misses them)."""
    lo = max(int(np.floor((x - 2.0 * h - first) / dx)), 0)
    hi = min(int(np.ceil((x + 2.0 * h - first) / dx)), n - 1) + 1
    return lo, max(hi, lo)


@numba.njit(cache=True, parallel=True)
def _scatter(out, fitted, est, n_inner, g):
    """out[level, :, g + i, g + j, g + k] = est[q] for the interior point fitted[q], numbered
    level by level in C order over the n_inner interior points per axis (interior_points)."""
    ni, nj, nk = n_inner
    per_level = ni * nj * nk
    for q in prange(fitted.size):
        p = fitted[q]
        level = p // per_level
        rem = p - level * per_level
        i = rem // (nj * nk)
        j = (rem - i * nj * nk) // nk
        k = rem - i * nj * nk - j * nk
        for c in range(est.shape[1]):
            out[level, c, g + i, g + j, g + k] = est[q, c]


@numba.njit(cache=True, parallel=True)
def _sources(T, adm, out):
    nx, ny, nz = T.shape[1], T.shape[2], T.shape[3]
    for i in prange(nx):
        tij = np.empty((3, 3))  # scratch per x-plane, not per point
        bt = np.empty(3)  # beta^j T_ij
        for j in range(ny):
            for k in range(nz):
                alpha = adm[0, i, j, k]
                b0, b1, b2 = adm[1, i, j, k], adm[2, i, j, k], adm[3, i, j, k]
                for q in range(6):
                    tij[_I[q], _J[q]] = tij[_J[q], _I[q]] = T[4 + q, i, j, k]
                beta = (b0, b1, b2)
                for a in range(3):
                    bt[a] = beta[0] * tij[a, 0] + beta[1] * tij[a, 1] + beta[2] * tij[a, 2]
                btb = beta[0] * bt[0] + beta[1] * bt[1] + beta[2] * bt[2]
                bt0 = beta[0] * T[1, i, j, k] + beta[1] * T[2, i, j, k] + beta[2] * T[3, i, j, k]
                out[bv.RHO, i, j, k] = (T[0, i, j, k] - 2.0 * bt0 + btb) / (alpha * alpha)
                for a in range(3):
                    out[bv.S_VEC + a, i, j, k] = (-T[1 + a, i, j, k] + bt[a]) / alpha
                for q in range(6):
                    out[bv.S_TEN + q, i, j, k] = T[4 + q, i, j, k]


def bssn_sources(T, adm, out=None):
    """(NSOURCE, ...) rho, S_i, S_ij from T_munu (10, ...) and the ADM fields (10, ...) of a
    level (mesh.ADM_FIELDS order). out: the array to write, which may be T itself (each
    point's components are read before they are overwritten)."""
    T, adm = (np.ascontiguousarray(a, dtype=np.float64) for a in (T, adm))
    if out is None:
        out = np.empty((bv.NSOURCE, *T.shape[1:]))
    _sources(T, adm, out)
    return out


def mesh_sources(T, adm, first=0):
    """bssn_sources on levels first, first + 1, ... of T (levels, 10, ...), in place: T
    becomes the sources there."""
    for level in range(first, T.shape[0]):
        bssn_sources(T[level], adm[level], out=T[level])
    return T
