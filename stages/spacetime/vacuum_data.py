"""Vacuum initial data for BSSN tests: the "apples with apples" suite and a puncture.

Plane waves travel along x through a periodic box of length d = 2 outer (one wavelength fits
it), phase theta = 2 pi (x - t) / d, as in Alcubierre et al. 2004 (AwA):

  noise        Minkowski plus uniform random noise of the given amplitude on every evolved
               BSSN variable at every point (AwA robust stability; the amplitude there is
               1e-10 / rho^2 at resolution rho).
  linear_wave  gamma = diag(1, 1 + b, 1 - b), b = A sin(theta), alpha = 1, beta = 0,
               K_yy = -K_zz = -(1/2) d_t b = (pi A / d) cos(theta)   (AwA linearised wave).
  gauge_wave   ds^2 = -H dt^2 + H dx^2 + dy^2 + dz^2, H = 1 - A sin(theta): alpha = sqrt(H),
               gamma_xx = H, K_xx = -(pi A / d) cos(theta) / sqrt(H)   (AwA gauge wave; exact,
               for harmonic slicing and zero shift).
  teukolsky    Teukolsky's linearised l = 2, m = 0 quadrupole wave, the time-symmetric standing
               wave of amplitude A and width w about the origin (stages.spacetime.teukolsky):
               an exact solution of the linearised equations, the GW extraction's test.
  puncture     Brill-Lindquist data of one black hole of mass M at the origin: gamma_ij =
               psi^4 delta_ij, psi = 1 + M / (2 r), K_ij = 0, beta = 0, and the lapse
               "precollapsed" alpha = psi^-2 (or 1).
  kerr-schild  a Kerr hole of mass M and spin a/M about z at the origin in Kerr-Schild
               coordinates (stages.spacetime.kerr_schild): regular across the horizon r = r+,
               with its own lapse and shift; singular on the ring r = 0, which the mesh must
               keep away from its points (data for the horizon finder, not for evolution).

K_ij = -d_t gamma_ij / (2 alpha) for zero shift. Gt^i comes from finite differences of the
analytic conformal metric at the evolution's order (bssn_vars.adm_to_bssn) on every point.
"""

import math

import numpy as np

from stages.spacetime import bssn_vars as bv
from stages.spacetime import kerr_schild, teukolsky

KINDS = ("noise", "linear_wave", "gauge_wave", "teukolsky", "puncture", "kerr-schild")
PERIODIC = ("noise", "linear_wave", "gauge_wave")  # need a periodic box
EXACT = ("linear_wave", "gauge_wave", "teukolsky")  # have a (linearised) solution at every t


def wavelength(layout):
    return 2.0 * layout.outer


def exact_adm(kind, p, layout, level, t):
    """(adm (10, nx, ny, nz) in mesh.ADM_FIELDS order, K_ij (6, ...)) of the data at time t;
    for the waves the exact solution, for the others the initial state."""
    x, y, z = layout.coordinates(level)
    shape = layout.shape
    adm = np.zeros((10, *shape))
    kij = np.zeros((6, *shape))
    adm[0] = 1.0
    adm[4] = adm[7] = adm[9] = 1.0  # gamma_xx, gamma_yy, gamma_zz
    A = p["amplitude"]
    if kind in ("linear_wave", "gauge_wave"):
        d = wavelength(layout)
        theta = 2.0 * math.pi * (x - t) / d + 0.0 * y + 0.0 * z
        if kind == "linear_wave":
            b = A * np.sin(theta)
            adm[7], adm[9] = 1.0 + b, 1.0 - b
            kij[3] = math.pi * A / d * np.cos(theta)
            kij[5] = -kij[3]
        else:
            H = 1.0 - A * np.sin(theta)
            adm[0] = np.sqrt(H)
            adm[4] = H
            kij[0] = -math.pi * A / d * np.cos(theta) / np.sqrt(H)
    elif kind == "teukolsky":
        adm[4:10], kij = teukolsky.adm(t, *np.broadcast_arrays(x, y, z), A, p["width"])
    elif kind == "puncture":
        r = np.sqrt(x * x + y * y + z * z)
        psi4 = (1.0 + p["mass"] / (2.0 * r)) ** 4
        adm[4] = adm[7] = adm[9] = psi4
        if p["lapse"] == "precollapsed":
            adm[0] = 1.0 / np.sqrt(psi4)
    elif kind == "kerr-schild":
        x, y, z = np.broadcast_arrays(x, y, z)
        adm[4:10], kij, adm[0], adm[1:4] = kerr_schild.adm(x, y, z, p["mass"], p.get("spin", 0.0))
    elif kind != "noise":
        raise ValueError(f"unknown vacuum data {kind!r}")
    return adm, kij


def bssn_at(kind, p, layout, fd_order, t):
    """(levels, NVAR, nx, ny, nz) BSSN variables of exact_adm at time t on every level."""
    u = layout.empty(bv.NVAR)
    for level in range(layout.levels):
        adm, kij = exact_adm(kind, p, layout, level, t)
        bv.adm_to_bssn(adm, kij, layout.dx(level), fd_order, out=u[level])
    return u


def initial_bssn(kind, p, layout, fd_order):
    """(levels, NVAR, nx, ny, nz) BSSN data on every point of every level."""
    u = bssn_at(kind, p, layout, fd_order, 0.0)
    if kind == "noise":
        rng = np.random.default_rng(p["seed"])
        u += p["amplitude"] * rng.uniform(-1.0, 1.0, size=u.shape)
    return u
