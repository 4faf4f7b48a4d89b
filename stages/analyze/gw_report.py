"""The gravitational-wave analysis of a run: the strain modes at null infinity, what an observer
sees, radiated energy, frequencies, and error estimates (sphincs-analyze gw).

Two sources:
  * psi4 (bssn runs with a [gw] table): each mode r psi4^{lm} at retarded time is extrapolated
    and integrated to r h^{lm} by one fixed-frequency operator (stages.analyze.waveform):
    'nakano' (default) at the chosen radius (default: the outermost), 'polynomial' over all
    radii, or 'none' (r h at the chosen radius). Errors: `omega0_error`, the change of r h for
    omega0 +- 30 %, and `extrapolation_error`, the largest difference from the same method at
    the other radii ('nakano', 'none'; GW.md C.7) or between fits of two orders
    ('polynomial'); both relative to the mode's peak |r h|.
  * quadrupole (particle runs with "quadrupole" in output.diagnostics): r h^{2m} from the
    recorded d2I_ij/dt2 (stages.physics.quadrupole), at coordinate time, no integration.
  * lvk (an LVK NR-injection file, ours or another code's: stages.analyze.lvk): the strain
    modes it holds, r h = amp M e^{i phase} at u = X M with M its mass unit (or --mass).

The default cut-off is omega0 = f_cut |omega_peak| with omega_peak the spectral peak of the
mode's r psi4 at the analysed radius and f_cut = DEFAULT_F_CUT: below the lowest frequency of
a chirp that sweeps up to 4x in frequency, and well below a burst's ringing frequency (GW.md
C.6); where the span is short it is raised to 4 pi/T (two periods must fit). For an inspiral
pass --omega0 ~ (0.5-0.8) |m| Omega_orb(t0); omega0_error tells when the choice matters.
"""

from dataclasses import dataclass
from math import pi

import numpy as np

from stages.analyze import waveform as wf
from stages.analyze.waveform import DEFAULT_F_CUT
from stages.errors import UserInputError
from stages.io.gw_file import read_psi4, read_quadrupole
from stages.physics import units
from stages.physics.harmonics import modes_list
from stages.physics.quadrupole import strain_modes

EXTRAPOLATIONS = ("nakano", "polynomial", "none")
SOURCES = ("psi4", "quadrupole", "lvk")
MIN_SAMPLES = 8  # fewer psi4 samples than this make no waveform
RADIUS_TOL = 1e-6  # relative: a requested radius matches a recorded one within this


@dataclass
class GWResult:
    """What the analysis found: the JSON report, the strain (and news) modes on one time grid,
    r h+ and r hx of the observer, and the attributes of the strain file."""

    report: dict
    strain: list
    news: list
    t: np.ndarray
    h_plus: np.ndarray
    h_cross: np.ndarray
    attrs: dict
    at_distance: tuple | None = None  # (h+, hx) at the distance asked for, dimensionless

    @property
    def time_label(self):
        return "u = t - r_* [Msun]" if self.strain[0].retarded else "t [Msun]"


def _select_modes(available, wanted, what):
    if wanted is None:
        return list(available)
    missing = [lm for lm in wanted if lm not in available]
    if missing:
        have = ", ".join(f"{l},{m}" for l, m in available)
        raise UserInputError(f"mode {missing[0][0]},{missing[0][1]} is not in {what}; it has "
                             f"{have}")
    return list(wanted)


def _radius_index(radii, radius):
    """Index of the recorded radius `radius` (default: the outermost)."""
    if radius is None:
        return int(np.argmax(radii))
    hit = np.flatnonzero(np.abs(radii - radius) <= RADIUS_TOL * np.abs(radii))
    if hit.size == 0:
        raise UserInputError(f"no psi4 was recorded at radius {radius:g}; the radii are "
                             f"{', '.join(f'{r:g}' for r in radii)}")
    return int(hit[0])


def default_omega0(mode, f_cut):
    """f_cut |spectral peak| of an r psi4 mode, at least the 4 pi/T two periods need."""
    floor = 4.0 * pi / float(mode.t[-1] - mode.t[0])
    peak = abs(mode.spectral_peak())
    return max(f_cut * peak, floor) if np.isfinite(peak) else floor


# --- psi4 ----------------------------------------------------------------------------------
def _at_infinity(method, radius_modes, k, mass, omega0, kind):
    """The mode at null infinity of the per-radius r psi4 `radius_modes` (index k the chosen
    radius), integrated to `kind`: (Mode, extrapolation error in the mode's units)."""
    if method == "polynomial":
        return wf.polynomial_extrapolate([md.integrated(omega0, kind) for md in radius_modes],
                                         mass)

    def one(md):
        if method == "nakano":
            return wf.nakano(md, mass, omega0, kind)
        return md.integrated(omega0, kind)

    chosen = one(radius_modes[k])
    others = [one(md) for j, md in enumerate(radius_modes) if j != k]
    return chosen, wf.radius_spread(chosen, others) if others else None


def _psi4_modes(run_dir, method, radius, omega0, f_cut, wanted, mass):
    data = read_psi4(run_dir)
    if method not in EXTRAPOLATIONS:
        raise UserInputError(f"unknown extrapolation '{method}'; use {', '.join(EXTRAPOLATIONS)}")
    if method == "polynomial" and radius is not None:
        raise UserInputError("--radius picks the radius of 'nakano' or 'none'; 'polynomial' "
                             "extrapolation uses every radius")
    if data.t.size < MIN_SAMPLES:
        raise UserInputError(f"{run_dir} holds {data.t.size} psi4 samples, fewer than the "
                             f"{MIN_SAMPLES} a strain needs; run longer")
    mass, mass_source = _mass(mass, data.adm_mass)
    k = _radius_index(data.radii, radius)
    strain, news, rows = [], [], []
    for lm in _select_modes(data.modes, wanted, f"{run_dir}'s psi4 data"):
        j = data.modes.index(lm)
        per_radius = [wf.psi4_mode(*lm, data.t, data.values[:, i, j], r, mass)
                      for i, r in enumerate(data.radii)]
        w0 = omega0 if omega0 is not None else default_omega0(per_radius[k], f_cut)
        wf.check_span(per_radius[k].t, w0, f"the psi4 mode {lm[0]},{lm[1]} of {run_dir}")
        h, extrapolation_error = _at_infinity(method, per_radius, k, mass, w0, "strain")
        omega0_err = wf.omega0_error(
            h, lambda w, pr=per_radius: _at_infinity(method, pr, k, mass, w, "strain")[0])
        strain.append(h)
        news.append(_at_infinity(method, per_radius, k, mass, w0, "news")[0])
        rows.append({"omega0": w0, "omega0_error": omega0_err,
                     "extrapolation_error": extrapolation_error})
    info = {"source": "psi4", "extrapolation": method, "tetrad": data.tetrad,
            "psi4_convention": data.convention, "radii": data.radii,
            "radius": None if method == "polynomial" else float(data.radii[k]),
            "mass": mass, "mass_source": mass_source}
    return strain, news, rows, info


def _mass(mass, adm_mass):
    if mass is not None:
        return float(mass), "--mass"
    if adm_mass is not None:
        return adm_mass, "adm_mass of the psi4 data"
    return 0.0, "none (flat background: R = r, r_* = r)"


# --- quadrupole ----------------------------------------------------------------------------
def _quadrupole_modes(run_dir, wanted, mass):
    t, iddot = read_quadrupole(run_dir)
    modes = modes_list(2)
    values = strain_modes(iddot)
    strain = [wf.Mode(l, m, t, values[:, modes.index((l, m))], "strain")
              for l, m in _select_modes(modes, wanted, "the quadrupole formula (l = 2 only)")]
    rows = [{"omega0": None, "omega0_error": None, "extrapolation_error": None}
            for _ in strain]
    info = {"source": "quadrupole", "extrapolation": "none (quadrupole formula)",
            "mass": 0.0 if mass is None else float(mass),
            "mass_source": "--mass" if mass is not None else "none"}
    return strain, [h.derivative() for h in strain], rows, info


# --- an LVK file --------------------------------------------------------------------------
def _lvk_modes(path, wanted, mass):
    from stages.analyze.lvk import modes_from_lvk
    from stages.io.lvk_file import read_lvk

    record = read_lvk(path)
    available, mass, mass_source = modes_from_lvk(record, mass)
    by_mode = {(h.l, h.m): h for h in available}
    strain = [by_mode[lm] for lm in _select_modes(list(by_mode), wanted, str(path))]
    rows = [{"omega0": None, "omega0_error": None, "extrapolation_error": None}
            for _ in strain]
    info = {"source": "lvk", "extrapolation": "as written in the file",
            "lvk_name": record.attrs.get("name"), "mass": mass, "mass_source": mass_source}
    return strain, [h.derivative() for h in strain], rows, info


# --- the report ----------------------------------------------------------------------------
def _frequencies(omega, mass):
    out = {"omega": omega, "f_kHz": wf.khz(omega)}
    if mass > 0.0:
        out["M_omega"] = mass * omega
    return out


def mode_summary(h, news, mass, errors):
    """The figures of one strain mode (report of sphincs-analyze gw)."""
    t_peak, amp = h.peak()
    row = {"l": h.l, "m": h.m, "amplitude_max": amp, "t_amplitude_max": None,
           "t_amplitude_max_ms": None, "energy": wf.radiated_energy(news)}
    if amp > 0.0:  # a mode of zeros (not excited, or excluded by symmetry) has no time or frequency
        row |= {"t_amplitude_max": t_peak, "t_amplitude_max_ms": units.code_to_ms(t_peak),
                "spectral_peak": _frequencies(h.spectral_peak(), mass)}
    if amp > 0.0 and not h.is_real_like:
        i = int(np.argmax(h.amplitude))
        t_ext, omega_ext = h.frequency_extreme()
        row |= {"at_amplitude_max": _frequencies(float(h.frequency[i]), mass),
                "instantaneous_max": {"t": t_ext, **_frequencies(omega_ext, mass)}}
    for key in ("omega0_error", "extrapolation_error"):
        err = errors[key]
        row[key] = None if err is None or amp == 0.0 else err / amp
    row["omega0"] = errors["omega0"]
    return row


def gw_analysis(run_dir, source="psi4", extrapolate=None, radius=None, omega0=None,
                f_cut=DEFAULT_F_CUT, theta=0.0, phi=0.0, modes=None, mass=None, distance=None):
    """The whole analysis (module docstring) as a GWResult. distance (code units) adds the
    strain at that distance; theta, phi (radians) place the observer (default: the z axis)."""
    if source not in SOURCES:
        raise UserInputError(f"unknown source '{source}'; use {', '.join(SOURCES)}")
    if source == "psi4":
        strain, news, errors, info = _psi4_modes(run_dir, extrapolate or "nakano", radius,
                                                 omega0, f_cut, modes, mass)
    else:
        given = [n for n, v in (("--extrapolate", extrapolate), ("--radius", radius),
                                ("--omega0", omega0)) if v is not None]
        if given:
            what = "the quadrupole formula" if source == "quadrupole" else "an LVK file"
            raise UserInputError(f"{given[0]} applies to psi4; {what} gives the strain directly")
        read = _quadrupole_modes if source == "quadrupole" else _lvk_modes
        strain, news, errors, info = read(run_dir, modes, mass)
    t, hp, hc = wf.polarisations(strain, theta, phi)
    rows = [mode_summary(h, n, info["mass"], e) for h, n, e in zip(strain, news, errors,
                                                                   strict=True)]
    amp = np.hypot(hp, hc)
    i = int(np.argmax(amp))
    observer = {"theta": theta, "phi": phi, "h_plus_max": float(np.max(np.abs(hp))),
                "h_cross_max": float(np.max(np.abs(hc))), "amplitude_max": float(amp[i]),
                "t_amplitude_max": float(t[i]) if amp[i] > 0.0 else None}
    at_distance = None
    if distance is not None:
        at_distance = (hp / distance, hc / distance)
        observer |= {"distance_Mpc": distance * units.LENGTH_CGS / (1e6 * units.PARSEC_CGS),
                     "amplitude_max_at_distance": float(amp[i] / distance)}
    report = {**info, "time": "retarded u = t - r_*" if strain[0].retarded else "coordinate t",
              "units": "r h in Msun (G = c = 1; 1 Msun = 1.476625 km), times in Msun, omega "
                       "in rad/Msun, energy in Msun c^2",
              "modes": rows, "energy_total": float(sum(r["energy"] for r in rows)),
              "observer": observer}
    attrs = _strain_attrs(report, theta, phi, distance)
    return GWResult(report, strain, news, t, hp, hc, attrs, at_distance)


def _strain_attrs(report, theta, phi, distance):
    omega0 = [r["omega0"] for r in report["modes"]]
    attrs = {
        "source": report["source"], "extrapolation": report["extrapolation"],
        "time_coordinate": report["time"], "mass": report["mass"],
        "mode_normalisation": "h^{lm} = oint (h+ - i hx) conj(-2Y_lm) dOmega, LAL -2Y_lm",
        "h_plus_convention": "r(h+ - i hx) = sum r h^{lm} -2Y_lm(theta, phi); h+, hx in the "
                             "basis (theta_hat, phi_hat); psi4 = d2/dt2 (h+ - i hx)",
        "distance_scaling": "strain_*, h_plus, h_cross are r h in Msun (code units); divide by "
                            "the distance in Msun for h",
        "observer_theta": theta, "observer_phi": phi,
        "omega0": "none" if omega0[0] is None else ", ".join(f"{w:.6g}" for w in omega0),
    }
    if distance is not None:
        attrs["distance"] = distance
    return attrs
