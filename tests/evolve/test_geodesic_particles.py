"""The test particles of a collapse's tail follow the geodesics of the metric they are in
(stages.evolve.geodesic_particles): checked in isotropic Schwarzschild, where orbits and
conserved quantities are known exactly."""

import numpy as np

from stages.evolve.con2prim import prim_to_cons_metric
from stages.evolve.geodesic_particles import (
    GeodesicParticles,
    dust_energy,
    dust_velocity,
    hand_over,
    spatial_metric,
)
from stages.evolve.sr_system import HydroParams, State
from stages.physics.eos import make_eos
from stages.spacetime.monopole import isotropic_schwarzschild

M = 1.0


class _Beyond:
    """A spacetime whose mesh holds no point: every particle gets the monopole of mass M."""

    def at_particles(self, x):
        n = len(x)
        return np.zeros((n, 10)), np.zeros((n, 3, 10)), None, np.full(n, -1)


def _system():
    return GeodesicParticles(make_eos("polytrope", K=100.0, gamma=2.0), HydroParams(),
                             _Beyond(), exterior_mass=M)


def _state(x, u_low, g):
    n = len(x)
    return State(x=x, S=u_low, e=dust_energy(g, u_low), K=np.zeros(n), nu=np.ones(n),
                 ids=np.arange(n), p=np.zeros(n), h=np.zeros(n))


def _evolve(system, s, dt, steps):
    """SSP-RK3 (the driver's integrator) of the particles alone."""
    def rate(y):
        ev = system.derivatives(system.primitives(y), y.K)
        return ev.dx, ev.dS, ev.de

    def add(a, b, wa, wb, k):
        return State(x=wa * a.x + wb * (b.x + dt * k[0]), S=wa * a.S + wb * (b.S + dt * k[1]),
                     e=wa * a.e + wb * (b.e + dt * k[2]), K=a.K, nu=a.nu, ids=a.ids, p=a.p,
                     h=a.h)

    for _ in range(steps):
        y1 = add(s, s, 0.0, 1.0, rate(s))
        y2 = add(s, y1, 0.75, 0.25, rate(y1))
        s = add(s, y2, 1.0 / 3.0, 2.0 / 3.0, rate(y2))
    return s


def _isotropic_radius(R):
    """Isotropic r of areal radius R: R = r (1 + M / 2r)^2."""
    return 0.5 * (R - M + np.sqrt(R * (R - 2.0 * M)))


def _energy(s):
    """-u_t of the particles' own u_i where they are now (their e_hat is constant in a static
    metric by construction, so it proves nothing)."""
    return dust_energy(isotropic_schwarzschild(s.x, M)[0], s.S)


def test_a_circular_orbit_keeps_its_radius_and_keplers_period_at_third_order():
    """At areal radius R = 10 M the circular geodesic has d phi / dt = sqrt(M / R^3) exactly
    (Schwarzschild, any radial coordinate): after one period the particle is back where it
    started, its radius and -u_t unchanged, with errors falling as dt^3 (SSP-RK3)."""
    R = 10.0
    r = _isotropic_radius(R)
    omega = np.sqrt(M / R**3)
    x = np.array([[r, 0.0, 0.0]])
    g, _ = isotropic_schwarzschild(x, M)
    v = np.array([[0.0, omega * r, 0.0]])
    psi4 = g[0, 4]
    u0 = 1.0 / np.sqrt(g[0, 0] ** 2 - psi4 * (omega * r) ** 2)
    system = _system()
    s0 = _state(x, psi4 * u0 * v, g)
    assert np.allclose(system.primitives(s0).v, v, rtol=1e-13)
    period = 2.0 * np.pi / omega
    errors = []
    for steps in (250, 500):
        s = _evolve(system, s0, period / steps, steps)
        errors.append([abs(np.linalg.norm(s.x) / r - 1.0), np.linalg.norm(s.x - x) / r,
                       abs(_energy(s)[0] / s0.e[0] - 1.0)])
    coarse, fine = np.array(errors)
    assert np.all(fine < [2e-5, 5e-5, 1e-6])
    assert np.all((coarse / fine > 7.0) & (coarse / fine < 9.0))


def test_radial_infall_from_rest_conserves_the_energy_and_speeds_up_as_schwarzschild_says():
    """From rest at areal radius 8 M a particle falls with -u_t = sqrt(1 - 2M/R0) conserved;
    its areal radial speed then obeys (dR/dtau)^2 = E^2 - (1 - 2M/R)."""
    R0 = 8.0
    x = np.array([[0.0, 0.0, _isotropic_radius(R0)]])
    g, _ = isotropic_schwarzschild(x, M)
    system = _system()
    s0 = _state(x, np.zeros((1, 3)), g)
    E = np.sqrt(1.0 - 2.0 * M / R0)
    assert abs(s0.e[0] - E) < 1e-14
    s = _evolve(system, s0, 0.025, 1000)
    r = np.linalg.norm(s.x)
    R = r * (1.0 + 0.5 * M / r) ** 2
    assert 3.0 < R < 7.0 and abs(_energy(s)[0] / E - 1.0) < 1e-8
    ev = system.primitives(s)
    g, _ = isotropic_schwarzschild(s.x, M)
    u_up_r = ev.gamma[0] / g[0, 0] * ev.v[0, 2]  # u^r = u^0 v^r
    dR_dr = (1.0 + 0.5 * M / r) * (1.0 - 0.5 * M / r)
    assert abs((dR_dr * u_up_r) ** 2 / (E**2 - (1.0 - 2.0 * M / R)) - 1.0) < 1e-8


def test_the_hand_over_keeps_each_particles_velocity():
    """A fluid particle's S_i = E u_i: divided by its enthalpy it is the dust's u_i, which
    moves with the same coordinate velocity; its e_hat becomes -u_t."""
    rng = np.random.default_rng(3)
    x = rng.uniform(3.0, 6.0, (5, 3))
    g, _ = isotropic_schwarzschild(x, M)
    g[:, 1:4] = rng.uniform(-0.05, 0.05, (5, 3))  # a shift, so that beta^i u_i counts
    v = rng.uniform(-0.3, 0.3, (5, 3))
    eos = make_eos("polytrope", K=100.0, gamma=2.0)
    n, u = np.full(5, 1e-3), np.full(5, 0.02)
    _, S, e = prim_to_cons_metric(n, u, v, g, eos.table)
    fluid = State(x=x, S=S, e=e, K=np.zeros(5), nu=np.ones(5), ids=np.arange(5),
                  p=eos.pressure(n, u), h=np.ones(5))
    enthalpy = 1.0 + u + eos.pressure(n, u) / n
    dust = hand_over(fluid, enthalpy, g)
    v_dust, W = dust_velocity(g, dust.S)
    assert np.allclose(v_dust, v, rtol=0, atol=1e-13)
    gamma = spatial_metric(g)
    u0, beta_low = W / g[:, 0], np.einsum("nij,nj->ni", gamma, g[:, 1:4])
    g_tt = -g[:, 0] ** 2 + np.einsum("ni,ni->n", beta_low, g[:, 1:4])
    u_t = g_tt * u0 + np.einsum("ni,ni->n", beta_low, u0[:, None] * v)
    assert np.allclose(dust.e, -u_t, rtol=1e-13)
    assert np.all(dust.p == 0.0) and np.all(dust.h == 0.0) and dust.s_prev is None
