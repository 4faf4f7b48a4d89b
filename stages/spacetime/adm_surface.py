"""ADM mass and angular momentum as surface integrals on coordinate spheres (issue 19):

    M_adm = (1/16 pi) oint (d_j gamma_ij - d_i gamma_jj) n^i r^2 dOmega,
    M_psi = -(1/2 pi) oint d_i psi n^i r^2 dOmega,    psi = (det gamma)^(1/12),
    J_z   = (1/8 pi)  oint phi^i (K^j_i - K delta^j_i) sqrt(gamma) n_j r^2 dOmega,  phi = (-y, x, 0),

with n = x/r on a coordinate sphere about the origin (Arnowitt, Deser & Misner 1962, in
Cartesian form; J_z with the covariant surface element, so that outside the matter it does
not depend on the sphere where phi is a Killing vector of gamma_ij, or on a maximal slice a
conformal Killing vector). M_adm
and J_z are the ADM mass and angular momentum at infinity in any asymptotically Cartesian
coordinates and err by O(M/r) on a finite sphere: about a mass M
in isotropic coordinates M_adm = M (1 + M/2r)^3 (1.1 % high at r = 400 for M = 3). M_psi, the
conformal factor's flux (the estimator of bssn_diagnostics.adm_mass on a cube), is exactly M
there at every radius, and the ADM mass wherever the metric is conformally flat to O(1/r^2),
as the LORENE data are; it is wrong where it is not (0.3 M for a Kerr-Schild hole). A run
records all three at two radii. gamma_ij, its derivatives and K_ij come from the BSSN state by
the Hermite interpolation of the horizon finder (horizon.Slice), each node from the finest
level that holds it; the sphere's nodes are Gauss-Legendre in cos theta times uniform in phi.
"""

import numpy as np

from stages.errors import UserInputError
from stages.spacetime.horizon import Slice, SurfaceGrid

N_THETA = 24


class ADMSurfaces:
    """M_adm, M_psi and J_z on spheres of the given radii, for every diagnostics row."""

    def __init__(self, radii, layout, n_theta=N_THETA):
        self.radii = sorted(float(r) for r in radii)
        if self.radii and self.radii[-1] >= layout.half_width(0) - 4.0 * layout.dx(0):
            raise UserInputError(f"output.adm_radii must lie inside level 0 with 4 points to "
                                 f"spare: at most {layout.half_width(0) - 4 * layout.dx(0):.6g}")
        grid = SurfaceGrid.make(2, n_theta, 2 * n_theta)
        st, ct = np.sin(grid.theta), np.cos(grid.theta)
        self.n = np.stack([st * np.cos(grid.phi), st * np.sin(grid.phi), ct], axis=1)
        self.weight = grid.weight

    def integrals(self, u, layout, radius):
        """(M_adm, M_psi, J_z) on the sphere of `radius` of the BSSN state u (levels, NVAR,
        ...)."""
        x = radius * self.n
        g, dg, k, level = Slice.from_bssn(layout, u).at(x)
        if np.any(level < 0):
            raise ValueError(f"the ADM sphere of radius {radius:g} leaves the mesh")
        area = radius**2 * self.weight
        # dg[p, k, i, j] = d_k gamma_ij
        adm = np.einsum("pjij->pi", dg) - np.einsum("pijj->pi", dg)
        m_adm = float(area @ np.einsum("pi,pi->p", adm, self.n)) / (16.0 * np.pi)
        ginv = np.linalg.inv(g)
        psi = np.linalg.det(g) ** (1.0 / 12.0)
        dpsi = psi[:, None] / 12.0 * np.einsum("pij,pkij->pk", ginv, dg)
        m_psi = -float(area @ np.einsum("pk,pk->p", dpsi, self.n)) / (2.0 * np.pi)
        kk = k - np.einsum("pij,pij->p", ginv, k)[:, None, None] * g  # K_ij - K gamma_ij
        rot = np.stack([-x[:, 1], x[:, 0], np.zeros(len(x))], axis=1)
        flux = np.sqrt(np.linalg.det(g)) * np.einsum("pi,pik,pkj,pj->p", rot, kk, ginv, self.n)
        spin = float(area @ flux) / (8.0 * np.pi)
        return m_adm, m_psi, spin

    def row(self, u, layout):
        """M_adm_r<R>, M_psi_r<R>, J_adm_r<R> for every radius R."""
        out = {}
        for r in self.radii:
            m, mp, j = self.integrals(u, layout, r)
            out |= {f"M_adm_r{r:g}": m, f"M_psi_r{r:g}": mp, f"J_adm_r{r:g}": j}
        return out
