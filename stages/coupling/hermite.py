"""Mesh -> particle: quintic Hermite interpolation of grid functions (METHOD.md 6).

1D basis of Timmes & Swesty (2000, ApJS 126, 501) on a cell [x0, x0 + D], z = (x - x0)/D:
    f(x) = f0 psi0(z) + f1 psi0(1-z) + D [f'0 psi1(z) - f'1 psi1(1-z)]
           + D^2 [f''0 psi2(z) + f''1 psi2(1-z)],
    psi0 = 1 - 10z^3 + 15z^4 - 6z^5,  psi1 = z - 6z^3 + 8z^4 - 3z^5,
    psi2 = (z^2 - 3z^3 + 3z^4 - z^5)/2.
In 3D the interpolant is the tensor product: at each of the cell's 8 corners the 27 mixed
derivatives d^a_x d^b_y d^c_z f (a, b, c in 0..2), 216 coefficients, with weights
psi_a(z_x) psi_b(z_y) psi_c(z_z). The node derivatives are 6th-order centred finite differences
(7-point stencils), applied successively along each axis for the mixed ones.

Both the basis and the FD operators are linear and act axis by axis, so the 216-coefficient form
collapses exactly into a tensor product of 1D weights over the 8 grid points i0-3 .. i0+4 of
each axis (i0 = the cell's lower node):
    w_k(z) = sum_{node n in {0,1}} sum_{a=0..2} [basis_{n,a}(z)] D^a FD^{(a)}_{n,k},
    f(x, y, z) = sum_{i,j,k} wx_i wy_j wz_k f[i0x-3+i, i0y-3+j, i0z-3+k].
The D^a cancels the 1/D^a of the FD operator, so the weights depend on z only. Contracting the
8x8x8 block z first costs about 1.25k multiply-adds per field for value and gradient, against
about 7k for forming the 216 coefficients by successive FD and summing basis products: the same
numbers to round-off, roughly 5x cheaper. Gradients are the analytic derivatives of the
interpolant (dw/dz / D), so they are consistent with the values and C^1 across cell faces
(the values are C^2 along each axis).

Accuracy: exact for polynomials of degree <= 5 in each variable (the 7-point FD is exact to
degree 6 for f' and 7 for f''); on smooth fields the value error is O(D^6) (quintic Hermite
remainder; the FD errors enter only at O(D^7)) and the gradient error O(D^5).

Mesh layout (stages/spacetime/mesh.py): all levels share one array shape, data[level, var, ix,
iy, iz] with ghosts, origin[level] = coordinate of index 0. A particle uses the finest level whose
whole 8-point stencil lies inside the stored array (ghosts count); on a mirrored axis a particle
at x_d < 0 is interpolated at -x_d and its results multiplied by the field's parities.
"""

import numba
import numpy as np
from numba import prange

from stages.particles.tree import as_positions

# Stencil reach around the cell's lower node i0: points i0 - BELOW .. i0 + ABOVE are read.
STENCIL_BELOW, STENCIL_ABOVE = 3, 4
STENCIL = STENCIL_BELOW + STENCIL_ABOVE + 1

# 6th-order centred FD coefficients at offsets -3..3, times h^order.
_FD1 = np.array([-1.0 / 60.0, 3.0 / 20.0, -3.0 / 4.0, 0.0, 3.0 / 4.0, -3.0 / 20.0, 1.0 / 60.0])
_FD2 = np.array([1.0 / 90.0, -3.0 / 20.0, 3.0 / 2.0, -49.0 / 18.0, 3.0 / 2.0, -3.0 / 20.0,
                 1.0 / 90.0])


def _node_matrix():
    """(6, 8): row r is what basis term r contributes to each of the 8 stencil points.

    Rows: f0, f1, D f'0, -D f'1, D^2 f''0, D^2 f''1 (the sign of the f'1 term is folded in),
    with node 0 at stencil index 3 and node 1 at index 4.
    """
    m = np.zeros((6, STENCIL))
    n0, n1 = STENCIL_BELOW, STENCIL_BELOW + 1
    m[0, n0] = 1.0
    m[1, n1] = 1.0
    m[2, n0 - 3:n0 + 4] = _FD1
    m[3, n1 - 3:n1 + 4] = -_FD1
    m[4, n0 - 3:n0 + 4] = _FD2
    m[5, n1 - 3:n1 + 4] = _FD2
    return m


_NODE = _node_matrix()


def stencil_margin():
    """(below, above): the kernel reads points i0 - below .. i0 + above around the lower node."""
    return STENCIL_BELOW, STENCIL_ABOVE


def covered_box(layout, level):
    """(lo (3,), hi (3,)): coordinates a level can interpolate, lo <= x < hi per axis (on a
    mirrored axis these bound |x|). Includes the ghosts' contribution to the stencils."""
    origin, dx = layout.origin(level), layout.dx(level)
    shape = np.array(layout.shape)
    return origin + STENCIL_BELOW * dx, origin + (shape - STENCIL_ABOVE) * dx


@numba.njit(cache=True)
def _weights(z, inv_d, node, w, dw):
    """1D weights w[0..7] at z in [0, 1] and their x-derivatives dw = (dw/dz)/D."""
    y = 1.0 - z
    z2, y2 = z * z, y * y
    z3, y3 = z2 * z, y2 * y
    # basis values and dz-derivatives; terms in (1-z) pick up -1 from the chain rule
    b0 = 1.0 - z3 * (10.0 - 15.0 * z + 6.0 * z2)
    b1 = 1.0 - y3 * (10.0 - 15.0 * y + 6.0 * y2)
    b2 = z - z3 * (6.0 - 8.0 * z + 3.0 * z2)
    b3 = y - y3 * (6.0 - 8.0 * y + 3.0 * y2)
    b4 = 0.5 * z2 * (1.0 - 3.0 * z + 3.0 * z2 - z3)
    b5 = 0.5 * y2 * (1.0 - 3.0 * y + 3.0 * y2 - y3)
    d0 = -30.0 * z2 * (1.0 - 2.0 * z + z2)
    d1 = 30.0 * y2 * (1.0 - 2.0 * y + y2)
    d2 = 1.0 - z2 * (18.0 - 32.0 * z + 15.0 * z2)
    d3 = -(1.0 - y2 * (18.0 - 32.0 * y + 15.0 * y2))
    d4 = 0.5 * z * (2.0 - 9.0 * z + 12.0 * z2 - 5.0 * z3)
    d5 = -0.5 * y * (2.0 - 9.0 * y + 12.0 * y2 - 5.0 * y3)
    for k in range(8):
        w[k] = (b0 * node[0, k] + b1 * node[1, k] + b2 * node[2, k] + b3 * node[3, k]
                + b4 * node[4, k] + b5 * node[5, k])
        dw[k] = (d0 * node[0, k] + d1 * node[1, k] + d2 * node[2, k] + d3 * node[3, k]
                 + d4 * node[4, k] + d5 * node[5, k]) * inv_d


# reassoc lets LLVM vectorise the 8-term dot products (measured ~1.8x); NaN/inf semantics kept
@numba.njit(parallel=True, cache=True, fastmath={"reassoc", "contract"})
def interpolate(data, origin, dx, mirrored, parity, pos, values, grads, level):
    """Quintic Hermite values and gradients of every field at every particle, in place.

    data (L, nvar, nx, ny, nz), origin (L, 3), dx (L,), mirrored (3,) bool, parity (nvar, 3)
    int64, pos (N, 3). Fills values (N, nvar), grads (N, 3, nvar) with grads[a, i, v] =
    d_i field_v at particle a, and level (N,) = the level used, -1 (values and grads 0) where
    no level's stencil holds the particle. grads with no rows: values alone (half the work).
    """
    nlev, nvar = data.shape[0], data.shape[1]
    with_grads = grads.shape[0] > 0
    shape = data.shape[2:]
    node = _NODE
    n = pos.shape[0]
    # blocks of particles share scratch arrays: no allocation per particle
    block = 256
    for b in prange((n + block - 1) // block):
        wts = np.empty((3, STENCIL))
        dwts = np.empty((3, STENCIL))
        xs = np.empty(3)
        i0 = np.empty(3, dtype=np.int64)
        flip = np.empty(3, dtype=np.bool_)
        for a in range(b * block, min(n, (b + 1) * block)):
            for d in range(3):
                flip[d] = mirrored[d] and pos[a, d] < 0.0
                xs[d] = -pos[a, d] if flip[d] else pos[a, d]
            lev = -1
            for l in range(nlev - 1, -1, -1):
                inside = True
                for d in range(3):
                    s = (xs[d] - origin[l, d]) / dx[l]
                    # floor(s) in [BELOW, n_d - 1 - ABOVE]; written so that NaN fails
                    if not (s >= STENCIL_BELOW and s < shape[d] - STENCIL_ABOVE):
                        inside = False
                        break
                if inside:
                    lev = l
                    break
            level[a] = lev
            if lev < 0:
                for v in range(nvar):
                    values[a, v] = 0.0
                    if with_grads:
                        for d in range(3):
                            grads[a, d, v] = 0.0
                continue
            inv_d = 1.0 / dx[lev]
            for d in range(3):
                s = (xs[d] - origin[lev, d]) * inv_d
                c = np.floor(s)
                i0[d] = np.int64(c) - STENCIL_BELOW
                _weights(s - c, inv_d, node, wts[d], dwts[d])
            ix, iy, iz = i0[0], i0[1], i0[2]
            for v in range(nvar):
                f = data[lev, v]
                # mirror image: each flipped axis multiplies by the parity, and its own
                # derivative changes sign once more
                sgn = 1.0
                for d in range(3):
                    if flip[d]:
                        sgn *= parity[v, d]
                if not with_grads:
                    val = 0.0
                    for i in range(STENCIL):
                        u = 0.0
                        for j in range(STENCIL):
                            t = 0.0
                            for k in range(STENCIL):
                                t += wts[2, k] * f[ix + i, iy + j, iz + k]
                            u += wts[1, j] * t
                        val += wts[0, i] * u
                    values[a, v] = sgn * val
                    continue
                val = gx = gy = gz = 0.0
                for i in range(STENCIL):
                    u = uy = uz = 0.0
                    for j in range(STENCIL):
                        t = tz = 0.0
                        for k in range(STENCIL):
                            fk = f[ix + i, iy + j, iz + k]
                            t += wts[2, k] * fk
                            tz += dwts[2, k] * fk
                        u += wts[1, j] * t
                        uy += dwts[1, j] * t
                        uz += wts[1, j] * tz
                    val += wts[0, i] * u
                    gx += dwts[0, i] * u
                    gy += wts[0, i] * uy
                    gz += wts[0, i] * uz
                values[a, v] = sgn * val
                grads[a, 0, v] = -sgn * gx if flip[0] else sgn * gx
                grads[a, 1, v] = -sgn * gy if flip[1] else sgn * gy
                grads[a, 2, v] = -sgn * gz if flip[2] else sgn * gz


def interpolate_fields(data, layout, parity, pos, gradients=True):
    """Allocate the outputs and run `interpolate` on a mesh.MeshLayout's grid functions.

    data (levels, nvar, *layout.shape); parity (nvar, 3), e.g. mesh.tensor_parity(fields);
    pos (N, 3). Returns values (N, nvar), grads (N, 3, nvar) (None unless `gradients`), level
    (N,) int64 (-1: outside every level, values and grads 0).
    """
    data = np.ascontiguousarray(data, dtype=np.float64)
    pos = as_positions(pos)
    parity = np.ascontiguousarray(parity, dtype=np.int64)
    if data.ndim != 5 or data.shape[0] != layout.levels or data.shape[2:] != layout.shape:
        raise ValueError(f"data must have shape ({layout.levels}, nvar, {layout.shape}), "
                         f"got {data.shape}")
    nvar = data.shape[1]
    if parity.shape != (nvar, 3):
        raise ValueError(f"parity must have shape ({nvar}, 3), got {parity.shape}")
    origin, dx, mirrored = layout.meta()
    n = pos.shape[0]
    values = np.empty((n, nvar))
    grads = np.empty((n if gradients else 0, 3, nvar))
    level = np.empty(n, dtype=np.int64)
    interpolate(data, origin, dx, mirrored, parity, pos, values, grads, level)
    return values, grads if gradients else None, level
