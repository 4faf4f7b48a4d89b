"""The strain of psi4 (stages.analyze.waveform): fixed-frequency integration of an analytic chirp,
its insensitivity to the cut-off, Nakano's and polynomial extrapolation on finite-radius data
of a flat-space outgoing wave, and the conventions for frequency and energy."""

from math import pi, sqrt

import numpy as np
import pytest
from numpy.polynomial.hermite import hermval

from stages.analyze import waveform as wf
from stages.analyze.gw_signals import chirp as _chirp
from stages.errors import UserInputError

T_CHIRP = 2000.0


def chirp(t):
    return _chirp(t, T_CHIRP)


def central(t):
    return np.abs(t - T_CHIRP / 2) < T_CHIRP / 4


def test_ffi_recovers_the_chirp_from_its_analytic_psi4():
    t = np.arange(0.0, T_CHIRP + 0.05, 0.1)
    h, psi4 = chirp(t)
    out = wf.Mode(2, 2, t, psi4, "psi4").integrated(0.05)
    assert out.kind == "strain" and out.omega0 == 0.05
    # measured 2.4e-10: what is left is the envelope's truncation at the ends (e^-18)
    assert np.max(np.abs(out.values - h)[central(t)]) < 1e-8


def test_ffi_recovers_the_chirp_from_a_numerical_second_derivative():
    """psi4 by the three-point second difference, whose Fourier factor (2 sin(omega dt/2)/dt)^2
    is omega^2 (1 - (omega dt)^2/12): FFI returns h with that relative bias and no more
    (measured 5.2e-7 at dt = 0.02, bound (0.15 dt)^2/12 = 7.5e-7; GW.md reports 5e-7)."""
    dt = 0.02
    t = np.arange(0.0, T_CHIRP + dt / 2, dt)
    h, _ = chirp(t)
    psi4 = np.empty_like(h)
    psi4[1:-1] = (h[2:] - 2 * h[1:-1] + h[:-2]) / dt**2
    psi4[[0, -1]] = psi4[[1, -2]]
    out = wf.Mode(2, 2, t, psi4, "psi4").integrated(0.05)
    assert np.max(np.abs(out.values - h)[central(t)]) < (0.15 * dt) ** 2 / 12


def test_ffi_is_insensitive_to_the_cut_off_on_the_chirp():
    t = np.arange(0.0, T_CHIRP + 0.05, 0.1)
    h, psi4 = chirp(t)
    mode = wf.Mode(2, 2, t, psi4, "psi4")
    out = mode.integrated(0.05)
    # +-30 % moves r h by 1.6e-8 of its peak over the untapered span (measured)
    assert wf.omega0_error(out, mode.integrated) < 1e-7
    for w0 in (0.035, 0.065):
        assert np.max(np.abs(mode.integrated(w0).values - h)[central(t)]) < 1e-8


def test_span_shorter_than_two_cut_off_periods_is_refused():
    t = np.linspace(0.0, 100.0, 201)
    wf.check_span(t, 4 * pi / 100.0)
    with pytest.raises(UserInputError, match="shorter than two periods"):
        wf.check_span(t, 0.99 * 4 * pi / 100.0)


# --- extrapolation -------------------------------------------------------------------------
SIGMA = 8.0


def gaussian_derivative(n, u):
    """d^n/du^n exp(-u^2/sigma^2) = (-1/sigma)^n H_n(u/sigma) exp(-u^2/sigma^2)."""
    x = u / SIGMA
    return (-1 / SIGMA) ** n * hermval(x, [0] * n + [1]) * np.exp(-x * x)


def outgoing_l2(u, r):
    """r psi4(u, r) = f0 + f1/r + f2/r^2 + f3/r^3 of an outgoing flat-space l = 2 wave:
    f1' = (l-1)(l+2)/2 f0 = 2 f0, f2' = l(l+1)/4 f1 = 3/2 f1 (GW.md C.7), f3 arbitrary;
    f0 = F'''' with F a Gaussian, so every integral is localised. Returns (r psi4, f0)."""
    c = 1 + 0.5j
    f = [gaussian_derivative(4, u), 2 * gaussian_derivative(3, u),
         3 * gaussian_derivative(2, u), 3 * gaussian_derivative(1, u)]
    return c * sum(fn / r**n for n, fn in enumerate(f)), c * f[0]


def test_nakano_error_falls_like_the_cube_of_the_radius():
    """Nakano's bracket leaves (f3 - 4/3 int f2)/r^3: the error order measured from r = 40, 80,
    160 is 3.28 and 3.11, while r psi4 itself errs as 1/r (orders 1.03, 1.02)."""
    errors, raw = [], []
    for r in (40.0, 80.0, 160.0):
        t = np.arange(-300.0, 300.0, 0.25) + r
        y, _ = outgoing_l2(t - r, r)
        mode = wf.psi4_mode(2, 2, t, y / r, r, 0.0)
        out = wf.nakano(mode, 0.0, 0.03, kind="psi4")
        assert out.retarded and out.radius == np.inf
        errors.append(np.max(np.abs(out.values - outgoing_l2(out.t, r)[1])))
        raw.append(np.max(np.abs(mode.values - outgoing_l2(mode.t, r)[1])))
    order = np.log2(np.array(errors[:-1]) / errors[1:])
    order_raw = np.log2(np.array(raw[:-1]) / raw[1:])
    assert np.all((order > 2.9) & (order < 3.5))
    assert np.all((order_raw > 0.95) & (order_raw < 1.1))
    assert errors[-1] < 1e-4 * raw[-1] * 160  # the 1/r term is gone, not just reduced


def test_polynomial_extrapolation_recovers_the_limit():
    """r h = g0 + g1/r + g2/r^2 at r = 50, 75, 100 (a factor 2), sampled at coordinate times
    that do not line up in retarded time (dt = 0.3): the order-2 fit returns g0 to the cubic
    spline's interpolation error (measured 8.7e-6 of the peak), the outermost radius alone
    errs by 26 %."""
    modes = []
    for r in (50.0, 75.0, 100.0):
        u = np.arange(-200.0, 200.0, 0.3) + 0.1 * r
        g = (gaussian_derivative(2, u) * np.exp(-0.3j * u), 5 * gaussian_derivative(1, u),
             40 * gaussian_derivative(0, u))
        modes.append(wf.Mode(2, 2, u, g[0] + g[1] / r + g[2] / r**2, "strain", radius=r,
                             retarded=True))
    limit, fit_error = wf.polynomial_extrapolate(modes, 0.0)
    g0 = gaussian_derivative(2, limit.t) * np.exp(-0.3j * limit.t)
    peak = np.abs(g0).max()
    assert np.max(np.abs(limit.values - g0)) < 2e-5 * peak
    outer = modes[-1]
    raw = np.abs(outer.values - gaussian_derivative(2, outer.t) * np.exp(-0.3j * outer.t))
    assert np.max(raw) > 0.2 * peak
    assert fit_error > np.max(np.abs(limit.values - g0))  # the order-1 fit is worse
    with pytest.raises(UserInputError, match="at least 3 radii spanning a factor 2"):
        wf.polynomial_extrapolate(modes[1:], 0.0)


# --- conventions ---------------------------------------------------------------------------
def test_frequency_sign_and_spectral_peak():
    """h^{22} ~ e^{-i omega t} has omega = -d phase/dt > 0, its m < 0 partner the opposite sign;
    a real series reports its positive peak."""
    t = np.linspace(0.0, 1000.0, 4001)
    env = np.exp(-((t - 500.0) ** 2) / (2 * 80.0**2))
    h = wf.Mode(2, 2, t, env * np.exp(-0.3j * t))
    assert np.max(np.abs(h.frequency[h.reliable()] - 0.3)) < 1e-9
    assert h.spectral_peak() == pytest.approx(0.3, rel=1e-4)
    assert wf.Mode(2, -2, t, np.conj(h.values)).spectral_peak() == pytest.approx(-0.3, rel=1e-4)
    real = wf.Mode(2, 0, t, (1 - 2j) * env * np.cos(0.3 * t))
    assert real.spectral_peak() == pytest.approx(0.3, rel=1e-4)
    assert real.is_real_like and not h.is_real_like  # no instantaneous frequency for the first
    assert wf.khz(0.3) == pytest.approx(0.3 / (2 * pi * 4.925491e-3), rel=1e-6)


def test_radiated_energy_of_a_gaussian_news():
    """r h = A e^{-(u/s)^2/2} e^{-i w u} radiates E = int |r dh/dt|^2/(16 pi) du
    = A^2 s sqrt(pi)(w^2 + 1/(2 s^2))/(16 pi); the news by second-order differences carries
    a bias (w dt)^2/3 in the energy, 1.3e-4 at w dt = 0.02 (measured 1.43e-4)."""
    s, w, A = 30.0, 0.2, 1e-2
    t = np.linspace(-400.0, 400.0, 8001)
    h = wf.Mode(2, 2, t, A * np.exp(-((t / s) ** 2) / 2) * np.exp(-1j * w * t))
    energy = wf.radiated_energy(h.derivative())
    assert energy == pytest.approx(A**2 * s * sqrt(pi) * (w**2 + 1 / (2 * s * s)) / (16 * pi),
                                   rel=2e-4)


def test_retarded_time_and_areal_radius():
    t = np.linspace(0.0, 10.0, 11)
    mode = wf.psi4_mode(2, 2, t, np.ones(11), 100.0, 2.0)
    R = 100.0 * (1 + 1.0 / 100.0) ** 2
    np.testing.assert_allclose(mode.t, t - (R + 4.0 * np.log(R / 4.0 - 1)), rtol=1e-14)
    np.testing.assert_allclose(mode.values, R)
    assert wf.tortoise(50.0, 0.0) == 50.0
