"""The strain modes of a run in the LVK numerical-relativity injection format, and back (Schmidt,
Harry & Pfeiffer 2017, arXiv:1703.01076; what lalsimulation reads: GW.md C.8).

What the format measures in units of the total mass M: time X = u/M, amplitude r|h^{lm}|/M.
lalsimulation rebuilds h^{lm} = amp e^{i phase} M/D at t = X M from natural cubic splines
through (X, amp) and (X, phase) and sums h+ - i hx = sum h^{lm} -2Y_lm(inclination,
pi/2 - phiRef) in its own frame (LALSimIMRNRWaveforms.c); with LNhat = z and nhat = x, the
frame of our modes, that is our observer at theta = inclination, phi = pi/2 - phiRef.

Choices (the README's LVK section says why):
  * M is the run's mass (its ADM mass or --mass); a run without one (Teukolsky's wave on a
    flat background) is written with the code's unit, M = 1 Msun.
  * The modes are written at every sample, undecimated (a few thousand per mode), and only
    outside the fixed-frequency integration's tapers, where the strain is trustworthy.
  * The phase is unwrapped with period pi, so a mode that passes through zero (the real m = 0
    mode of Teukolsky's wave) flips the sign of its amplitude instead of jumping by pi in
    phase, which no cubic spline could follow; h = amp e^{i phase} holds either way.
  * Omega-vs-time is the orbital frequency omega^{22}/2 of the (2,2) mode over its inspiral:
    from its first reliable sample while it rises strictly (lalsimulation splines t(Omega)).
    Data without an inspiral (a collapse, a wave, a rigid rotation) have no orbit: the group
    then says that every frequency above the data's floor (the integration's cut-off omega0,
    else one cycle over the record) is present from the first sample on.
  * f_lower_at_1MSUN is the GW frequency 2 Omega/2 pi of the first Omega sample for M = 1 Msun.
  * Nothing the code does not measure is made up: spins are 0 (not measured for stars), the
    eccentricity and mean anomaly -1 (unknown), and the *-vs-time groups of spins, positions
    and LNhat are absent, so lalsimulation must be called with fRef = 0.
"""

from math import pi

import numpy as np

from stages.analyze import waveform as wf
from stages.errors import UserInputError
from stages.io.lvk_file import LVKRecord
from stages.physics import units

FORMAT = 2
MIN_OMEGA_SAMPLES = 3  # GSL's natural cubic spline needs three points
MTSUN_S = units.TIME_CGS  # G Msun / c^3 in seconds, LAL's MTSUN_SI to 1e-9


def polar(values):
    """(amplitude, phase) with values = amplitude e^{i phase}, the phase unwrapped with period
    pi (module docstring), so the amplitude is signed and both are smooth through zeros. A sample
    that is exactly zero, whose angle is undefined, keeps the phase of the last one that is not
    (the first one, before it); a mode of zeros has phase 0."""
    n = values.size
    nonzero = np.flatnonzero(values != 0.0)
    if nonzero.size == 0:
        return np.zeros(n), np.zeros(n)
    last = np.maximum.accumulate(np.where(values != 0.0, np.arange(n), nonzero[0]))
    phase = np.unwrap(np.angle(values[last]), period=pi)
    return (values * np.exp(-1j * phase)).real, phase


def _orbital_frequency(h22, mass, floor):
    """(X, Y) of Omega-vs-time in units of M (module docstring)."""
    t, omega, reliable = h22.t, 0.5 * h22.frequency * mass, h22.reliable()
    first = np.flatnonzero(reliable)
    if first.size:
        s = first[0]
        rising = reliable[s + 1:] & (np.diff(omega[s:]) > 0.0)
        stop = s + 1 + (rising.size if rising.all() else int(np.argmin(rising)))
        if stop - s >= MIN_OMEGA_SAMPLES:
            return t[s:stop] / mass, omega[s:stop]
    nyquist = pi / float(np.mean(np.diff(t)))
    y = 0.5 * mass * np.geomspace(floor, nyquist, MIN_OMEGA_SAMPLES)
    return np.full(MIN_OMEGA_SAMPLES, t[0] / mass), y


def lvk_record(result, mass_ratio=1.0, name="sphincs run", objects=("NS", "NS")):
    """The LVKRecord of a GWResult (stages.analyze.gw_report): its strain modes at null
    infinity, with mass ratio m1/m2 >= 1 and the kinds of the file's two objects."""
    if not mass_ratio >= 1.0:
        raise UserInputError(f"the mass ratio m1/m2 must be at least 1 (got {mass_ratio:g})")
    modes = {(h.l, h.m): h for h in result.strain}
    if (2, 2) not in modes:
        raise UserInputError("the LVK format needs the (2,2) mode (lalsimulation takes the time "
                             "range from it); include it in --modes")
    mass = result.report["mass"] if result.report["mass"] > 0.0 else 1.0
    t = result.t
    keep = wf.interior(t) if result.strain[0].omega0 is not None else np.ones(t.size, bool)
    cut = {lm: wf.Mode(*lm, t[keep], h.values[keep], "strain", retarded=h.retarded,
                       omega0=h.omega0) for lm, h in modes.items()}
    omega0 = [h.omega0 for h in result.strain if h.omega0 is not None]
    floor = min(omega0) if omega0 else 2.0 * pi / float(t[-1] - t[0])
    X, Y = _orbital_frequency(cut[(2, 2)], mass, floor)
    q = float(mass_ratio)
    m1, m2 = q / (1.0 + q), 1.0 / (1.0 + q)
    attrs = {
        "type": "NRinjection", "Format": FORMAT, "name": name, "alternative-names": "",
        "NR-group": "SPHINCS (Python)", "NR-code": "sphincs",
        "NR-techniques": _techniques(result.report),
        "simulation-type": "non-spinning", "object1": objects[0], "object2": objects[1],
        "mass1": m1, "mass2": m2, "eta": m1 * m2, "mass-ratio": q,
        "spin1x": 0.0, "spin1y": 0.0, "spin1z": 0.0, "spin2x": 0.0, "spin2y": 0.0, "spin2z": 0.0,
        "LNhatx": 0.0, "LNhaty": 0.0, "LNhatz": 1.0, "nhatx": 1.0, "nhaty": 0.0, "nhatz": 0.0,
        "Omega": float(Y[0]), "f_lower_at_1MSUN": float(Y[0]) / (pi * MTSUN_S),
        "eccentricity": -1.0, "mean_anomaly": -1.0, "Lmax": max(l for l, _ in modes),
        "production-run": 0, "files-in-error-series": "", "comparable-simulation": "",
        "INSPIRE-bibtex-keys": "Schmidt:2017btt", "license": "MIT",
        "point-of-contact-email": "", "NS-spins-meaningful": 0,
    }
    out = {}
    for lm, h in cut.items():
        amp, phase = polar(h.values)
        out[lm] = (h.t / mass, amp / mass, phase)
    auxiliary = {"mass_unit_Msun": mass, "mass_source": result.report["mass_source"],
                 "mass_unit_note": "X = u/M and amp = r|h|/M with M = mass_unit_Msun (code "
                                   "units, G = c = Msun = 1)", **result.attrs}
    return LVKRecord(attrs, out, (X, Y), auxiliary)


def _techniques(report):
    if report["source"] == "quadrupole":
        return "GR-SPH, Quadrupole-formula"
    return (f"GR-SPH, BSSN, Psi4-integrated (fixed-frequency), "
            f"Extrapolated-Waveform ({report['extrapolation']})")


def modes_from_lvk(record, mass=None):
    """The strain modes (stages.analyze.waveform.Mode, r h in Msun at retarded time) of an LVK
    record, on the time grid of its (2,2) mode (others by natural cubic splines, as
    lalsimulation reads them), and (mass, where it came from)."""
    from scipy.interpolate import CubicSpline

    if mass is not None:
        mass, source = float(mass), "--mass"
    elif "mass_unit_Msun" in record.auxiliary:
        mass, source = float(record.auxiliary["mass_unit_Msun"]), "the file's mass unit"
    else:
        mass, source = 1.0, "none recorded: times and r h in units of the total mass"
    if (2, 2) not in record.modes:
        raise UserInputError("the LVK file has no (2,2) mode")
    X = record.modes[(2, 2)][0]
    modes = []
    for (l, m), (x, amp, phase) in sorted(record.modes.items()):
        if x.shape != X.shape or not np.array_equal(x, X):
            amp, phase = (CubicSpline(x, y, bc_type="natural")(X) for y in (amp, phase))
        modes.append(wf.Mode(l, m, X * mass, amp * mass * np.exp(1j * phase), "strain",
                             retarded=True))
    return modes, mass, source
