"""Berger-Oliger time stepping of the nested mesh: each level at its own dt_l = courant dx_l.

A step of the coarsest level by dt, with the finer levels catching up (Berger & Oliger 1984,
sec. 4; Berger & Colella 1989, sec. 3; refinement ratio 2 in space and time), taken as a clock
rather than a recursion: at each time `now`, every level whose state has reached `now` takes
its next step, coarse to fine, at dt_l = min(dt_{l-1} / 2, what is left of level l - 1's step),
keeping its start state and stage slopes k_i; the finest of them then sets the next `now`;
a level whose step ends there gets the next finer level's interior restricted onto it and its
constraints and ghosts completed. That is the recursive order (coarse step, two fine steps,
restriction), and it lets a coupled run (stages.evolve.coupled_driver) hand the finest levels
to a group that steps with the particles at its own, variable dt inside the last subcycled
level's step: the fine steps may start anywhere within their parent's step and take any part
of it (theta0, rho below).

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
from stages.spacetime.refinement import parent_box, restrict
from stages.spacetime.rk import TABLEAUX, integrate

RATIO = 2  # refinement in time, as in space
STARTS = (0.0, 0.5)  # where the two fine steps of a level start within its parent's (of dt_c)
_DYADIC = 2.0**30  # theta0 and rho within 1e-12 of a multiple of 2^-30 are taken as that


@numba.njit(cache=True, parallel=True)
def _combine(base, slopes, w, out):
    """out = base + sum_i w_i slopes[i] over flat arrays (slopes (S, n))."""
    for p in prange(base.size):
        acc = base[p]
        for i in range(slopes.shape[0]):
            acc += w[i] * slopes[i, p]
        out[p] = acc


@numba.njit(cache=True, parallel=True)
def _combine_box(base, slopes, w, out, box):
    """out = base + sum_i w_i slopes[i] on the points of box [lo, hi) of level arrays
    (NVAR, nx, ny, nz) (slopes (S, NVAR, nx, ny, nz))."""
    lo, hi = box[0], box[1]
    ni = hi[0] - lo[0]
    for task in prange(base.shape[0] * ni):
        v = task // ni
        i = lo[0] + task - v * ni
        for j in range(lo[1], hi[1]):
            for k in range(lo[2], hi[2]):
                acc = base[v, i, j, k]
                for s in range(slopes.shape[0]):
                    acc += w[s] * slopes[s, v, i, j, k]
                out[v, i, j, k] = acc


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


def _snapped(x):
    """x, or the multiple of 2^-30 within 1e-12 of it (the halves of halves stay exact)."""
    d = round(x * _DYADIC) / _DYADIC
    return d if abs(x - d) < 1e-12 else x


def _level_sources(sources, level, t):
    if sources is None:
        return None
    return sources(level, t) if callable(sources) else sources[level]


class BergerOliger:
    """Subcycled steps of a BSSNEvolution (its level_rate, fill_level_ghosts, fill_ghosts).

    Per level: the time its state has reached (`clock`), and the step it is in (start time,
    dt, start state, stage slopes), kept while the finer levels catch up."""

    def __init__(self, system):
        self.system = system
        lay = system.layout
        self.method = system.params.integrator
        self.tableau = TABLEAUX[self.method]
        shape = (bv.NVAR, *lay.shape)
        self.start = np.zeros((lay.levels, *shape))
        self.slopes = np.zeros((lay.levels, self.tableau.stages, *shape))
        self.t0, self.dt, self.clock = (np.zeros(lay.levels) for _ in range(3))
        self.stage, self.acc, self.parent = (np.zeros(shape) for _ in range(3))
        self._weights = {}

    def advance(self, u, dt, t=0.0, sources=None):
        """u (levels, NVAR, ...) from t to t + dt on level 0, every finer level caught up
        (a new array; u is untouched)."""
        u = u.copy()
        levels = len(u)
        self.clock[:] = t
        now = t
        while True:
            self.step_due(u, now, levels, sources, dt)
            finest = levels - 1
            now = self.clock[finest]
            self._finish(u[finest], finest, self.t0[finest], self.dt[finest], self.tableau.stages)
            self.close(u, now, finest)
            if self.synced(0, now):
                break
        self.system.fill_ghosts(u)  # the finer shells from their restricted parents
        return u

    def synced(self, level, now):
        """Whether level `level` has reached `now` (its step, if any, is over)."""
        return self.clock[level] <= now + 1e-12 * max(1.0, abs(now))

    def step_due(self, u, now, upto, sources=None, dt0=None):
        """Every level below `upto` that has reached `now` takes its next step, coarse to
        fine; level 0's is dt0."""
        for level in range(upto):
            if not self.synced(level, now):
                continue
            if level == 0:
                dt, end = dt0, now + dt0
            else:
                end = self.clock[level - 1]
                dt = min(self.dt[level - 1] / RATIO, end - now)
                if end - now > dt * (1.0 + 1e-9):
                    end = now + dt
                else:
                    dt = end - now
            self.step_level(u, level, now, dt, sources)
            self.clock[level] = end

    def step_level(self, u, level, t, dt, sources=None):
        """One RK step of level `level` alone from t to t + dt, its finer levels untouched;
        the end state is completed by `close` once the finer levels have caught up."""
        c = self.tableau.c
        start = self.start[level]
        self._fill(u[level], level, t, dt, 0)
        np.copyto(start, u[level])
        self.t0[level], self.dt[level] = t, dt
        u[level] = integrate(
            self.method, start, dt,
            lambda y, s, out: self.system.level_rate(
                y, level, out, _level_sources(sources, level, t + c[s] * dt)),
            lambda y, s: self._finish(y, level, t, dt, s),
            self.slopes[level], self.stage, self.acc)

    def close(self, u, now, finest):
        """Level `finest` has reached `now`: each coarser level whose step ends there, finest
        first, gets its finer level's interior restricted onto it and is completed."""
        for level in range(finest - 1, -1, -1):
            if not (self.synced(level, now) and self.clock[level] >= now - 1e-12 * max(1.0, now)):
                break
            restrict(u, self.system.layout, level + 1, parity=bv.BSSN_PARITY)
            self._finish(u[level], level, self.t0[level], self.dt[level], self.tableau.stages)

    def shell(self, level, t, dt, row):
        """The parent of `level` as its ghosts need it (NVAR, ...; valid where prolongation
        reads it): for a step of `level` from t by dt, at stage `row` (S: the step's end), from
        the parent's step (module doc)."""
        p = level - 1
        theta0 = _snapped((t - self.t0[p]) / self.dt[p])
        rho = _snapped(dt / self.dt[p])
        key = (theta0, rho)
        if key not in self._weights:
            if len(self._weights) > 64:
                self._weights.clear()
            self._weights[key] = ghost_weights(self.tableau, theta0, rho)
        w = self.dt[p] * self._weights[key][row]
        # only where the prolongation reads (1/8 of the level, or less)
        _combine_box(self.start[p], self.slopes[p], w, self.parent,
                     parent_box(self.system.layout, level))
        return self.parent

    def at(self, u, now, upto, out=None):
        """The mesh at `now`: each level below `upto` that is inside a step takes its
        continuous extension at `now` (module doc), then the finer interiors are restricted
        onto it and its ghosts filled, as at the end of a step; the levels from `upto` on are
        u's. out: the array to fill (u's shape, not u), or None for a new one."""
        out = np.empty_like(u) if out is None else out
        out[upto:] = u[upto:]
        for level in range(upto - 1, -1, -1):
            if self.synced(level, now):
                out[level] = u[level]
            else:
                b = _dense_derivatives(self.tableau, (now - self.t0[level]) / self.dt[level])[0]
                _combine(self.start[level].reshape(-1),
                         self.slopes[level].reshape(self.tableau.stages, -1),
                         self.dt[level] * b, out[level].reshape(-1))
                bv.enforce_constraints(out[level])
            if level + 1 < len(out):
                restrict(out, self.system.layout, level + 1, parity=bv.BSSN_PARITY)
        for level in range(min(upto, len(out))):
            self.system.fill_level_ghosts(out[level], level, out[level - 1] if level else None)
        return out

    def _finish(self, y, level, t, dt, row):
        """A level's state y at stage `row` of its step from t by dt (S: the step's end):
        constraints, ghosts."""
        bv.enforce_constraints(y)
        self._fill(y, level, t, dt, row)

    def _fill(self, y, level, t, dt, row):
        if level == 0:
            self.system.fill_level_ghosts(y, 0)
        else:
            self.system.fill_level_ghosts(y, level, self.shell(level, t, dt, row))
