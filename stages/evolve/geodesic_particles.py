"""The last particles of a collapse: test particles on geodesics of the evolving metric.

When a black hole has swallowed all but a few particles, fewer than one SPH neighbourhood is
left and the fluid equations cannot be evaluated any more. What is left is a thin remnant
falling through the horizon at a fifth of the speed of light (in the tov-collapse scene at
2000 particles: 28 particles, 1.5 % of the baryons, all swallowed within 5 M), whose pressure
does little against the hole's pull.
So it goes on as dust that sources nothing: each particle follows the timelike geodesic of
the mesh metric (the monopole beyond the mesh, as for the fluid) until the hole takes it
(stages.evolve.removal). The metric then evolves in vacuum, so the horizon can settle.

The equations are the GR-SPH ones (METHOD.md 2.3, stages.evolve.gr_sources) with P = u = 0:
the canonical momentum per baryon is then the covariant 4-velocity, S_i = u_i, and

    W = sqrt(1 + gamma^ij u_i u_j),  v^i = dx^i/dt = alpha gamma^ij u_j / W - beta^i,
    du_i/dt = (u^0 / 2) v^mu v^nu d_i g_mu nu      (the geodesic equation, u^0 = W / alpha),
    e_hat = -u_t = alpha W - beta^i u_i,  de_hat/dt = -(u^0 / 2) v^mu v^nu d_t g_mu nu,

so -u_t is conserved in a static metric, as it must be on a geodesic. At the hand-over a
particle's enthalpy E = 1 + u + P/n is divided out of S_i (u_i = S_i / E): its thermal energy,
which the pressure can no longer turn into motion, is dropped. The evaluation has no density,
pressure or smoothing length: those entries are zero.
"""

import numpy as np

from stages.evolve.gr_sources import add_gravity
from stages.evolve.gr_system import GRHydro
from stages.evolve.sr_system import Evaluation
from stages.physics.metric import SYM


def spatial_metric(g):
    """gamma_ij (n, 3, 3) from metric rows g (n, 10)."""
    return g[:, 4:10][:, SYM]


def dust_velocity(g, u_low):
    """(v^i (n, 3), W (n,)) of dust with covariant 4-velocity u_i (n, 3) in metric rows g."""
    inv = np.linalg.inv(spatial_metric(g))
    u_up = np.einsum("nij,nj->ni", inv, u_low)
    W = np.sqrt(1.0 + np.einsum("ni,ni->n", u_up, u_low))
    return g[:, 0, None] * u_up / W[:, None] - g[:, 1:4], W


def dust_energy(g, u_low):
    """e_hat = -u_t = alpha W - beta^i u_i of dust with covariant 4-velocity u_i."""
    _, W = dust_velocity(g, u_low)
    return g[:, 0] * W - np.einsum("ni,ni->n", g[:, 1:4], u_low)


class GeodesicParticles(GRHydro):
    """The particle system of a collapse's tail (module doc): the GRHydro interface, without
    neighbours, pressure or sources of T_munu."""

    def primitives(self, state):
        pm = self.metric_at(state.x)
        v, W = dust_velocity(pm.g, state.S)
        m = len(state.nu)
        zero = np.zeros(m)
        failed = int(np.count_nonzero(~np.isfinite(W)))
        return Evaluation(dx=None, dS=None, de=None, vsig=np.zeros(m), h=zero, N=zero, n=zero,
                          u=zero, p=zero, v=v, gamma=W, cs=zero, floored=0, failed=failed,
                          timing=dict(pm.timing), metric=pm)

    def derivatives(self, ev, K):
        m = len(ev.v)
        ev.dS, ev.de = np.zeros((m, 3)), np.zeros(m)
        pm = ev.metric
        has_dt = pm.dtg is not None
        one, zero = np.ones(m), np.zeros(m)
        add_gravity(pm.g, pm.dg, pm.dtg if has_dt else np.zeros((1, 10)), has_dt, ev.v,
                    ev.gamma, one, zero, zero, one, ev.dS, ev.de)
        ev.dx = ev.v.copy()
        return ev

    def steer(self, state, ev, dt):
        """No dissipation to steer: K stays, and there is no pseudo-entropy."""
        return state.K, None


def hand_over(state, E, g):
    """The fluid state `state` as geodesic particles (module doc), given each particle's
    enthalpy E = 1 + u + P/n (n,) and metric row g (n, 10): u_i = S_i / E, e_hat = -u_t, no
    pressure, smoothing length or pseudo-entropy."""
    u_low = state.S / E[:, None]
    zero = np.zeros(len(state.nu))
    return type(state)(x=state.x.copy(), S=u_low, e=dust_energy(g, u_low), K=state.K.copy(),
                       nu=state.nu.copy(), ids=state.ids.copy(), t=state.t, step=state.step,
                       p=zero, s_prev=None, dt_prev=state.dt_prev, h=zero.copy())
