"""The products of a binary-merger run (sphincs-analyze merger; issue 19), built on the gw,
horizons and ejecta analyses.

From a run directory of a binary (binary.h5: LORENE's M_ADM, J, Omega):
  * the (2,2) strain at null infinity (gw_report.gw_analysis, psi4 by default, cut off at
    OMEGA0_FRACTION of LORENE's 2 Omega), its error estimates relative to the peak
    (strain_error: extrapolation, cut-off), and from it
    the merger time t_merger (the peak of |h22|, in retarded time, when it stands
    MERGER_PEAK_RATIO above the early amplitude with T_POST of record after it; null for an
    inspiral record), the GW frequency
    f = -d(phase)/dt / 2 pi early in the inspiral (the slope of the phase fitted over
    INSPIRAL_WINDOW after the junk radiation of the first T_JUNK) and at the peak;
  * f2, the main peak of the |FFT| of h22 over the post-merger signal (from T_POST after the
    peak), when a remnant star lives at least POST_MIN; null when the record is shorter or a
    horizon forms before that;
  * the radiated energy E_gw and angular momentum J_gw (dJ_z/dt = (1/16 pi) sum_lm m
    Im(rh^lm conj(r dh^lm/dt)); Ruiz et al. 2008, GRG 40, 1705, eq. 3.22 for the modes)
    against LORENE's M_ADM and J;
  * for a black hole (a [horizons] record): its first time, Christodoulou mass and spin at
    the last find, and the baryon mass outside it that is bound (M_disk);
  * ejecta (from the snapshots): mass, mean asymptotic speed (ejecta.analyse, geodesic);
  * the (2,2) phase of psi4 against that of the particles' quadrupole formula through the
    inspiral (from T_JUNK to T_POST/2 before the peak): their offset and largest departure;
  * baryon_drift: (live + swallowed) / initial - 1 over the run, which is 0 to round-off;
  * the ADM mass (conformal flux) and J_z of the outermost output.adm_radii sphere at the
    first and last row, and their change, against E_gw and J_gw;
  * the constraint norms H_L2 and M_L2: first, median, largest (constraint_summary).
A record too short for the fixed-frequency integration (two periods of its cut-off, about
5.6 ms for the default binary) gets null GW figures and a gw_note that says so, so that the
pieces of a long run can be analysed as they come.
Checks: the early f_GW against twice LORENE's orbital frequency (within F_GW_TOL), the
phases of psi4 and the quadrupole formula (within PHASE_TOL), and with a black hole M_BH + M_disk + E_gw against M_ADM (within 2 %) and chi in (0.6, 0.9).
"""

from math import pi
from pathlib import Path

import numpy as np

from stages.analyze import horizons as hz
from stages.analyze.gw_report import gw_analysis
from stages.analyze.waveform import uniform
from stages.errors import UserInputError
from stages.io.binary_file import read_binary
from stages.io.gw_file import QUADRUPOLE
from stages.io.timeseries import read_timeseries
from stages.physics import units

T_JUNK = units.ms_to_code(0.5)  # the initial data's burst of junk radiation
INSPIRAL_WINDOW = units.ms_to_code(2.0)
T_POST = units.ms_to_code(1.0)  # after the peak: the remnant's transient
POST_MIN = units.ms_to_code(2.0)  # the shortest post-merger signal that gives f2
F_GW_TOL = 0.05
# the fixed-frequency integration's cut-off, as a fraction of 2 Omega (LORENE): the default of
# the gw analysis (a fraction of the spectral peak) would sit above the inspiral once the
# post-merger signal, higher in frequency and in psi4, dominates the spectrum
OMEGA0_FRACTION = 0.6
MASS_TOL = 0.02
# psi4 and the quadrupole formula: the (2,2) phases may drift apart through the inspiral by
# at most this (coordinate quantities and the Newtonian formula in a strong field)
PHASE_TOL = 0.5
CHI_RANGE = (0.6, 0.9)
# the merger's |h22| peak against the median over the early window: the quadrupole amplitude
# grows as f^(2/3), and from ~590 Hz to the 1.5-2 kHz of a merger that is 1.9-2.2x, with the
# merger's own burst on top (4x in the synthetic record of the tests)
MERGER_PEAK_RATIO = 1.8


def radiated_angular_momentum(strain, news):
    """J_z radiated, int (1/16 pi) sum_lm m Im(rh conj(r hdot)) dt (module doc)."""
    total = 0.0
    for h, n in zip(strain, news, strict=True):
        rate = h.m * np.imag(h.values * np.conj(n.values)) / (16.0 * pi)
        total += float(np.trapezoid(rate, h.t))
    return total


def gw_figures(h22, t_junk=T_JUNK, window=INSPIRAL_WINDOW, t_post=T_POST, post_min=POST_MIN,
               t_bh=None):
    """t_merger, f_gw_initial_Hz, f_gw_merger_Hz, f2_Hz (or None) of the (2,2) strain mode."""
    t = h22.t
    amp = h22.amplitude
    i = int(np.argmax(amp))
    f_hz = 1e3 * np.abs(units.frequency_code_to_khz(h22.frequency))
    # retarded time 0 is where the run began to radiate (psi4 before it is the light travel);
    # the early frequency is the slope of a straight line through the phase, which averages
    # out the ringing of the integration and the junk that the instantaneous one shows
    early = (t >= t_junk) & (t <= min(t_junk + window, float(t[i])))
    # a merger is a peak well above the early inspiral's amplitude (MERGER_PEAK_RATIO) with at
    # least t_post of record after it, not the largest |h22| of a record that ends before it
    # (an eccentric inspiral's is modulated; the integration rings at the record's end)
    merged = (np.count_nonzero(early) >= 8 and t[-1] - t[i] >= t_post
              and amp[i] >= MERGER_PEAK_RATIO * float(np.median(amp[early])))
    if not merged:
        early = (t >= t_junk) & (t <= t_junk + window)
    f_initial = None
    if np.count_nonzero(early) >= 8:
        slope = np.polyfit(t[early], np.unwrap(np.angle(h22.values[early])), 1)[0]
        f_initial = float(1e3 * abs(units.frequency_code_to_khz(slope)))
    out = {"t_merger": None, "t_merger_ms": None, "f_gw_initial_Hz": f_initial,
           "f_gw_merger_Hz": None, "f2_Hz": None, "h22_peak": float(amp[i])}
    if not merged:
        return out
    t_merger = float(t[i])
    end = t[-1] if t_bh is None else min(t[-1], t_bh)
    if end - (t_merger + t_post) >= post_min:
        post = (t >= t_merger + t_post) & (t <= end)
        out["f2_Hz"] = _spectral_peak_hz(t[post], h22.values[post])
    return out | {"t_merger": t_merger, "t_merger_ms": units.code_to_ms(t_merger),
                  "f_gw_merger_Hz": float(f_hz[i])}


def _spectral_peak_hz(t, x):
    """|f| in Hz of the highest peak of the Hann-windowed |FFT| of x(t) (uniform t)."""
    from scipy.signal.windows import hann

    t, x = uniform(t, x)
    n = t.size
    dt = (t[-1] - t[0]) / (n - 1)
    nfft = 1 << int(np.ceil(np.log2(8 * n)))
    spec = np.abs(np.fft.fft((x - x.mean()) * hann(n), nfft))
    freq = np.fft.fftfreq(nfft, dt)
    k = int(np.argmax(spec[1:])) + 1
    return float(1e3 * units.frequency_code_to_khz(2.0 * pi * abs(freq[k])))


def merger_report(run_dir, source="psi4", extrapolate=None, radius=None, omega0=None):
    """The JSON report of the module doc for a binary's run directory."""
    run = Path(run_dir)
    if not (run / "binary.h5").is_file():
        raise UserInputError(f"{run} holds no binary.h5: it is not the run of a binary "
                             f"(sphincs-evolve SCENE --initial bns.h5)")
    binary = read_binary(run / "binary.h5")["binary"]
    ds = read_timeseries(run / "diagnostics.nc")
    if omega0 is None and source == "psi4":  # below the inspiral's first (2,2) frequency
        omega0 = OMEGA0_FRACTION * 2.0 * binary["omega"]
    bh = _black_hole(run)
    gw, figures = None, dict.fromkeys(GW_KEYS)
    span = _strain_span(run, source)
    need = 2.0 * 2.0 * pi / omega0 if omega0 else 0.0
    if span >= need:
        gw = gw_analysis(run, source=source, extrapolate=extrapolate, radius=radius,
                         omega0=omega0, mass=binary["M_adm"])
        by_mode = {(h.l, h.m): h for h in gw.strain}
        if (2, 2) not in by_mode:
            raise UserInputError(f"the strain of {run} has no (2,2) mode; record l_max >= 2")
        figures = gw_figures(by_mode[(2, 2)], t_bh=None if bh is None else bh["t"])
        figures |= {"E_gw": float(gw.report["energy_total"]),
                    "J_gw": radiated_angular_momentum(gw.strain, gw.news)}
    report = {"run": str(run), "run_commit": ds.attrs.get("git_commit", "unknown"),
              "source": source, "extrapolation": gw.report["extrapolation"] if gw else None,
              "strain_error": _strain_error(gw),
              "gw_note": None if gw else (
                  f"the {source} record spans {units.code_to_ms(span):.3g} ms, shorter than "
                  f"the {units.code_to_ms(need):.3g} ms that two periods of the cut-off "
                  f"omega0 = {omega0:.4g}/Msun need: no strain yet"),
              "t_end_ms": units.code_to_ms(float(ds["time"].values[-1])),
              **figures, "f_gw_lorene_Hz": binary["f_gw_initial_Hz"],
              "M_adm_initial": binary["M_adm"], "J_adm_initial": binary["J_adm"],
              "bh": None, "M_disk": None, "baryon_drift": _baryon_drift(ds)}
    report |= _adm_change(ds)
    report["constraints"] = constraint_summary(ds)
    report["quadrupole_phase"] = None
    if gw is not None and source == "psi4" and all(k in ds for k in QUADRUPOLE):
        quad = gw_analysis(run, source="quadrupole", mass=binary["M_adm"])
        q22 = next(h for h in quad.strain if (h.l, h.m) == (2, 2))
        h22 = next(h for h in gw.strain if (h.l, h.m) == (2, 2))
        # to just before the merger, or without one to T_POST before the record's end (where
        # the integration rings)
        stop = (h22.t[-1] - T_POST if figures["t_merger"] is None
                else figures["t_merger"] - 0.5 * T_POST)
        report["quadrupole_phase"] = phase_difference(h22, q22, T_JUNK, min(stop, q22.t[-1]))
    if bh is not None:
        report["bh"] = {"t_ms": units.code_to_ms(bh["t"]), "M": bh["M"], "chi": bh["chi"]}
    ejecta = _ejecta(run)
    report |= ejecta
    if bh is not None and ejecta.get("M_bound") is not None:
        report["M_disk"] = ejecta["M_bound"]
    report["checks"] = _checks(report, binary)
    report["units"] = {"mass": "Msun", "time": "ms (t_merger also in Msun)", "frequency": "Hz",
                       "J": "G Msun^2 / c", "strain": "r h in Msun"}
    return report, gw


GW_KEYS = ("t_merger", "t_merger_ms", "f_gw_initial_Hz", "f_gw_merger_Hz", "f2_Hz", "h22_peak",
           "E_gw", "J_gw")


def _strain_error(gw):
    """The (2,2) strain's error estimates relative to its peak (gw_report.mode_summary): the
    extrapolation's (the largest difference from one order lower) and the cut-off's (omega0
    moved by +-30 %); None without a strain or for the quadrupole formula."""
    if gw is None:
        return None
    row = next(r for r in gw.report["modes"] if (r["l"], r["m"]) == (2, 2))
    return {"extrapolation": row["extrapolation_error"], "omega0": row["omega0_error"]}


def _strain_span(run, source):
    """The time span of the run's psi4 (or quadrupole) record."""
    from stages.io.gw_file import read_psi4, read_quadrupole

    t = read_psi4(run).t if source == "psi4" else read_quadrupole(run)[0]
    return float(t[-1] - t[0]) if len(t) else 0.0


def _adm_change(ds):
    """The ADM mass and J of the surface integrals at the first and last row, outermost
    radius (output.adm_radii), and their change: what the radiated E and J must match."""
    names = sorted((k for k in ds.data_vars if k.startswith("M_psi_r")),
                   key=lambda k: float(k[len("M_psi_r"):]))
    if not names:
        return {"adm_radius": None}
    r = names[-1][len("M_psi_r"):]
    m, j = ds[f"M_psi_r{r}"].values, ds[f"J_adm_r{r}"].values
    return {"adm_radius": float(r), "M_adm_surface": [float(m[0]), float(m[-1])],
            "J_adm_surface": [float(j[0]), float(j[-1])],
            "M_adm_change": float(m[-1] - m[0]), "J_adm_change": float(j[-1] - j[0])}


def constraint_summary(ds):
    """The Hamiltonian and momentum constraint norms of the run's rows (H_L2, M_L2 over the
    finest level holding each point): first, median and largest, and the time of the largest;
    None where the run recorded no constraints. Between resolutions the medians give the
    convergence (scripts/merger_summary.py)."""
    if "H_L2" not in ds:
        return None
    t = ds["time"].values
    out = {}
    for name in ("H_L2", "M_L2"):
        v = ds[name].values
        ok = np.isfinite(v)
        if not np.any(ok):
            continue
        i = int(np.argmax(np.where(ok, v, -np.inf)))
        out[name] = {"initial": float(v[ok][0]), "median": float(np.median(v[ok])),
                     "max": float(v[i]), "t_max_ms": units.code_to_ms(float(t[i]))}
    return out or None


def phase_difference(h, q, t_start, t_end):
    """The (2,2) phases of h (psi4's, at retarded time u) and q (the quadrupole formula's, at
    the coordinate time of emission, read as u) over [t_start, t_end]: their mean difference
    and the largest departure from it (rad), or None with fewer than 8 samples there."""
    sel = (h.t >= t_start) & (h.t <= t_end)
    if np.count_nonzero(sel) < 8 or t_start < q.t[0] or t_end > q.t[-1]:
        return None
    t = h.t[sel]
    qv = np.interp(t, q.t, q.values.real) + 1j * np.interp(t, q.t, q.values.imag)
    d = np.unwrap(np.angle(h.values[sel] * np.conj(qv)))
    mean = float(np.mean(d))
    return {"window_ms": [units.code_to_ms(t_start), units.code_to_ms(t_end)],
            "offset_rad": mean, "max_departure_rad": float(np.max(np.abs(d - mean))),
            "tolerance_rad": PHASE_TOL}


def _black_hole(run):
    record = hz.read_horizon_record(run)
    if record is None or not np.any(record["found"].values > 0.5):
        return None
    rep = hz.horizons_report(run)
    return {"t": rep["first_found_time"], "M": rep["M_christodoulou"], "chi": rep["chi"]}


def _baryon_drift(ds):
    live = ds["baryon_number"].values
    swallowed = ds["swallowed_baryon_number"].values if "swallowed_baryon_number" in ds else 0.0
    total = live + swallowed
    return float(np.max(np.abs(total / total[0] - 1.0)))


def _ejecta(run):
    from stages.analyze import ejecta

    if not list(run.glob("snap_*.h5")):
        return {"M_ej": None, "v_ej_mean": None, "M_bound": None}
    rep = ejecta.analyse(run).report
    return {"M_ej": rep["M_ej_geodesic"], "v_ej_mean": rep["v_ej_mean"],
            "M_bound": rep["M_total"] - rep["M_ej_geodesic"]}


def _checks(report, binary):
    checks = {}
    f0 = report.get("f_gw_initial_Hz")
    if f0 is not None:
        err = f0 / binary["f_gw_initial_Hz"] - 1.0
        checks["f_gw_initial_vs_lorene"] = {"error": err, "tolerance": F_GW_TOL,
                                            "pass": abs(err) <= F_GW_TOL}
    bh = report["bh"]
    if bh is not None and report["M_disk"] is not None and report["E_gw"] is not None:
        total = bh["M"] + report["M_disk"] + report["E_gw"]
        err = total / binary["M_adm"] - 1.0
        checks["mass_budget"] = {"error": err, "tolerance": MASS_TOL, "pass": abs(err) <= MASS_TOL}
        checks["bh_spin"] = {"chi": bh["chi"], "range": list(CHI_RANGE),
                             "pass": CHI_RANGE[0] <= bh["chi"] <= CHI_RANGE[1]}
    qp = report.get("quadrupole_phase")
    if qp is not None:
        checks["psi4_vs_quadrupole_phase"] = {"max_departure_rad": qp["max_departure_rad"],
                                              "tolerance_rad": PHASE_TOL,
                                              "pass": qp["max_departure_rad"] <= PHASE_TOL}
    checks["baryon_number"] = {"drift": report["baryon_drift"], "pass":
                               report["baryon_drift"] < 1e-12}
    return checks


def merger_figure(report, gw, ds):
    """h+ and f_GW of the (2,2) mode against retarded time, and the two stars' tracks."""
    import matplotlib.pyplot as plt

    h22 = next(h for h in gw.strain if (h.l, h.m) == (2, 2))
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    t_ms = units.code_to_ms(h22.t)
    axes[0].plot(t_ms, h22.values.real, lw=0.8, label=r"Re $r h^{22}$")
    axes[0].plot(t_ms, h22.amplitude, lw=0.8, label=r"$|r h^{22}|$")
    if report["t_merger_ms"] is not None:
        axes[0].axvline(report["t_merger_ms"], color="k", lw=0.6, ls="--", label="merger")
    axes[0].set_xlim(left=0.0)  # before u = 0: the light travel to the sphere
    axes[0].set_xlabel("retarded time [ms]")
    axes[0].set_ylabel(r"$r h$ [M$_\odot$]")
    axes[0].legend(fontsize="small")
    ok = h22.reliable()
    axes[1].plot(t_ms[ok], 1e3 * np.abs(units.frequency_code_to_khz(h22.frequency[ok])), ".",
                 ms=1.5)
    axes[1].axhline(report["f_gw_lorene_Hz"], color="k", lw=0.6, ls=":", label=r"LORENE $\Omega/\pi$")
    axes[1].set_xlabel("retarded time [ms]")
    axes[1].set_ylabel(r"$f_{GW}$ [Hz]")
    axes[1].legend(fontsize="small")
    if "star1_x" in ds:
        for k in (1, 2):
            axes[2].plot(units.code_to_km(ds[f"star{k}_x"].values),
                         units.code_to_km(ds[f"star{k}_y"].values), lw=0.8, label=f"star {k}")
        axes[2].set_aspect("equal")
        axes[2].legend(fontsize="small")
    axes[2].set_xlabel("x [km]")
    axes[2].set_ylabel("y [km]")
    axes[2].set_title("baryon centres")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig
