"""Units: G = c = Msun = 1 inside the code; conversions happen only at the edges.

Every physical constant of the project lives here. CODATA 2018 for G and c, the IAU 2015
nominal solar mass parameter GM_sun (Resolution B3) for the mass unit, so that the length
unit is GM_sun/c^2 = 1.476625 km (METHOD.md sec. 1).
"""

import re

from stages.errors import UserInputError

# --- cgs constants -------------------------------------------------------------------------
C_CGS = 2.99792458e10  # speed of light [cm/s]
G_CGS = 6.67430e-8  # Newton's constant [cm^3 g^-1 s^-2]
GM_SUN_CGS = 1.3271244e26  # IAU 2015 nominal solar mass parameter [cm^3 s^-2]
M_SUN_CGS = GM_SUN_CGS / G_CGS  # solar mass [g]
AMU_CGS = 1.66053906660e-24  # atomic mass unit [g] (baryon rest mass when counting baryons)
AU_CGS = 1.495978707e13  # astronomical unit [cm] (IAU 2012 Resolution B2, exact)
PARSEC_CGS = AU_CGS * 648000.0 / 3.141592653589793  # parsec [cm] (IAU 2015 Resolution B2)

# --- code units in cgs ---------------------------------------------------------------------
LENGTH_CGS = GM_SUN_CGS / C_CGS**2  # [cm]      1 length unit = 1.476625 km
TIME_CGS = LENGTH_CGS / C_CGS  # [s]       1 time unit  = 4.925491e-6 s
MASS_CGS = M_SUN_CGS  # [g]
DENSITY_CGS = MASS_CGS / LENGTH_CGS**3  # [g/cm^3]  6.176e17
PRESSURE_CGS = DENSITY_CGS * C_CGS**2  # [dyn/cm^2] (also erg/cm^3)
ENERGY_CGS = MASS_CGS * C_CGS**2  # [erg]

LENGTH_KM = LENGTH_CGS / 1e5
TIME_MS = TIME_CGS * 1e3


def km_to_code(x_km):
    return x_km / LENGTH_KM


def code_to_km(x):
    return x * LENGTH_KM


def ms_to_code(t_ms):
    return t_ms / TIME_MS


def code_to_ms(t):
    return t * TIME_MS


def density_cgs_to_code(rho_cgs):
    return rho_cgs / DENSITY_CGS


def density_code_to_cgs(rho):
    return rho * DENSITY_CGS


def pressure_cgs_to_code(p_cgs):
    return p_cgs / PRESSURE_CGS


def pressure_code_to_cgs(p):
    return p * PRESSURE_CGS


def frequency_code_to_khz(omega):
    """Angular frequency in code units (rad per time unit) to kHz."""
    return omega / (2.0 * 3.141592653589793 * TIME_CGS * 1e3)


# --- LORENE's units (Debian 2016 build, Lorene/C++/Include/unites.h) -------------------------
# LORENE works in SI-based units with its own G, c and Msun. Its "Msun" in geometric units is
# L_LORENE = G msol / c^2 = 1476.5813 m, not our 1476.6250 m: a LORENE solution is converted
# with LORENE's own constants, so that G = c = M(LORENE Msun) = 1 holds exactly and LORENE's
# masses in Msun (M_ADM, M_b) are our code masses unchanged. The two Msun differ by 3e-5.
LORENE_G_SI = 6.6738e-11  # [m^3 kg^-1 s^-2]
LORENE_C_SI = 2.99792458e8  # [m/s]
LORENE_MSOL_SI = 1.9885e30  # [kg]
LORENE_RHONUC_SI = 1.66e17  # [kg/m^3] rho_nuc, also m_b n_nuc with m_b = 1.66e-27 kg
LORENE_LENGTH_M = LORENE_G_SI * LORENE_MSOL_SI / LORENE_C_SI**2  # code length [m] in LORENE's eyes
LORENE_TIME_S = LORENE_LENGTH_M / LORENE_C_SI
LORENE_DENSITY_SI = LORENE_MSOL_SI / LORENE_LENGTH_M**3  # code density [kg/m^3]


def lorene_km_to_code(x_km):
    """LORENE's km (coordinates, radii, separation) to code lengths."""
    return x_km * 1e3 / LORENE_LENGTH_M


def code_to_lorene_km(x):
    return x * LORENE_LENGTH_M / 1e3


def lorene_density_to_code(rho_si):
    """LORENE's baryon rest-mass density [kg/m^3] to code units."""
    return rho_si / LORENE_DENSITY_SI


def lorene_curvature_to_code(k_per_km):
    """LORENE's extrinsic curvature [c/km] to code units (1/length)."""
    return k_per_km * LORENE_LENGTH_M / 1e3


def lorene_omega_to_code(omega_rad_s):
    return omega_rad_s * LORENE_TIME_S


def code_to_lorene_omega(omega):
    return omega / LORENE_TIME_S


def lorene_kappa_to_K(kappa, gamma):
    """LORENE's polytropic constant kappa [rho_nuc c^2 / n_nuc^gamma] (mean particle mass m_b,
    so n / n_nuc = rho / rho_nuc) to K of P = K rho^gamma in code units."""
    return kappa * (LORENE_RHONUC_SI / LORENE_DENSITY_SI) ** (1.0 - gamma)


def K_to_lorene_kappa(K, gamma):
    return K * (LORENE_RHONUC_SI / LORENE_DENSITY_SI) ** (gamma - 1.0)


# --- quantities with units given on the command line ---------------------------------------
_DENSITY_UNITS = {
    "": 1.0,
    "code": 1.0,
    "g/cm3": 1.0 / DENSITY_CGS,
    "g/cm^3": 1.0 / DENSITY_CGS,
    "gcm-3": 1.0 / DENSITY_CGS,
    "gcm^-3": 1.0 / DENSITY_CGS,
    "kg/m3": 1e-3 / DENSITY_CGS,
    "kg/m^3": 1e-3 / DENSITY_CGS,
}
_TIME_UNITS = {"": 1.0, "code": 1.0, "m": 1.0, "ms": 1.0 / TIME_MS, "s": 1e3 / TIME_MS}
_LENGTH_UNITS = {"": 1.0, "code": 1.0, "km": 1.0 / LENGTH_KM, "cm": 1.0 / LENGTH_CGS,
                 "pc": PARSEC_CGS / LENGTH_CGS, "kpc": 1e3 * PARSEC_CGS / LENGTH_CGS,
                 "Mpc": 1e6 * PARSEC_CGS / LENGTH_CGS}

_ANGULAR_FREQUENCY_UNITS = {"": 1.0, "code": 1.0, "1/M": 1.0, "kHz": 2.0 * 3.141592653589793 * TIME_MS,
                            "Hz": 2.0 * 3.141592653589793 * TIME_MS * 1e-3}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


def _parse(text, table, what):
    match = _QUANTITY.match(str(text))
    if not match:
        raise UserInputError(f"cannot read {what} '{text}': expected a number with an optional unit")
    value, unit = match.groups()
    key = unit.replace(" ", "").replace("*", "")
    if key not in table:
        known = ", ".join(k for k in table if k)
        raise UserInputError(f"unknown {what} unit '{unit}' in '{text}'; use one of: {known}")
    return float(value) * table[key]


def parse_density(text):
    """'1.28e-3' (code units) or '7.9e14 g/cm3' -> code units."""
    return _parse(text, _DENSITY_UNITS, "density")


def parse_time(text):
    """'1000' (code units, i.e. Msun) or '5 ms' -> code units."""
    return _parse(text, _TIME_UNITS, "time")


def parse_angular_frequency(text):
    """'0.05' (rad per code time unit, i.e. per Msun) or '0.4 kHz' (a cyclic frequency f, so
    omega = 2 pi f) -> angular frequency in code units."""
    return _parse(text, _ANGULAR_FREQUENCY_UNITS, "frequency")


def parse_length(text):
    """'60' (code units), '88.6 km' or '40 Mpc' (a source distance) -> code units."""
    return _parse(text, _LENGTH_UNITS, "length")
