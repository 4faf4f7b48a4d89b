"""The metric's Runge-Kutta integrators: step order and the order of their dense output."""

import numpy as np
import pytest

from stages.spacetime.rk import TABLEAUX, integrate


def f(y):
    """A nonlinear scalar ODE y' = f(y) (f_uu != 0, so every elementary differential counts)."""
    return np.sin(y) + 0.3 * y * y


def exact(y0, t, n=4096):
    """The solution by RK4 on a step 1/n of the tests' steps: converged to round-off here."""
    y = np.array([y0])
    for _ in range(n):
        y = rk_step("rk4", y, t / n)[0][-1:]
    return y[0]


def rk_step(method, y, dt):
    """(the stage states and the new state of one step of y' = f(y), the slopes (S,))."""
    slopes, seen = np.zeros((TABLEAUX[method].stages, 1)), [y[0]]

    def rate(state, s, out):
        out[:] = f(state)

    new = integrate(method, y, dt, rate, lambda state, s: seen.append(state[0]), slopes,
                    np.zeros(1), np.zeros(1))
    return np.array([*seen, new[0]]), slopes[:, 0]


@pytest.mark.parametrize("method,order", [("rk4", 4), ("ssprk3", 3)])
def test_step_and_dense_output_orders(method, order):
    """Local errors of one step fall as dt^(p+1) (p = 4, 3), and those of the continuous
    extension at theta = 0.3 as dt^(q+1), q = 3 for RK4 and 2 for SSP-RK3 (HNW II.6); at
    theta = 1 the extension is the step."""
    tab = TABLEAUX[method]
    q = {"rk4": 3, "ssprk3": 2}[method]
    step_err, dense_err = [], []
    for dt in (0.2, 0.1, 0.05):
        y0 = np.array([0.7])
        states, k = rk_step(method, y0, dt)
        b = np.array([np.polynomial.polynomial.polyval(th, tab.dense.T) for th in (0.3, 1.0)])
        dense = y0[0] + dt * b @ k
        assert dense[1] == pytest.approx(states[-1], abs=1e-15)
        step_err.append(abs(states[-1] - exact(0.7, dt)))
        dense_err.append(abs(dense[0] - exact(0.7, 0.3 * dt)))
    assert np.all(np.log2(np.array(step_err[:-1]) / step_err[1:]) > order + 1 - 0.3), step_err
    assert np.all(np.log2(np.array(dense_err[:-1]) / dense_err[1:]) > q + 1 - 0.3), dense_err


def test_tableaux_match_the_steps():
    """The Butcher tableaux are the low-storage steps': b_i(1) weights the slopes to the same
    new state, and y + dt sum_j a_sj k_j are the stage states."""
    for method, tab in TABLEAUX.items():
        states, k = rk_step(method, np.array([0.7]), 0.1)
        b1 = np.polynomial.polynomial.polyval(1.0, tab.dense.T)
        assert 0.7 + 0.1 * b1 @ k == pytest.approx(states[-1], rel=1e-14)
        assert np.allclose(0.7 + 0.1 * tab.a @ k, states[:-1], rtol=1e-14, atol=0)
