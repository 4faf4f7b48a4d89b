"""Berger-Oliger time stepping of the nested mesh: each level at its own dt_l = courant dx_l.

A step of the coarsest level by dt is, recursively from level 0 (Berger & Oliger 1984, sec. 4;
Berger & Colella 1989, sec. 3; refinement ratio 2 in space and time):

  step(l, t, dt_l): one RK step of level l alone from t to t + dt_l, keeping its start state
                    and its stage slopes k_i; then level l + 1 twice by dt_l / 2, from t and
                    from t + dt_l / 2; then level l + 1's interior restricted onto level l and
                    level l's constraints and ghosts completed at t + dt_l.

Level 0's outer ghosts obey the radiative condition as without subcycling; mirror ghosts are
images as always. The outer ghost shell of a finer level is the cubic prolongation in space
(refinement.prolong_ghosts) of its parent level interpolated in time within the parent's step:

Time interpolation (McCorquodale & Colella 2011, CAMCoS 6:1, sec. 3.3; for BSSN, Mongwane
2015, Gen. Rel. Grav. 47:60). The parent's step of dt_c from u_c has the continuous extension
u(t_c + theta dt_c) = u_c + dt_c sum_i b_i(theta) k_i (stages.spacetime.rk), whose time
derivatives at the fine step's start t0 give u', u'', u'''. A fine RK stage is not the solution
at its stage time: expanding y_j = y + h sum_l a_jl f(y_l) in h (Butcher series),
    y_j = u0 + c_j h u' + beta_j h^2 u'' + h^3 (gamma_j u''' + (delta_j - gamma_j) f_u u'')
          + O(h^4),
    c_j = sum_l a_jl,  beta_j = sum_l a_jl c_l,  gamma_j = sum_l a_jl c_l^2 / 2,
    delta_j = sum_l a_jl beta_l,
with u''' = f_uu(f, f) + f_u u''. The fine ghosts at stage j take this expansion, f_u u''
estimated from the parent's stages (rk.Tableau.jacobian), so they match what the fine interior
carries at that stage to O(h^4) for RK4. Filling them with the solution at the stage time
instead, u(t0 + c_j h), would put an O(h^2) jump between ghosts and interior at every stage.
Why this rather than quadratic interpolation through t_c - dt_c, t_c, t_c + dt_c (Schnetter,
Hawley & Hawke 2004, CQG 21:1465): one order more (O(h^4) against O(h^3) for RK4), stage
consistent, and it needs nothing from before the parent's current step, so the first step
needs no start-up rule and a restart from a checkpoint continues exactly. SSP-RK3's extension
is quadratic and its three stages cannot separate f_u u'' from f_uu(f, f): its h^3 terms are
left out, which leaves its ghost stages O(h^3), second order in time.

Every ghost value is a fixed combination u_c + dt_c sum_i w_i k_i of the parent's data, built
in one pass over the parent level before the prolongation.
"""

import numba
import numpy as np
from numba import prange
from numpy.polynomial import polynomial as P

from stages.spacetime import bssn_vars as bv
from stages.spacetime.refinement import restrict
from stages.spacetime.rk import TABLEAUX, integrate

RATIO = 2  # refinement in time, as in space
STARTS = (0.0, 0.5)  # where the fine steps start within the parent's step (units of dt_c)


@numba.njit(cache=True, parallel=True)
def _combine(base, slopes, w, out):
    """out = base + sum_i w_i slopes[i] over flat arrays (slopes (S, n))."""
    for p in prange(base.size):
        acc = base[p]
        for i in range(slopes.shape[0]):
            acc += w[i] * slopes[i, p]
        out[p] = acc


def _dense_derivatives(tableau, theta):
    """(4, S): b_i(theta) and its first three theta-derivatives."""
    return np.array([P.polyval(theta, P.polyder(tableau.dense, m, axis=1).T) for m in range(4)])


def ghost_weights(tableau, theta0, rho=1.0 / RATIO):
    """(S + 1, S) weights w of the fine ghosts, u_c + dt_c sum_i w_i k_i, for a fine step of
    rho dt_c starting at t_c + theta0 dt_c: row j < S at the fine stage j (module doc), row S at
    the step's end (the continuous extension at theta0 + rho)."""
    a = tableau.a
    c = tableau.c
    beta = a @ c
    gamma = 0.5 * (a @ (c * c))
    delta = a @ beta
    b = _dense_derivatives(tableau, theta0)
    h = rho ** np.arange(4)  # h^m u^(m) = rho^m dt_c sum_i b_i^(m) k_i
    rows = (b[0] + h[1] * c[:, None] * b[1] + h[2] * beta[:, None] * b[2]
            + h[3] * (gamma[:, None] * b[3] + (delta - gamma)[:, None] * tableau.jacobian))
    return np.vstack([rows, _dense_derivatives(tableau, theta0 + rho)[0]])


def _level_sources(sources, level, t):
    if sources is None:
        return None
    return sources(level, t) if callable(sources) else sources[level]


class BergerOliger:
    """Subcycled steps of a BSSNEvolution (its level_rate, fill_level_ghosts, fill_ghosts)."""

    def __init__(self, system):
        self.system = system
        lay = system.layout
        self.method = system.params.integrator
        self.tableau = TABLEAUX[self.method]
        shape = (bv.NVAR, *lay.shape)
        # per level, kept while the finer levels catch up: start state, stage slopes, dt
        self.start = np.zeros((lay.levels, *shape))
        self.slopes = np.zeros((lay.levels, self.tableau.stages, *shape))
        self.dt = np.zeros(lay.levels)
        self.stage, self.acc, self.parent = (np.zeros(shape) for _ in range(3))
        self.weights = {t0: ghost_weights(self.tableau, t0) for t0 in STARTS}

    def advance(self, u, dt, t=0.0, sources=None):
        """u (levels, NVAR, ...) from t to t + dt on level 0, every finer level caught up
        (a new array; u is untouched)."""
        u = u.copy()
        self._step(u, 0, t, dt, STARTS[0], sources)
        self.system.fill_ghosts(u)  # the finer shells from their restricted parents
        return u

    def _step(self, u, level, t, dt, theta0, sources):
        """Level `level` from t to t + dt (theta0: where t lies in the parent's step), then the
        finer levels catch up and are restricted onto it."""
        c = self.tableau.c
        start = self.start[level]
        np.copyto(start, u[level])
        self.dt[level] = dt
        u[level] = integrate(
            self.method, start, dt,
            lambda y, s, out: self.system.level_rate(
                y, level, out, _level_sources(sources, level, t + c[s] * dt)),
            lambda y, s: self._finish(y, level, theta0, s),
            self.slopes[level], self.stage, self.acc)
        if level + 1 < len(u):
            for t0 in STARTS:
                self._fill(u[level + 1], level + 1, t0, 0)
                self._step(u, level + 1, t + t0 * dt, dt / RATIO, t0, sources)
            restrict(u, self.system.layout, level + 1)
        self._finish(u[level], level, theta0, self.tableau.stages)

    def _finish(self, y, level, theta0, row):
        """A level's state y at fine stage `row` (S: the step's end): constraints, ghosts."""
        bv.enforce_constraints(y)
        self._fill(y, level, theta0, row)

    def _fill(self, y, level, theta0, row):
        if level == 0:
            self.system.fill_level_ghosts(y, 0)
            return
        w = self.dt[level - 1] * self.weights[theta0][row]
        _combine(self.start[level - 1].reshape(-1),
                 self.slopes[level - 1].reshape(self.tableau.stages, -1), w,
                 self.parent.reshape(-1))
        self.system.fill_level_ghosts(y, level, self.parent)
