"""The metric of a BSSN state as the particles see it (the coupled scene's spacetime).

From the BSSN variables u (levels, NVAR, ...) and their right-hand side k (the same shape) of
the current substep: the ADM fields alpha, beta^i, gamma_ij = gt_ij / W^2 on every level and
their time derivatives

    d_t alpha = k_alpha,   d_t beta^i = k_beta^i,
    d_t gamma_ij = k_gt_ij / W^2 - 2 gt_ij k_W / W^3,

quintic-Hermite interpolated to the particles like a frozen metric (stages.spacetime.frozen,
METHOD.md 6), so that the energy equation gets its source Lambda (stages.evolve.gr_sources).
"""

import numba
import numpy as np
from numba import prange

from stages.coupling import hermite
from stages.spacetime import bssn_vars as bv
from stages.spacetime.mesh import ADM_FIELDS, tensor_parity

PARITY = tensor_parity(ADM_FIELDS)


@numba.njit(cache=True, parallel=True)
def _adm_fields(u, k, out, rate):
    """out = (alpha, beta^i, gamma_ij = gt_ij / W^2) of u (levels, NVAR, ...); and, unless k has
    no levels, rate = their time derivatives from the right-hand side k (module doc)."""
    nl, nx = u.shape[0], u.shape[2]
    with_rate = k.shape[0] > 0
    for task in prange(nl * nx):
        lv = task // nx
        i = task - lv * nx
        for j in range(u.shape[3]):
            for m in range(u.shape[4]):
                w = u[lv, bv.W, i, j, m]
                iw2 = 1.0 / (w * w)
                out[lv, 0, i, j, m] = u[lv, bv.ALPHA, i, j, m]
                for a in range(3):
                    out[lv, 1 + a, i, j, m] = u[lv, bv.BETA + a, i, j, m]
                for p in range(6):
                    out[lv, 4 + p, i, j, m] = u[lv, bv.GT + p, i, j, m] * iw2
                if with_rate:
                    kw = k[lv, bv.W, i, j, m] / (w * w * w)
                    rate[lv, 0, i, j, m] = k[lv, bv.ALPHA, i, j, m]
                    for a in range(3):
                        rate[lv, 1 + a, i, j, m] = k[lv, bv.BETA + a, i, j, m]
                    for p in range(6):
                        rate[lv, 4 + p, i, j, m] = (k[lv, bv.GT + p, i, j, m] * iw2
                                                    - 2.0 * u[lv, bv.GT + p, i, j, m] * kw)


_NO_RATE = np.zeros((0, 1, 1, 1, 1))


def adm_of(u):
    """(levels, 10, ...) ADM fields of a BSSN state."""
    out = np.empty((u.shape[0], len(ADM_FIELDS), *u.shape[2:]))
    _adm_fields(np.ascontiguousarray(u), _NO_RATE, out, _NO_RATE)
    return out


def adm_rate(u, k):
    """(levels, 10, ...) time derivatives of the ADM fields from the BSSN right-hand side."""
    adm, out = (np.empty((u.shape[0], len(ADM_FIELDS), *u.shape[2:])) for _ in range(2))
    _adm_fields(np.ascontiguousarray(u), np.ascontiguousarray(k), adm, out)
    return out


class EvolvingSpacetime:
    """at_particles(x) for the state (u, k) it was last given by `update`."""

    def __init__(self, layout, u):
        self.layout = layout
        self.adm = self._rate = None  # buffers, made by the first update
        self.update(u)

    def update(self, u, k=None, first=0):
        """Take the BSSN state u (and its right-hand side k, for the time derivatives); the
        fields of levels first, first + 1, ... are made anew (the particles and the sources
        need no others while the levels below step on their own, subcycled)."""
        self.u = u
        shape = (u.shape[0], len(ADM_FIELDS), *u.shape[2:])
        if self.adm is None or self.adm.shape != shape:
            self.adm, self._rate = np.zeros(shape), np.zeros(shape)
        # buffers reused from update to update: nothing keeps the fields of an older state
        uc = np.ascontiguousarray(u)[first:]
        if k is None:
            _adm_fields(uc, _NO_RATE, self.adm[first:], _NO_RATE)
            self.rate = None
        else:
            _adm_fields(uc, np.ascontiguousarray(k)[first:], self.adm[first:], self._rate[first:])
            self.rate = self._rate

    @property
    def data(self):
        """The ADM fields (levels, 10, ...), as a frozen spacetime holds them."""
        return self.adm

    def rate_at(self, x):
        """(n, 10) time derivatives of the metric at the particles (update with k first);
        values only: the particles need no gradient of the rate."""
        return hermite.interpolate_fields(self.rate, self.layout, PARITY, x, gradients=False)[0]

    def at_particles(self, x):
        """(g (n,10), dg (n,3,10), dtg (n,10) or None, level (n,)); level -1: off the mesh."""
        g, dg, level = hermite.interpolate_fields(self.adm, self.layout, PARITY, x)
        return g, dg, None if self.rate is None else self.rate_at(x), level
