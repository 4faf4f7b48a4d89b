"""Gravitational-wave multipole modes: amplitude, phase, frequency, fixed-frequency integration,
extrapolation to null infinity, polarisations and radiated energy (GW.md C.3, C.6, C.7).

Conventions
  * Modes X^{lm} = oint X conj(-2Y_lm) dOmega with LAL's -2Y_lm (stages.physics.harmonics).
  * psi4 = d2/dt2 (h+ - i hx) and h+ - i hx = sum_lm h^{lm} -2Y_lm(theta, phi) (GW.md C.3),
    h+ and hx in the polarisation basis (theta_hat, phi_hat) of the direction to the observer.
    The reader of the run's psi4 (stages.io.gw_file) flips the sign where the file says so.
  * A `Mode` holds r X^{lm}: r psi4 (1/Msun), r N with N = int psi4 dt the news (dimensionless)
    or r h (Msun), with r the areal radius R = r_c (1 + M/2 r_c)^2 of a sphere of coordinate
    radius r_c around a mass M (Nakano et al. 2015, text below eq. 30; R = r_c when M = 0), or
    the limit r -> infinity (extrapolated, or the quadrupole formula).
  * phase = unwrap(arg r X), frequency omega = -d phase/dt. This is positive for
    h^{lm} ~ e^{-i m Omega t} with m Omega > 0, which is how the modes of a binary rotating
    about +z go in the LAL convention (r h^22 = -8 sqrt(pi/5) mu a^2 Omega^2 e^{-2 i Omega t},
    GW.md C.4), so omega^22 = 2 Omega and modes with m < 0 have omega < 0.
  * Fourier transform X~(omega) with X(t) = sum X~ e^{+i omega t} (numpy's ifft): d/dt is a
    factor i omega, an integration 1/(i omega).
  * Retarded time u = t - r_*, r_* = R + 2M ln(R/2M - 1) (r_* = R when M = 0).

Fixed-frequency integration (Reisswig & Pollney 2011, CQG 28, 195015, their FFI): one integration
is the factor 1/(i sgn(omega) max(|omega|, omega0)), i.e. 1/(i omega) above the cut-off omega0
and frozen below it, so that the low-frequency noise of psi4 is not amplified into a drift of
h. Two of them take psi4 = d2h/dt2 to h: h~ = psi4~ / (i sgn(omega) max(|omega|, omega0))^2,
-psi4~/omega^2 above the cut (the (i omega)^2 = -omega^2 of the second derivative, undone).
The series is tapered by a Tukey window (TAPER of its length) and zero-padded (to PAD times
its length, a power of two) against wrap-around. omega0 must lie below the lowest physical
frequency of the mode (GW.md C.6); `omega0_error` measures how much the result moves for
omega0 +- OMEGA0_SPREAD (30 %), the error estimate of that choice. The series must span at
least two periods of the cut-off, T >= 2 (2 pi / omega0) (as kuibit checks).

Extrapolation to null infinity (GW.md C.7):
  * perturbative, Nakano, Healy, Lousto & Zlochower 2015 (PRD 91, 104022) eq. 29 as GW.md
    C.7 quotes it:
      r psi4|inf = (1 - 2M/R) [r psi4 - (l-1)(l+2)/(2R) int r psi4 dt
                               + (l-1)(l+2)(l^2+l-4)/(8R^2) iint r psi4 dt^2]
    at u = t - r_*(R). The bracket (the M = 0 part) is exact for the flat s = -2 Teukolsky
    equation to O(1/R^3) (GW.md C.7 [COMP], checked in the tests); the (1 - 2M/R) factor and
    the use of R are the paper's first order in M. The integrals are fixed-frequency ones
    with the same omega0, so extrapolating and integrating is one spectral factor.
  * polynomial in 1/R (Hinder et al. 2013, arXiv:1307.5307): the modes of >= 3 radii spanning
    >= 2x, resampled at common retarded times, fitted by sum_{n<=order} a_n / R^n at each u;
    a_0 is the limit.
"""

from dataclasses import dataclass, replace
from math import pi

import numpy as np

from stages.errors import UserInputError
from stages.physics import units
from stages.physics.harmonics import sylm

DEFAULT_F_CUT = 0.25  # default omega0 as a fraction of the spectral peak (stages.analyze.gw_report)
TAPER = 0.1  # fraction of the series inside the Tukey window's cosine tapers (both ends)
PAD = 4  # zero padding to this multiple of the length (rounded up to a power of two)
OMEGA0_SPREAD = 0.3  # omega0 is varied by this fraction either way for its error estimate
RELIABLE = 0.1  # frequencies are read where the amplitude is at least this fraction of its max
UNIFORM_TOL = 1e-9  # relative spread of the sample spacing still taken as uniform
KINDS = {"psi4": "1/Msun", "news": "1", "strain": "Msun"}  # units of r X for each kind
_ORDER = {"psi4": 0, "news": 1, "strain": 2}  # time integrations of psi4 that give the kind


# --- radii and retarded time ---------------------------------------------------------------
def areal_radius(r, mass):
    """R = r (1 + M/2r)^2: the areal radius of an isotropic-coordinate sphere of radius r
    around a mass M (Schwarzschild far field)."""
    return r * (1.0 + mass / (2.0 * r)) ** 2


def tortoise(R, mass):
    """r_* = R + 2M ln(R/2M - 1) (Schwarzschild); R where M = 0."""
    if mass <= 0.0:
        return R
    return R + 2.0 * mass * np.log(R / (2.0 * mass) - 1.0)


# --- uniform sampling ----------------------------------------------------------------------
def is_uniform(t):
    d = np.diff(t)
    return d.size > 0 and float(np.ptp(d)) <= UNIFORM_TOL * float(np.mean(d))


def uniform(t, values):
    """(t, values) on a uniform grid of as many samples: as given where the spacing already is
    uniform, else resampled by a cubic spline (complex values are splined as such)."""
    t = np.asarray(t, dtype=np.float64)
    if is_uniform(t):
        return t, np.asarray(values)
    from scipy.interpolate import CubicSpline

    tu = np.linspace(t[0], t[-1], t.size)
    return tu, CubicSpline(t, values)(tu)


# --- fixed-frequency integration -----------------------------------------------------------
def integration_factor(omega, omega0):
    """The Fourier factor of one fixed-frequency integration, 1/(i sgn(omega) max(|omega|,
    omega0)) (Reisswig & Pollney 2011); 0 at omega = 0 (the integration constant)."""
    return np.sign(omega) / (1j * np.maximum(np.abs(omega), omega0))


def check_span(t, omega0, what="the series"):
    """Refuse a cut-off whose period does not fit twice into the series (GW.md C.6)."""
    span = float(t[-1] - t[0])
    if not omega0 > 0.0:
        raise UserInputError(f"the cut-off frequency omega0 must be positive (got {omega0:g})")
    if span < 2.0 * (2.0 * pi / omega0):
        raise UserInputError(
            f"{what} spans {span:.6g} Msun, shorter than two periods (2 x 2 pi/omega0 = "
            f"{4.0 * pi / omega0:.6g} Msun) of the cut-off omega0 = {omega0:.4g}/Msun; raise "
            f"omega0 to at least {4.0 * pi / span:.4g}/Msun or use a longer run")


def apply_integrals(t, values, omega0, coefficients, taper=TAPER, pad=PAD):
    """sum_k c_k J^k [values] on a uniform grid, J one fixed-frequency integration (c_0 the
    identity): (t, result). One FFT of the tapered, zero-padded series, one product, one
    inverse FFT, so that Nakano's extrapolation and the integrations to h are done together.
    Whether omega0 suits the series is the caller's check (check_span): the omega0 +- 30 %
    variants of the error estimate may lie beyond it."""
    from scipy.signal.windows import tukey

    t, x = uniform(t, values)
    n = t.size
    dt = (t[-1] - t[0]) / (n - 1)
    nfft = 1 << int(np.ceil(np.log2(pad * n)))
    spec = np.fft.fft(x * tukey(n, taper), nfft)
    factor = integration_factor(2.0 * pi * np.fft.fftfreq(nfft, dt), omega0)
    operator = sum(c * factor**k for k, c in enumerate(coefficients))
    return t, np.fft.ifft(spec * operator)[:n]


def interior(t, taper=TAPER):
    """The samples outside the window's tapers, where integrated results are trustworthy."""
    n = t.size
    edge = int(np.ceil(0.5 * taper * (n - 1)))
    keep = np.zeros(n, dtype=bool)
    keep[edge:n - edge] = True
    return keep


def omega0_error(mode, make, taper=TAPER):
    """The largest change of `mode` (outside the tapers) when its cut-off mode.omega0 moves by
    +-OMEGA0_SPREAD, `make(omega0)` remaking it: the error estimate of the choice of omega0
    (GW.md C.6), in the units of the mode."""
    keep = interior(mode.t, taper)
    error = 0.0
    for f in (1.0 - OMEGA0_SPREAD, 1.0 + OMEGA0_SPREAD):
        other = make(f * mode.omega0)
        error = max(error, float(np.max(np.abs(other.values - mode.values)[keep])))
    return error


# --- one multipole mode --------------------------------------------------------------------
@dataclass(frozen=True)
class Mode:
    """r X^{lm} of one multipole (l, m): `values` (complex) at times `t` (code units, Msun;
    the retarded time u when `retarded`), `kind` psi4, news or strain, extracted at coordinate
    radius `radius` (inf: at null infinity). `omega0` is the cut-off of the fixed-frequency
    integrations that made it (None: none)."""

    l: int
    m: int
    t: np.ndarray
    values: np.ndarray
    kind: str = "strain"
    radius: float = np.inf
    retarded: bool = False
    omega0: float | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown mode kind {self.kind!r}; use one of {', '.join(KINDS)}")
        t = np.asarray(self.t, dtype=np.float64)
        values = np.asarray(self.values, dtype=np.complex128)
        if t.ndim != 1 or t.shape != values.shape or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("a mode needs increasing times and one value per time")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", values)

    @property
    def units(self):
        """Units of `values` (r X in code units, G = c = Msun = 1)."""
        return KINDS[self.kind]

    @property
    def label(self):
        return f"({self.l},{self.m})"

    @property
    def amplitude(self):
        return np.abs(self.values)

    @property
    def phase(self):
        """Unwrapped arg(r X), radians."""
        return np.unwrap(np.angle(self.values))

    @property
    def frequency(self):
        """Instantaneous angular frequency omega = -d phase/dt (1/Msun; module docstring)."""
        return -np.gradient(self.phase, self.t)

    def peak(self):
        """(time, amplitude) of the largest |r X|."""
        i = int(np.argmax(self.amplitude))
        return float(self.t[i]), float(self.amplitude[i])

    def reliable(self):
        """Samples whose amplitude is at least RELIABLE of the peak: where the phase means
        something (elsewhere noise and the zeros of real modes make it jump); none for a
        mode of zeros."""
        a = self.amplitude
        return (a >= RELIABLE * a.max()) & (a > 0.0)

    @property
    def is_real_like(self):
        """Whether values = e^{i a} x(t) with x real (|sum X^2| >= 0.9 sum |X|^2), like the m = 0
        modes of an equatorially symmetric source: the phase of such a mode jumps by pi at
        every zero, so it has a spectral peak but no instantaneous frequency."""
        x = self.values
        total = float(np.sum(np.abs(x) ** 2))
        return total > 0.0 and abs(complex(np.sum(x * x))) >= 0.9 * total

    def frequency_extreme(self):
        """(time, omega) of the largest |omega| among the reliable samples."""
        omega, ok = self.frequency, self.reliable()
        i = int(np.flatnonzero(ok)[np.argmax(np.abs(omega[ok]))])
        return float(self.t[i]), float(omega[i])

    def spectral_peak(self, pad=8):
        """Angular frequency (1/Msun, signed as `frequency`) of the highest peak of |FFT| of the
        Hann-windowed, zero-padded series, refined by a parabola through the log amplitude. A
        real series (an m = 0 mode of a symmetric source) has an even spectrum: its peak at
        omega > 0 is returned. NaN for a series of zeros."""
        from scipy.signal.windows import hann

        from stages.analyze.modes import _vertex

        t, x = uniform(self.t, self.values)
        n = t.size
        dt = (t[-1] - t[0]) / (n - 1)
        nfft = 1 << int(np.ceil(np.log2(pad * n)))
        amp = np.fft.fftshift(np.abs(np.fft.fft(x * hann(n, sym=True), nfft)))
        omega = -2.0 * pi * np.fft.fftshift(np.fft.fftfreq(nfft, dt))
        top = amp.max()
        if top == 0.0:
            return float("nan")
        i = int(np.argmax(np.where(omega > 0.0, amp, 0.0)))
        if amp[i] < (1.0 - 1e-9) * top:
            i = int(np.argmax(amp))
        step, _ = _vertex(np.log(np.maximum(amp, 1e-300 * top)), i, 3)
        return float(omega[i] + step * (omega[1] - omega[0]))

    def derivative(self):
        """d(r X)/dt by second-order differences (non-uniform steps allowed): strain -> news,
        for modes that were not integrated (the quadrupole formula)."""
        kinds = {"strain": "news", "news": "psi4"}
        if self.kind not in kinds:
            raise ValueError(f"no kind is the derivative of {self.kind}")
        return replace(self, values=np.gradient(self.values, self.t), kind=kinds[self.kind])

    def integrated(self, omega0, kind="strain", coefficients=(1.0,)):
        """The mode integrated to `kind` by fixed-frequency integration with cut-off omega0,
        after the operator sum_k c_k J^k (`coefficients`; the identity by default). The time
        grid becomes uniform."""
        order = _ORDER[kind] - _ORDER[self.kind]
        if order < 0:
            raise ValueError(f"{self.kind} cannot be integrated to {kind}")
        t, y = apply_integrals(self.t, self.values, omega0, np.r_[np.zeros(order), coefficients])
        return replace(self, t=t, values=y, kind=kind, omega0=float(omega0))


def psi4_mode(l, m, t, psi4, radius, mass):
    """The Mode r psi4^{lm} at retarded time of psi4^{lm}(t) (not multiplied by r) extracted on
    the sphere of coordinate radius `radius` around mass M: r is the areal radius there."""
    R = areal_radius(radius, mass)
    return Mode(l, m, np.asarray(t) - tortoise(R, mass), R * np.asarray(psi4), "psi4",
                radius=float(radius), retarded=True)


def khz(omega):
    """Angular frequency (1/Msun) -> frequency in kHz (sign kept)."""
    return units.frequency_code_to_khz(omega)


# --- extrapolation -------------------------------------------------------------------------
def nakano_coefficients(l, R, mass):
    """c_0, c_1, c_2 of Nakano et al. 2015 eq. 29 as an operator sum_k c_k J^k on r psi4."""
    a = (l - 1) * (l + 2)
    pre = 1.0 - 2.0 * mass / R
    return pre * np.array([1.0, -a / (2.0 * R), a * (l * l + l - 4) / (8.0 * R * R)])


def nakano(mode, mass, omega0, kind="strain"):
    """The psi4 mode of a finite radius (psi4_mode) extrapolated to null infinity by Nakano's
    formula and integrated to `kind` (psi4, news or strain), all with cut-off omega0."""
    if mode.kind != "psi4" or not np.isfinite(mode.radius):
        raise ValueError("Nakano's extrapolation takes r psi4 at a finite radius")
    R = areal_radius(mode.radius, mass)
    out = mode.integrated(omega0, kind, nakano_coefficients(mode.l, R, mass))
    return replace(out, radius=np.inf)


def common_times(modes):
    """The samples of the outermost mode inside the span all modes cover."""
    lo = max(md.t[0] for md in modes)
    hi = min(md.t[-1] for md in modes)
    ref = max(modes, key=lambda md: md.radius).t
    t = ref[(ref >= lo) & (ref <= hi)]
    if t.size < 2:
        raise UserInputError("the radii share no common span of retarded time")
    return t


def resampled(mode, t):
    """The mode at times t (within its span) by a cubic spline."""
    from scipy.interpolate import CubicSpline

    return replace(mode, t=t, values=CubicSpline(mode.t, mode.values)(t))


def radius_spread(mode, others):
    """The largest |difference| between `mode` and each of `others` (the same method at other
    radii; retarded times) on the samples of `mode` outside its tapers that they cover: the
    error estimate of an extrapolation (GW.md C.7)."""
    keep = interior(mode.t)
    t, values = mode.t[keep], mode.values[keep]
    spread = 0.0
    for other in others:
        inside = (t >= other.t[0]) & (t <= other.t[-1])
        if inside.any():
            diff = resampled(other, t[inside]).values - values[inside]
            spread = max(spread, float(np.max(np.abs(diff))))
    return spread


def _fit_limit(inv_R, Y, order):
    """a_0 of the least-squares fit sum_{n<=order} a_n (1/R)^n to Y (radius, time)."""
    A = np.vander(inv_R, order + 1, increasing=True)
    return np.linalg.lstsq(A, Y, rcond=None)[0][0]


def polynomial_extrapolate(modes, mass, order=None):
    """The limit R -> infinity of one (l, m) mode given at several radii (same kind, retarded
    times): a fit in 1/R at each common retarded time (module docstring). order defaults to
    min(number of radii - 1, 2). Returns (Mode, error), error the largest
    |a_0(order) - a_0(order - 1)|, the estimate of the truncation of the series."""
    radii = np.array([md.radius for md in modes])
    if radii.size < 3 or radii.max() < 2.0 * radii.min():
        raise UserInputError(f"polynomial extrapolation needs at least 3 radii spanning a "
                             f"factor 2; the data have {', '.join(f'{r:g}' for r in radii)}")
    order = min(radii.size - 1, 2) if order is None else int(order)
    if not 1 <= order < radii.size:
        raise UserInputError(f"the extrapolation order must be 1 to {radii.size - 1} for "
                             f"{radii.size} radii (got {order})")
    t = common_times(modes)
    Y = np.array([resampled(md, t).values for md in modes])
    inv_R = 1.0 / areal_radius(radii, mass)
    limit = _fit_limit(inv_R, Y, order)
    error = float(np.max(np.abs(limit - _fit_limit(inv_R, Y, order - 1))))
    out = max(modes, key=lambda md: md.radius)
    return replace(out, t=t, values=limit, radius=np.inf), error


# --- what an observer sees -----------------------------------------------------------------
def polarisations(modes, theta=0.0, phi=0.0):
    """(t, r h+, r hx) from r h+ - i r hx = sum_lm r h^{lm} -2Y_lm(theta, phi) (GW.md C.3) of
    strain modes on one time grid, for an observer in the direction (theta, phi)."""
    t = modes[0].t
    if any(md.t.shape != t.shape or not np.array_equal(md.t, t) for md in modes):
        raise ValueError("the modes of a polarisation sum must share their times")
    total = sum(md.values * complex(sylm(-2, md.l, md.m, theta, phi)) for md in modes)
    return t, total.real, -total.imag


def radiated_power(news):
    """dE/dt = |r N^{lm}|^2 / (16 pi) (GW.md C.3; Baumgarte & Shapiro eq. 9.139), Msun per Msun
    of time (c^5/G in cgs)."""
    if news.kind != "news":
        raise ValueError("the radiated power takes the news")
    return np.abs(news.values) ** 2 / (16.0 * pi)


def radiated_energy(news):
    """int dE/dt dt over the mode's span, Msun c^2."""
    return float(np.trapezoid(radiated_power(news), news.t))
