"""The static TOV spacetime on a mesh, in isotropic coordinates (METHOD.md 9.1).

ds^2 = -alpha(rbar)^2 dt^2 + psi(rbar)^4 (dx^2 + dy^2 + dz^2), beta = 0, K_ij = 0; inside the
star alpha and psi come from the TOV solution, outside from Schwarzschild in isotropic
coordinates, alpha = (1 - M/2rbar)/(1 + M/2rbar), psi = 1 + M/2rbar
(TOVStar.at_isotropic_radius). Every level is filled everywhere, ghosts included, so no
boundary treatment is needed for a frozen metric.
"""

import numpy as np

from stages.spacetime import bssn_vars as bv
from stages.spacetime.mesh import ADM_FIELDS


def tov_adm_fields(star, layout):
    """(levels, 10, nx, ny, nz) ADM fields of the star on every level of the layout."""
    data = layout.empty(len(ADM_FIELDS))
    for level in range(layout.levels):
        x, y, z = layout.coordinates(level)
        rbar = np.sqrt(x * x + y * y + z * z)
        shape = rbar.shape
        alpha = star.at_isotropic_radius(rbar.ravel(), "alpha").reshape(shape)
        psi4 = star.at_isotropic_radius(rbar.ravel(), "psi").reshape(shape) ** 4
        data[level, 0] = alpha
        for name in ("gamma_xx", "gamma_yy", "gamma_zz"):
            data[level, ADM_FIELDS.index(name)] = psi4
    return data


def star_identity(record):
    """Attributes that tie a grid file to the star whose metric it holds (a star record's
    TOV scalars and EOS)."""
    return {f"star_{k}": float(v) for k, v in record["tov"].items()} | {
        "star_eos_kind": record["eos"]["kind"], "star_eos_parameters": record["eos"]["parameters"]}


def tov_bssn(star, layout, fd_order=4):
    """(levels, NVAR, nx, ny, nz) BSSN variables of the static star (K_ij = 0, beta = 0; the
    conformal metric is flat, so Gt^i = 0 up to round-off): the initial data of a coupled run."""
    adm = tov_adm_fields(star, layout)
    u = layout.empty(bv.NVAR)
    kij = np.zeros((6, *layout.shape))
    for level in range(layout.levels):
        bv.adm_to_bssn(adm[level], kij, layout.dx(level), fd_order, out=u[level])
    return u


def tov_tmunu(star, layout):
    """(levels, 10, nx, ny, nz) T_munu of the static star on the mesh, from its profile:
    T_00 = alpha^2 e, T_0i = 0, T_ij = P gamma_ij, e = rho (1 + eps) (stages.coupling.tmunu
    order), so that the BSSN sources are rho_ADM = e, S_i = 0, S_ij = P gamma_ij."""
    adm = tov_adm_fields(star, layout)
    T = layout.empty(10)
    for level in range(layout.levels):
        x, y, z = layout.coordinates(level)
        rbar = np.sqrt(x * x + y * y + z * z).ravel()
        e = (star.at_isotropic_radius(rbar, "rho")
             * (1.0 + star.at_isotropic_radius(rbar, "eps"))).reshape(layout.shape)
        p = star.at_isotropic_radius(rbar, "pressure").reshape(layout.shape)
        T[level, 0] = adm[level, 0] ** 2 * e
        T[level, 4:] = p * adm[level, 4:]
    return T
