"""Tolman-Oppenheimer-Volkoff stars: global figures and the radial profiles the later stages need.

The TOV equations are integrated in the log-enthalpy eta = ln h from the centre (eta_c) to the
surface (eta = 0), after Lindblom (1992, ApJ 398, 569). In that variable the surface is found
exactly, and with the variables below every right-hand side is smooth for a polytrope, so a
fixed-step classical RK4 converges at fourth order (a test measures it). The integration is split at
the EOS dividing densities so that no step straddles a kink of the cold curve.

State (all smooth in eta, unlike m itself, which goes as (eta_c - eta)^(3/2) at the centre):
    u   = r^2                       (r: Schwarzschild/areal radius)
    mu  = m / r^3                   (m: gravitational mass inside r)
    mub = m_b / r^3                 (m_b: baryon mass inside r, baryon rest mass = 1)
    q   = ln(rbar / r) - q_c        (rbar: isotropic radius; q_c fixed by matching at the surface)
with, from dr/d(eta) = -r (r - 2m)/(m + 4 pi r^3 P) (Lindblom 1992 eq. 7):
    du/deta   = -2 (1 - 2 mu u) / (mu + 4 pi P)
    dmu/deta  = du/deta (4 pi e - 3 mu) / (2u)                       e = rho (1 + eps)
    dmub/deta = du/deta (4 pi rho / sqrt(1 - 2 mu u) - 3 mub) / (2u)
    dq/deta   = du/deta (1/sqrt(1 - 2 mu u) - 1) / (2u)             from d ln rbar = dr/(r sqrt(1-2m/r))
The lapse needs no integration: hydrostatic equilibrium makes h alpha constant, so
alpha = sqrt(1 - 2M/R) e^(-eta) inside, and the conformal factor is psi = sqrt(r/rbar) = e^(-q/2).
Outside, Schwarzschild in isotropic coordinates: psi = 1 + M/(2 rbar),
alpha = (1 - M/(2 rbar)) / (1 + M/(2 rbar)).
"""

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq, minimize_scalar

from stages.errors import UserInputError
from stages.initial_data.lattice import stretch_to_profile
from stages.physics import eos as eosmod

FOUR_PI = 4.0 * math.pi
DEFAULT_STEPS = 2000


class TOVError(UserInputError):
    """A TOV request that has no solution; the message is one sentence for the user."""


@numba.njit(cache=True)
def _rhs(eta, y, t, rho_c, out):
    u, mu, mub = y[0], y[1], y[2]
    rho = eosmod.rho_of_log_enthalpy_cold(eta, t)
    p = eosmod.p_cold(rho, t)
    e = rho * (1.0 + eosmod.eps_cold(rho, t))
    du = -2.0 * (1.0 - 2.0 * mu * u) / (mu + FOUR_PI * p)
    out[0] = du
    if u > 0.0:
        s = 1.0 / math.sqrt(1.0 - 2.0 * mu * u)
        out[1] = du * (FOUR_PI * e - 3.0 * mu) / (2.0 * u)
        out[2] = du * (FOUR_PI * rho * s - 3.0 * mub) / (2.0 * u)
        out[3] = du * (s - 1.0) / (2.0 * u)
    else:  # centre: limits of the expressions above from the series m = 4 pi (e_c r^3/3 + e_2 r^5/5)
        drho = rho * rho * math.exp(eta) / (eosmod.gamma_cold(rho, t) * p)  # d rho/d eta on the cold curve
        out[1] = 0.8 * math.pi * math.exp(eta) * drho
        out[2] = 0.8 * math.pi * (drho + rho_c * mu * du)
        out[3] = 0.5 * mu * du


@numba.njit(cache=True)
def _integrate(eta_nodes, t, rho_c):
    """Classical RK4 over the given eta nodes (descending from eta_c to 0)."""
    n = eta_nodes.size
    y = np.empty((n, 4))
    e_c = rho_c * (1.0 + eosmod.eps_cold(rho_c, t))
    y[0, 0] = 0.0
    y[0, 1] = FOUR_PI * e_c / 3.0
    y[0, 2] = FOUR_PI * rho_c / 3.0
    y[0, 3] = 0.0
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    tmp = np.empty(4)
    for i in range(n - 1):
        eta = eta_nodes[i]
        d = eta_nodes[i + 1] - eta
        _rhs(eta, y[i], t, rho_c, k1)
        for j in range(4):
            tmp[j] = y[i, j] + 0.5 * d * k1[j]
        _rhs(eta + 0.5 * d, tmp, t, rho_c, k2)
        for j in range(4):
            tmp[j] = y[i, j] + 0.5 * d * k2[j]
        _rhs(eta + 0.5 * d, tmp, t, rho_c, k3)
        for j in range(4):
            tmp[j] = y[i, j] + d * k3[j]
        _rhs(eta + d, tmp, t, rho_c, k4)
        for j in range(4):
            y[i + 1, j] = y[i, j] + d / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return y


def _eta_nodes(eos, rho_c, n_steps):
    """eta from eta_c down to 0, with nodes on every EOS dividing density below rho_c."""
    t = eos.table
    def log_h(rho):
        return math.log1p(eosmod.eps_cold(rho, t) + eosmod.p_cold(rho, t) / rho)

    eta_c = log_h(rho_c)
    breaks = [log_h(r) for r in eos.dividing_densities if r < rho_c]
    edges = sorted({eta_c, 0.0, *breaks}, reverse=True)
    parts = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        n = max(8, int(round(n_steps * (a - b) / eta_c)))
        parts.append(np.linspace(a, b, n + 1)[:-1])
    parts.append(np.array([0.0]))
    return np.concatenate(parts)


def _check_rho_c(rho_c):
    if not (rho_c > 0.0) or not math.isfinite(rho_c):
        raise TOVError(f"the central density must be a positive number (got {rho_c})")


def _surface(y):
    u, mu, mub, q = y[-1]
    R = math.sqrt(u)
    M = mu * R**3
    Mb = mub * R**3
    rbar_s = 0.5 * (R - M + math.sqrt(R * R - 2.0 * M * R))
    return R, M, Mb, rbar_s, math.log(rbar_s / R) - q


def tov_figures(eos, rho_c, n_steps=DEFAULT_STEPS):
    """(M, M_b, R, R_iso) of the star with central rest-mass density rho_c (code units)."""
    _check_rho_c(rho_c)
    y = _integrate(_eta_nodes(eos, rho_c, n_steps), eos.table, rho_c)
    R, M, Mb, rbar_s, _ = _surface(y)
    return M, Mb, R, rbar_s


@dataclass
class TOVStar:
    """A TOV solution: global figures (code units) and the radial profile, centre to surface.

    Profile arrays (index 0 = centre, last = surface): r (areal), r_iso, rho (rest-mass density),
    eps (specific internal energy), pressure, energy_density, m, m_b, alpha, psi.
    """

    eos: eosmod.EOS
    rho_c: float
    M: float
    M_b: float
    R: float
    R_iso: float
    profile: dict = field(repr=False)

    @property
    def compactness(self):
        return self.M / self.R

    def figures(self):
        from stages.physics import units

        return {
            "eos": self.eos.name,
            "rho_c": self.rho_c,
            "rho_c_cgs": units.density_code_to_cgs(self.rho_c),
            "P_c": float(self.profile["pressure"][0]),
            "M": self.M,
            "M_b": self.M_b,
            "R": self.R,
            "R_km": units.code_to_km(self.R),
            "R_iso": self.R_iso,
            "R_iso_km": units.code_to_km(self.R_iso),
            "compactness": self.compactness,
            "alpha_c": float(self.profile["alpha"][0]),
            "psi_c": float(self.profile["psi"][0]),
        }

    # --- file records (stages/io moves them to and from disk) ------------------------------
    def record(self):
        scalars = {k: getattr(self, k) for k in ("rho_c", "M", "M_b", "R", "R_iso", "compactness")}
        return {"eos": self.eos.to_attrs(), "tov": scalars, "profile": self.profile}

    @classmethod
    def from_record(cls, record):
        tov = record["tov"]
        return cls(eos=eosmod.eos_from_attrs(record["eos"]), rho_c=tov["rho_c"], M=tov["M"],
                   M_b=tov["M_b"], R=tov["R"], R_iso=tov["R_iso"], profile=record["profile"])

    # --- evaluation at isotropic radius, inside and outside ---------------------------------
    def _splines(self):
        if not hasattr(self, "_spl"):
            x = self.profile["r_iso"] ** 2  # profiles are even in rbar: spline in rbar^2
            self._spl = {k: CubicSpline(x, self.profile[k])
                         for k in ("rho", "eps", "pressure", "alpha", "psi", "m", "m_b", "r")}
        return self._spl

    def at_isotropic_radius(self, rbar, quantity):
        """Evaluate a profile quantity at isotropic radii rbar (exterior: vacuum Schwarzschild)."""
        rbar = np.asarray(rbar, dtype=np.float64)
        inside = rbar < self.R_iso
        out = np.empty_like(rbar)
        spl = self._splines()[quantity]
        out[inside] = spl(rbar[inside] ** 2)
        ro = np.maximum(rbar[~inside], 1e-300)
        half = self.M / (2.0 * ro)
        exterior = {
            "rho": 0.0 * ro, "eps": 0.0 * ro, "pressure": 0.0 * ro, "m": 0.0 * ro + self.M,
            "m_b": 0.0 * ro + self.M_b,
            "alpha": (1.0 - half) / (1.0 + half), "psi": 1.0 + half, "r": ro * (1.0 + half) ** 2,
        }[quantity]
        out[~inside] = exterior
        if quantity in ("rho", "pressure"):
            np.maximum(out, 0.0, out=out)  # the spline may undershoot in the last cell
        return out


def solve_tov(eos, rho_c, n_steps=DEFAULT_STEPS):
    """Solve the TOV equations for central rest-mass density rho_c (code units)."""
    _check_rho_c(rho_c)
    eta = _eta_nodes(eos, rho_c, n_steps)
    y = _integrate(eta, eos.table, rho_c)
    R, M, Mb, rbar_s, q_c = _surface(y)
    t = eos.table
    u, mu, mub, q = y.T
    r = np.sqrt(u)
    rho = np.array([eosmod.rho_of_log_enthalpy_cold(x, t) for x in eta])
    rho[-1] = 0.0
    eps = eos.eps_cold(rho)
    p = eos.p_cold(rho)
    qq = q + q_c
    profile = {
        "r": r, "r_iso": r * np.exp(qq), "rho": rho, "eps": eps, "pressure": p,
        "energy_density": rho * (1.0 + eps), "m": mu * u**1.5, "m_b": mub * u**1.5,
        "alpha": math.sqrt(1.0 - 2.0 * M / R) * np.exp(-eta), "psi": np.exp(-0.5 * qq),
        "log_enthalpy": eta,
    }
    return TOVStar(eos, float(rho_c), float(M), float(Mb), float(R), float(rbar_s), profile)


class StarTarget:
    """What particles must reproduce: the computing-frame baryon density N*(rbar) = psi^6 rho of a
    static star in isotropic coordinates (sqrt(gamma) = psi^6, Theta = 1/alpha, so
    N* = sqrt(-g) Theta n = psi^6 n with unit baryon rest mass), and the enclosed baryon
    fraction M_b(<rbar)/M_b with its inverse; also the star-centred target of the APM
    (apm module doc), for which the scaled radius is rbar / R_iso."""

    centroid = np.zeros(3)

    def __init__(self, star, n_table=20001):
        self.star = star
        self.R = star.R_iso
        self.M_b = star.M_b
        r = np.linspace(0.0, self.R, n_table)
        frac = star.at_isotropic_radius(r, "m_b") / star.M_b
        frac[0], frac[-1] = 0.0, 1.0
        self._r, self._frac = r, np.maximum.accumulate(frac)

    def density(self, pos):
        r = np.linalg.norm(pos, axis=1)
        return self.star.at_isotropic_radius(r, "psi") ** 6 * self.star.at_isotropic_radius(r, "rho")

    def enclosed_fraction(self, r):
        return np.interp(r, self._r, self._frac)

    def radius_of_fraction(self, f):
        return np.interp(f, self._frac, self._r)

    def scaled_radius(self, pos):
        return np.linalg.norm(pos, axis=1) / self.R

    def scaled_fraction(self, s):
        return self.enclosed_fraction(s * self.R)

    def stretch(self, points):
        return stretch_to_profile(points, self.radius_of_fraction)


# --- sequences, maximum mass and stars of given mass ----------------------------------------
def mass_radius_sequence(eos, rho_c_values, n_steps=DEFAULT_STEPS):
    """Arrays (rho_c, M, M_b, R, R_iso) along a sequence of central densities."""
    rows = np.array([tov_figures(eos, float(rc), n_steps) for rc in rho_c_values])
    return np.asarray(rho_c_values, dtype=np.float64), rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]


# Default scan: 1.5e14 .. 1e16 g/cm^3 covers the stable branch of every preset and of the
# K=100, Gamma=2 polytrope (M_max at 3.18e-3 = 1.97e15 g/cm^3).
SCAN_RHO_MIN = 2.4e-4
SCAN_RHO_MAX = 1.6e-2


def maximum_mass(eos, rho_min=SCAN_RHO_MIN, rho_max=SCAN_RHO_MAX, n_steps=DEFAULT_STEPS):
    """(M_max, rho_c at M_max, R at M_max): coarse log scan, then Brent on log rho_c."""
    grid = np.geomspace(rho_min, rho_max, 48)
    masses = np.array([tov_figures(eos, rc, n_steps)[0] for rc in grid])
    k = int(np.argmax(masses))
    if k == len(grid) - 1:
        raise TOVError(
            f"the mass still grows at rho_c = {rho_max:g}: no maximum mass below that density")
    lo, hi = math.log(grid[max(k - 1, 0)]), math.log(grid[k + 1])
    res = minimize_scalar(lambda x: -tov_figures(eos, math.exp(x), n_steps)[0],
                          bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    rc = math.exp(res.x)
    M, _, R, _ = tov_figures(eos, rc, n_steps)
    return M, rc, R


def rho_c_for_mass(eos, mass, n_steps=DEFAULT_STEPS):
    """Central density of the stable (dM/drho_c > 0) star of gravitational mass `mass`."""
    if not (mass > 0.0) or not math.isfinite(mass):
        raise TOVError(f"the requested mass must be a positive number of Msun (got {mass})")
    m_max, rc_max, _ = maximum_mass(eos, n_steps=n_steps)
    if mass > m_max:
        raise TOVError(f"no stable star has M = {mass:g} Msun: the maximum mass of "
                       f"{eos.name} is {m_max:.5f} Msun")
    rho_lo = 1e-7
    if tov_figures(eos, rho_lo, n_steps)[0] > mass:
        raise TOVError(f"M = {mass:g} Msun is below the lightest star this solver scans")
    return brentq(lambda rc: tov_figures(eos, rc, n_steps)[0] - mass, rho_lo, rc_max,
                  xtol=1e-15, rtol=1e-13)
