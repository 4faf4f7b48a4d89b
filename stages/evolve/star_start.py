"""The initial state of a star evolved in a given metric (Cowling or BSSN scenes).

From a star file's particles (positions, baryon numbers, specific internal energies, velocities)
and the metric at the particles: the SPH density N gives the rest-frame density
n = N / (sqrt(-g) Theta), and the cold part of u is re-evaluated at that n, so the star starts
isentropic and in the equilibrium of its own discretisation, perturbed only by the truncation
error unless [perturbation] asks for more:
  - density_scale multiplies every baryon number (rho_c scaled, metric not re-solved);
  - velocity_amplitude adds a radial Eulerian velocity V(r) = A sin(pi r/R) or A r/R, with R the
    isotropic radius, as the coordinate velocity v^i = alpha V x^i / (psi^2 r) - beta^i in the
    conformally flat metric gamma_ij = psi^4 delta_ij.
"""

import numpy as np

from stages.errors import UserInputError
from stages.evolve.con2prim import prim_to_cons_metric
from stages.evolve.sr_system import State
from stages.particles.density import density_sum
from stages.physics.metric import SYM


def star_state(scene, star, particles, system, params):
    """State at t = 0 of the star's particles, perturbed as [perturbation] asks."""
    pert = scene["perturbation"]
    x = np.ascontiguousarray(particles["position"], dtype=np.float64)
    nu = particles["baryon_number"] * pert["density_scale"]
    pm = system.metric_at(x)
    g = pm.g
    r = np.linalg.norm(x, axis=1)
    psi2 = np.sqrt(g[:, 4])  # gamma_xx = psi^4
    shape = np.sin(np.pi * np.minimum(r / star.R_iso, 1.0)) if pert["velocity_profile"] == "sin" \
        else r / star.R_iso
    V = pert["velocity_amplitude"] * shape
    with np.errstate(invalid="ignore", divide="ignore"):
        radial = np.where(r[:, None] > 0, x / r[:, None], 0.0)
    v = (g[:, :1] * V[:, None] / psi2[:, None]) * radial - g[:, 1:4]
    return fluid_state(x, nu, v, pm, particles, system, params)


def fluid_state(x, nu, v, pm, particles, system, params):
    """State at t = 0 of particles at x with baryon numbers nu and coordinate velocities v in the
    metric pm at them (gr_system.ParticleMetric): the SPH density N, the rest-frame density
    n = N / (sqrt(-g) Theta), and the cold part of u re-evaluated at n (module doc)."""
    eos = system.eos
    g = pm.g
    ext, _, h, off, idx = system._neighbours(x, particles.get("smoothing_length"))
    N = density_sum(ext, nu, h, off, idx, system.kid)
    w = v + g[:, 1:4]
    theta = 1.0 / np.sqrt(g[:, 0] ** 2 - np.einsum("ai,aij,aj->a", w, g[:, 4:][:, SYM], w))
    n = N / (pm.sqrt_minus_g * theta)
    u_file = particles["specific_internal_energy"]
    n_file = particles["density"]
    u = eos.eps_cold(n) + np.maximum(u_file - eos.eps_cold(n_file), 0.0)
    Nc, S, e = prim_to_cons_metric(n, u, v, g, eos.table)
    if not (np.all(np.isfinite(S)) and np.all(np.isfinite(e))):
        raise UserInputError("the initial velocities are not time-like at some particles; "
                             "lower perturbation.velocity_amplitude")
    return State(x=x.copy(), S=S, e=e, K=np.full(len(x), params.K_min), nu=nu,
                 ids=particles["id"].astype(np.int64), p=eos.pressure(n, u), h=h.copy())
