"""The metric's explicit Runge-Kutta integrators (METHOD.md 4): classical RK4 and SSP-RK3.

`integrate` runs either as a loop over its stages that calls back for each stage's slope and
for the completion of each stage state (algebraic constraints, ghosts), on any array of grid
functions: every level at once (BSSNEvolution.step) or one level (stages.spacetime.subcycling).

Each method also has its Butcher tableau and a continuous extension ("dense output",
Hairer, Norsett & Wanner 1993, II.6): over a step of dt from y with slopes k_i,
    y(t + theta dt) = y + dt sum_i b_i(theta) k_i,   0 <= theta <= 1,  b_i(1) = b_i,
of order 3 for RK4 (HNW II.6, the cubic below) and 2 for SSP-RK3 (the quadratic below: it
meets sum_i b_i = theta and sum_i b_i c_i = theta^2 / 2, no three-stage extension of it reaches
order 3). Subcycling interpolates a coarse level in time with it.
"""

from dataclasses import dataclass

import numba
import numpy as np
from numba import prange

INTEGRATORS = ("rk4", "ssprk3")
# RK4 as (weight of the slope in the step, reach of the next stage): y_{s+1} = y + reach dt k_s
_RK4 = ((1 / 6, 0.5), (1 / 3, 0.5), (1 / 3, 1.0), (1 / 6, 0.0))
# SSP-RK3 (Shu & Osher 1988): y_{s+1} = a y + b (y_s + dt k_s)
_SSP = ((0.0, 1.0), (0.75, 0.25), (1.0 / 3.0, 2.0 / 3.0))


@numba.njit(cache=True, parallel=True)
def _rk4_update(u, k, acc, stage, w, c):
    """acc += w k and stage = u + c k, in one pass over the flat arrays (c = 0: acc only)."""
    for i in prange(u.size):
        acc[i] += w * k[i]
        if c != 0.0:
            stage[i] = u[i] + c * k[i]


@numba.njit(cache=True, parallel=True)
def ssp_update(u, y, k, a, b, dt, out):
    """out = a u + b (y + dt k) over the flat arrays (out may be y)."""
    for i in prange(u.size):
        out[i] = a * u[i] + b * (y[i] + dt * k[i])


def integrate(method, y, dt, rate, finish, slopes, stage, acc):
    """y advanced by dt (a new array; y is untouched). rate(state, s, out) writes the slope of
    stage s into out; finish(state, s) completes stage state s >= 1 in place. slopes: one
    C-contiguous array per stage (the same one repeated where the slopes need not be kept);
    stage, acc: C-contiguous scratch of y's shape."""
    yf, sf = y.reshape(-1), stage.reshape(-1)
    src = y
    if method == "rk4":
        np.copyto(acc, y)
        for s, (weight, reach) in enumerate(_RK4):
            rate(src, s, slopes[s])
            # acc collects the weighted slopes; stage is the next one's state y + reach dt k
            _rk4_update(yf, slopes[s].reshape(-1), acc.reshape(-1), sf, weight * dt, reach * dt)
            if reach:
                finish(stage, s + 1)
                src = stage
        return acc.copy()
    for s, (a, b) in enumerate(_SSP):
        rate(src, s, slopes[s])
        out = stage if s + 1 < len(_SSP) else np.empty_like(y)
        ssp_update(yf, src.reshape(-1), slopes[s].reshape(-1), a, b, dt, out.reshape(-1))
        if out is stage:
            finish(stage, s + 1)
            src = stage
    return out


@dataclass(frozen=True)
class Tableau:
    a: np.ndarray  # (S, S) strictly lower triangular: y_s = y + dt sum_j a_sj k_j
    dense: np.ndarray  # (S, degree + 1): b_i(theta) = sum_m dense[i, m] theta^m
    # (S,) weights e with f_u f_u f ~ sum_i e_i k_i / dt^2 from the stages; zeros where the
    # stages cannot tell it from f_uu(f, f)
    jacobian: np.ndarray

    @property
    def stages(self):
        return len(self.a)

    @property
    def c(self):
        return self.a.sum(axis=1)


TABLEAUX = {
    # k3 - k2 = f(y + dt k2 / 2) - f(y + dt k1 / 2) = (dt^2 / 4) f_u f_u f + O(dt^3)
    "rk4": Tableau(a=np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]]),
                   dense=np.array([[0, 1, -3 / 2, 2 / 3], [0, 0, 1, -2 / 3], [0, 0, 1, -2 / 3],
                                   [0, 0, -1 / 2, 2 / 3]]),
                   jacobian=np.array([0.0, -4.0, 4.0, 0.0])),
    "ssprk3": Tableau(a=np.array([[0, 0, 0], [1.0, 0, 0], [0.25, 0.25, 0]]),
                      dense=np.array([[0, 1, -5 / 6], [0, 0, 1 / 6], [0, 0, 2 / 3]]),
                      jacobian=np.zeros(3)),
}
