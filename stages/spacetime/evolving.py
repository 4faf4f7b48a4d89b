"""The metric of a BSSN state as the particles see it (the coupled scene's spacetime).

From the BSSN variables u (levels, NVAR, ...) and their right-hand side k (the same shape) of
the current substep: the ADM fields alpha, beta^i, gamma_ij = gt_ij / W^2 on every level and
their time derivatives

    d_t alpha = k_alpha,   d_t beta^i = k_beta^i,
    d_t gamma_ij = k_gt_ij / W^2 - 2 gt_ij k_W / W^3,

quintic-Hermite interpolated to the particles like a frozen metric (stages.spacetime.frozen,
METHOD.md 6), so that the energy equation gets its source Lambda (stages.evolve.gr_sources).
"""

import numpy as np

from stages.coupling import hermite
from stages.spacetime import bssn_vars as bv
from stages.spacetime.mesh import ADM_FIELDS, tensor_parity

PARITY = tensor_parity(ADM_FIELDS)


def adm_of(u):
    """(levels, 10, ...) ADM fields of a BSSN state."""
    return np.stack([bv.bssn_to_adm(level)[0] for level in u])


def adm_rate(u, k):
    """(levels, 10, ...) time derivatives of the ADM fields from the BSSN right-hand side."""
    out = np.empty((u.shape[0], len(ADM_FIELDS), *u.shape[2:]))
    w = u[:, bv.W]
    out[:, 0] = k[:, bv.ALPHA]
    out[:, 1:4] = k[:, bv.BETA:bv.BETA + 3]
    out[:, 4:10] = (k[:, bv.GT:bv.GT + 6] / (w * w)[:, None]
                    - 2.0 * u[:, bv.GT:bv.GT + 6] * (k[:, bv.W] / w**3)[:, None])
    return out


class EvolvingSpacetime:
    """at_particles(x) for the state (u, k) it was last given by `update`."""

    def __init__(self, layout, u):
        self.layout = layout
        self.update(u)

    def update(self, u, k=None):
        """Take the BSSN state u (and its right-hand side k, for the time derivatives)."""
        self.u = u
        self.adm = np.ascontiguousarray(adm_of(u))
        self.rate = None if k is None else np.ascontiguousarray(adm_rate(u, k))

    @property
    def data(self):
        """The ADM fields (levels, 10, ...), as a frozen spacetime holds them."""
        return self.adm

    def rate_at(self, x):
        """(n, 10) time derivatives of the metric at the particles (update with k first)."""
        return hermite.interpolate_fields(self.rate, self.layout, PARITY, x)[0]

    def at_particles(self, x):
        """(g (n,10), dg (n,3,10), dtg (n,10) or None, level (n,)); level -1: off the mesh."""
        g, dg, level = hermite.interpolate_fields(self.adm, self.layout, PARITY, x)
        return g, dg, None if self.rate is None else self.rate_at(x), level
