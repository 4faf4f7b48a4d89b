"""Binary neutron-star initial data on the nested mesh, and its checks (METHOD.md 9.3).

The spectral solution (LORENE, stages.initial_data.lorene) is evaluated at every point of every
level, ghosts included, as SPHINCS_ID does: the ADM fields (alpha, beta^i, gamma_ij), K_ij and
the fluid (baryon rest-mass density rho, specific internal energy eps, Eulerian velocity U^i).
BNS_FIELDS is the order of the grid file.

Matter as 3+1 sources (perfect fluid; W = (1 - gamma_ij U^i U^j)^-1/2, h = 1 + eps + P/rho,
P = P(rho, eps) of the solution's EOS, K rho^Gamma for LORENE's polytropes):

    E = rho h W^2 - P,   S_i = rho h W^2 U_i,   S_ij = rho h W^2 U_i U_j + P gamma_ij.

Checks on the composite grid (bssn_diagnostics.composite_weights):
* Hamiltonian and momentum constraints of the BSSN variables built from the imported fields,
  with the LORENE matter as sources, and for comparison without them (the matter terms must
  cancel the geometry's: with the wrong units or signs the norms are of the vacuum's size);
* baryon mass per star, M_b = int rho W sqrt(gamma) d^3x over x < 0 (star 1) and x > 0 (star 2);
* ADM mass, from the conformal factor's flux through a cube (bssn_diagnostics.adm_mass) and
  as the volume integral of the conformally flat Hamiltonian constraint,
  M = int psi^5 (E + K_ij K^ij / 16 pi) d^3x;
* angular momentum J_z = int sqrt(gamma) (x S_y - y S_x) d^3x (maximal slicing, conformally
  flat metric: the momentum constraint's volume form of the surface integral).
"""

from types import SimpleNamespace

import numpy as np

from stages.spacetime import bssn_diagnostics as bd
from stages.spacetime import bssn_vars as bv
from stages.spacetime.mesh import ADM_FIELDS

KIJ_FIELDS = ("K_xx", "K_xy", "K_xz", "K_yy", "K_yz", "K_zz")
MATTER_FIELDS = ("rho", "eps", "U_x", "U_y", "U_z")
BNS_FIELDS = ADM_FIELDS + KIJ_FIELDS + MATTER_FIELDS
_IDX = {f: i for i, f in enumerate(BNS_FIELDS)}


def sample_on_mesh(layout, evaluate):
    """(levels, len(BNS_FIELDS), nx, ny, nz): evaluate(points (N,3)) -> {field: (N,)} at
    every point of every level, in one call."""
    pts = []
    for level in range(layout.levels):
        x, y, z = np.meshgrid(*(layout.axis(level, d) for d in range(3)), indexing="ij")
        pts.append(np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1))
    fields = evaluate(np.concatenate(pts))
    data = layout.empty(len(BNS_FIELDS))
    for v, name in enumerate(BNS_FIELDS):
        data[:, v] = fields[name].reshape(layout.levels, *layout.shape)
    return data


def _sym(g6):
    return np.array([[g6[0], g6[1], g6[2]], [g6[1], g6[3], g6[4]], [g6[2], g6[4], g6[5]]])


def matter_sources(level_data, eos):
    """(NSOURCE, nx, ny, nz) E, S_i, S_ij of the fluid on one level (see the module doc)."""
    d = level_data
    g = _sym(d[4:10])
    U = d[[_IDX["U_x"], _IDX["U_y"], _IDX["U_z"]]]
    U_low = np.einsum("ij...,j...->i...", g, U)
    w2 = 1.0 / (1.0 - np.einsum("i...,i...->...", U_low, U))
    rho, eps = d[_IDX["rho"]], d[_IDX["eps"]]
    p = eos.pressure(rho.ravel(), eps.ravel()).reshape(rho.shape)
    rhw2 = (rho * (1.0 + eps) + p) * w2
    src = np.empty((bv.NSOURCE, *rho.shape))
    src[bv.RHO] = rhw2 - p
    src[bv.S_VEC:bv.S_VEC + 3] = rhw2 * U_low
    for q, (i, j) in enumerate(bv.PAIRS):
        src[bv.S_TEN + q] = rhw2 * U_low[i] * U_low[j] + p * d[4 + q]
    return src


def bssn_levels(layout, data, fd_order=4):
    """(levels, NVAR, ...) BSSN variables of the imported ADM fields and K_ij."""
    u = layout.empty(bv.NVAR)
    k0 = _IDX["K_xx"]
    for level in range(layout.levels):
        bv.adm_to_bssn(data[level, :10], data[level, k0:k0 + 6], layout.dx(level), fd_order,
                       out=u[level])
    return u


def lorentz_factor(level_data):
    g = _sym(level_data[4:10])
    U = level_data[[_IDX["U_x"], _IDX["U_y"], _IDX["U_z"]]]
    return 1.0 / np.sqrt(1.0 - np.einsum("ij...,i...,j...->...", g, U, U))


def sqrt_det_gamma(level_data):
    return np.sqrt(np.linalg.det(np.moveaxis(_sym(level_data[4:10]), (0, 1), (-2, -1))))


def integrals(layout, data, eos):
    """Baryon mass per star (x < 0, x > 0), ADM mass (volume form) and J_z on the composite grid;
    a mirrored axis counts twice."""
    wts = bd.composite_weights(layout) * np.prod([2.0 if m else 1.0 for m in layout.mirrored])
    mb = np.zeros(2)
    m_adm = 0.0
    sources = [matter_sources(d, eos) for d in data]
    for level in range(layout.levels):
        d = data[level]
        sg = sqrt_det_gamma(d)
        x, _, _ = layout.coordinates(level)
        dens = d[_IDX["rho"]] * lorentz_factor(d) * sg * wts[level]
        mb[0] += dens[np.broadcast_to(x < 0, dens.shape)].sum()
        mb[1] += dens[np.broadcast_to(x > 0, dens.shape)].sum()
        src = sources[level]
        psi5 = sg ** (5.0 / 6.0)
        g = _sym(d[4:10])
        gu = np.moveaxis(np.linalg.inv(np.moveaxis(g, (0, 1), (-2, -1))), (-2, -1), (0, 1))
        k = _sym(d[_IDX["K_xx"]:_IDX["K_xx"] + 6])
        kk = np.einsum("ia...,jb...,ij...,ab...->...", gu, gu, k, k)
        m_adm += np.sum(psi5 * (src[bv.RHO] + kk / (16.0 * np.pi)) * wts[level])
    return {"baryon_mass": mb.tolist(), "adm_mass_volume": float(m_adm),
            **source_integrals(layout, data, sources)}


def source_integrals(layout, data, sources):
    """The mass-energy int sqrt(gamma) E and J_z = int sqrt(gamma) (x S_y - y S_x) of BSSN
    sources (levels, NSOURCE, ...) on the composite grid (a mirrored axis counts twice)."""
    wts = bd.composite_weights(layout) * np.prod([2.0 if m else 1.0 for m in layout.mirrored])
    e = j_z = 0.0
    for level in range(layout.levels):
        w = sqrt_det_gamma(data[level]) * wts[level]
        x, y, _ = layout.coordinates(level)
        src = sources[level]
        e += np.sum(w * src[bv.RHO])
        j_z += np.sum(w * (x * src[bv.S_VEC + 1] - y * src[bv.S_VEC]))
    return {"E": float(e), "J_z": float(j_z)}


def particle_integrals(particles):
    """The particles' quadrature of source_integrals: sum_b V_b sqrt(gamma_b) (E_b, x S_y -
    y S_x) with V_b = nu_b / N*_b and each particle's T_munu in its own metric."""
    from stages.coupling import tmunu

    p = particles
    t = tmunu.particle_tmunu(p["adm_metric"], p["velocity"], p["density"],
                             p["specific_internal_energy"], p["pressure"])
    adm = np.ascontiguousarray(p["adm_metric"].T[:, :, None, None])
    src = tmunu.bssn_sources(np.ascontiguousarray(t.T[:, :, None, None]), adm)[:, :, 0, 0]
    w = p["baryon_number"] / p["N_star"] * sqrt_det_gamma(adm)[:, 0, 0]
    x, y = p["position"][:, 0], p["position"][:, 1]
    return {"E": float(np.sum(w * src[bv.RHO])),
            "J_z": float(np.sum(w * (x * src[bv.S_VEC + 1] - y * src[bv.S_VEC])))}


def constraint_check(layout, data, eos, fd_order=4, sources=None):
    """Constraint norms on the composite grid with the LORENE matter, without matter, and (when
    `sources` (levels, NSOURCE, ...) is given, e.g. from the particles) with those sources."""
    u = bssn_levels(layout, data, fd_order)
    params = SimpleNamespace(fd_order=fd_order)
    wts = bd.composite_weights(layout)
    lorene_src = np.stack([matter_sources(data[level], eos) for level in range(layout.levels)])
    out = {"lorene_matter": bd.constraint_norms(u, layout, params, wts, lorene_src),
           "vacuum": bd.constraint_norms(u, layout, params, wts, np.zeros_like(lorene_src))}
    if sources is not None:
        out["particle_matter"] = bd.constraint_norms(u, layout, params, wts, sources)
    return out, u


def particle_sources(layout, data, particles, kernel="wendland_c6"):
    """(levels, NSOURCE, ...) E, S_i, S_ij of SPH particles on the mesh (METHOD.md 7, 9.3:
    SPHINCS_ID's compute_parts_constraints): T_munu per particle from its metric
    `adm_metric` (N, 10) and fluid, mapped by LRE-MOOD onto every level (the particles are a
    full set, folded into a mirrored mesh's kept part; `kernel` the particles' SPH kernel, so that the matter ends
    at their surface), then the 3+1 sources with the mesh's lapse and shift. Also returns the
    mapping's MOOD counters."""
    from stages.coupling import tmunu

    p = particles
    t = tmunu.particle_tmunu(p["adm_metric"], p["velocity"], p["density"],
                             p["specific_internal_energy"], p["pressure"])
    mapped, counters = tmunu.map_to_mesh(layout, p["position"], t, p["baryon_number"] / p["N_star"],
                                         p["smoothing_length"], full_set=True,
                                         sph_kernel=kernel)
    return tmunu.mesh_sources(mapped, data[:, :10]), counters


def adm_mass_surface(u, layout, fraction=0.8):
    """ADM mass from the conformal factor's flux through the cube at `fraction` of the outer
    boundary (level 0)."""
    return float(bd.adm_mass(u, layout, fraction * layout.outer))
