"""The LVK NR-injection export (`sphincs-analyze gw RUN --lvk`), read by lalsimulation itself:
its h+, hx for a total mass, distance and inclination against our own strain for the same
observer, for a chirping binary's (2,+-2) modes and Teukolsky's l = 2, m = 0 wave, both given
as psi4 at three finite radii of a run directory; and the file read back by sphincs-analyze."""

import json
from math import pi, sqrt

import h5py
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from numpy.polynomial.hermite import hermval
from scipy.interpolate import CubicSpline

from sphincs_cli import analyze
from stages.analyze.gw_report import gw_analysis
from stages.analyze.lvk import MTSUN_S, polar
from stages.io.timeseries import write_timeseries
from stages.physics import units
from stages.physics.harmonics import modes_list

RADII = (40.0, 60.0, 80.0)
MPC_M = 1e6 * units.PARSEC_CGS / 100.0  # LAL takes distances in metres
MRSUN_M = units.LENGTH_CGS / 100.0


def binary_chirp(u):
    """r h^22 of an inspiral-like chirp and its first two derivatives: frequency omega = 0.1 +
    K u rising through the record, Gaussian envelope about U0 (code units, Msun)."""
    a, s, u0, k = 1e-2, 80.0, 360.0, 1e-4
    v = u - u0
    g = a * np.exp(-(v**2) / (2 * s * s))
    dg, d2g = -v / s**2 * g, (v**2 / s**4 - 1 / s**2) * g
    w = 0.1 + k * u
    e = np.exp(-1j * (0.1 * u + 0.5 * k * u * u))
    return g * e, (dg - 1j * w * g) * e, (d2g - 2j * w * dg - 1j * k * g - w * w * g) * e


def teukolsky(u):
    """r h^20 = sqrt(6 pi/5) F''''(u) of Teukolsky's wave, F = a exp(-(u - u0)^2/w^2) (GW.md
    C.5), and its first two derivatives."""
    a, w, u0 = 1e-6, 1.5, 30.0
    x = (u - u0) / w

    def d(n):  # d^n F/du^n
        return sqrt(6 * pi / 5) * a * (-1 / w) ** n * hermval(x, [0] * n + [1]) * np.exp(-x * x)

    return d(4), d(5), d(6)


def psi4_run(path, t, signals):
    """A run directory whose diagnostics.nc holds psi4^{lm}(t, r) of outgoing flat-space l = 2
    waves, r psi4 = H'' + 2 H'/r + 3 H/r^2 at u = t - r (GW.md C.7), for signals {(l, m):
    H(u) -> (H, H', H'')}; the other l <= 2 modes are zero."""
    path.mkdir(parents=True)
    diag = path / "diagnostics.nc"
    write_timeseries(diag, [{"time": tk, "step": i} for i, tk in enumerate(t)], {"scene": "t"})
    modes = modes_list(2)
    values = np.zeros((t.size, len(RADII), len(modes)), dtype=complex)
    for i, r in enumerate(RADII):
        for lm, signal in signals.items():
            H, dH, d2H = signal(t - r)
            values[:, i, modes.index(lm)] = (d2H + 2 * dH / r + 3 * H / r**2) / r
    ds = xr.Dataset({"psi4_re": (("time", "radius", "mode"), values.real),
                     "psi4_im": (("time", "radius", "mode"), values.imag)},
                    coords={"time": t, "radius": np.array(RADII),
                            "l": ("mode", [l for l, _ in modes]), "m": ("mode", [m for _, m in modes])},
                    attrs={"format": "sphincs-psi4", "format_version": 1, "tetrad": "BCL-5.6",
                           "convention": "psi4 = hdd_plus - i hdd_cross", "adm_mass": 0.0})
    ds.to_netcdf(diag, mode="a", group="psi4", engine="netcdf4")
    return path


def conjugate(signal):
    return lambda u: tuple(np.conj(x) for x in signal(u))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("lvk")
    binary = psi4_run(base / "binary", np.arange(0.0, 800.0, 0.5),
                      {(2, 2): binary_chirp, (2, -2): conjugate(binary_chirp)})
    wave = psi4_run(base / "teukolsky", np.arange(0.0, 140.0, 0.05), {(2, 0): teukolsky})
    return {"binary": binary, "teukolsky": wave}


def export(run, tmp_path, *args):
    path = tmp_path / "waveform.h5"
    r = CliRunner().invoke(analyze.main, ["gw", str(run), "--lvk", str(path), *args],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    return path


def test_polar_form_is_smooth_through_the_zeros_of_a_real_mode():
    """A real mode e^{0.3 i} x(t) with sign changes: the amplitude carries the sign and the phase
    stays 0.3, where arg() would jump by pi at each zero."""
    t = np.linspace(0.0, 10.0, 501)
    amp, phase = polar(np.exp(0.3j) * np.sin(t))
    assert np.allclose(phase, 0.3, atol=1e-12)
    assert np.allclose(amp, np.sin(t), atol=1e-15)


@pytest.mark.parametrize("name, total_mass, inclination, phi_ref",
                         [("binary", 60.0, 0.7, 0.4), ("teukolsky", 20.0, 1.2, 1.0)])
def test_lalsimulation_reads_our_strain(runs, tmp_path, name, total_mass, inclination, phi_ref):
    """lalsimulation (NR_hdf5, fRef = 0) gives h+ and hx of the file at total mass M, 100 Mpc and
    inclination i, phiRef; ours at theta = i, phi = pi/2 - phiRef, scaled by M/M_run in time
    and M/D in amplitude (the file is in units of the run's mass, 1 Msun here), agree with them
    to the cubic splines' interpolation error between the samples, ~(omega du)^4/100 of the
    peak: measured 1.7e-7 (binary, omega du ~ 0.07) and 4.1e-6 (Teukolsky's pulse, omega du
    ~ 0.15), medians 5.2e-8 and 5e-11.
    A wrong frame, sign or time unit errs by order 1."""
    lal = pytest.importorskip("lal")
    lalsim = pytest.importorskip("lalsimulation")
    path = export(runs[name], tmp_path)
    with h5py.File(path, "r") as h5:
        f_lower = float(h5.attrs["f_lower_at_1MSUN"])
        assert h5.attrs["Format"] == 2 and h5.attrs["type"] == "NRinjection"
    params = lal.CreateDict()
    lalsim.SimInspiralWaveformParamsInsertNumRelData(params, str(path))
    m = 0.5 * total_mass * lal.MSUN_SI
    dt, distance = 1.0 / 16384.0, 100.0 * MPC_M
    hp, hc = lalsim.SimInspiralChooseTDWaveform(
        m, m, 0, 0, 0, 0, 0, 0, distance, inclination, phi_ref, 0, 0, 0, dt,
        1.01 * f_lower / total_mass, 0.0, params, lalsim.NR_hdf5)
    ours = gw_analysis(runs[name], theta=inclination, phi=pi / 2 - phi_ref)
    keep = slice(int(0.05 * ours.t.size), int(0.95 * ours.t.size))  # outside the tapers
    h_ours = CubicSpline(ours.t[keep], ours.h_plus[keep] - 1j * ours.h_cross[keep])
    t_lal = float(hp.epoch) + dt * np.arange(hp.data.length)
    u = t_lal / (total_mass * MTSUN_S)  # the run's mass unit is 1 Msun
    inside = (u > ours.t[keep][0]) & (u < ours.t[keep][-1])
    expected = h_ours(u[inside]) * total_mass * MRSUN_M / distance
    got = (hp.data.data - 1j * hc.data.data)[inside]
    peak = np.max(np.abs(expected))
    error = np.max(np.abs(got - expected)) / peak
    assert inside.sum() > 200 and peak > 0.0
    assert error < 1e-5, error


def test_the_file_reads_back(runs, tmp_path):
    """`sphincs-analyze gw waveform.h5` reports the run's modes: the same peak amplitudes and
    times, since every sample is a knot."""
    path = export(runs["binary"], tmp_path)
    run = gw_analysis(runs["binary"])
    back = CliRunner().invoke(analyze.main, ["gw", str(path), "--json"], catch_exceptions=False)
    assert back.exit_code == 0, back.output
    rep = json.loads(back.stdout)
    assert rep["source"] == "lvk" and rep["mass"] == 1.0
    peaks = {(r["l"], r["m"]): r for r in rep["modes"]}
    for row in run.report["modes"]:
        if row["amplitude_max"] > 0:
            again = peaks[(row["l"], row["m"])]
            assert again["amplitude_max"] == pytest.approx(row["amplitude_max"], rel=1e-12)
            assert again["t_amplitude_max"] == pytest.approx(row["t_amplitude_max"], abs=1e-9)


def test_omega_is_the_orbital_frequency_of_the_chirp(runs, tmp_path):
    """Omega-vs-time of the binary is half the (2,2) frequency, (0.1 + 1e-4 u)/2 (1/M with
    M = 1 Msun), to the integration's error, and f_lower_at_1MSUN its GW frequency at the
    first sample (measured 7e-6 from the analytic frequency: the integration's error); the
    Teukolsky wave, which has no orbit, starts at the integration's cut-off
    (module docstring of stages.analyze.lvk)."""
    with h5py.File(export(runs["binary"], tmp_path), "r") as h5:
        x, y = h5["Omega-vs-time/X"][...], h5["Omega-vs-time/Y"][...]
        assert np.all(np.diff(y) > 0) and x.size > 500
        assert np.max(np.abs(y - 0.5 * (0.1 + 1e-4 * x))) < 2e-5
        assert h5.attrs["f_lower_at_1MSUN"] == pytest.approx(y[0] / (pi * MTSUN_S), rel=1e-12)
    wave = gw_analysis(runs["teukolsky"])
    with h5py.File(export(runs["teukolsky"], tmp_path), "r") as h5:
        assert h5["Omega-vs-time/Y"][0] == pytest.approx(0.5 * wave.strain[0].omega0, rel=1e-12)


@pytest.mark.parametrize("args, message", [(["--mass-ratio", "0.5"], "at least 1"),
                                           (["--modes", "2,0"], "needs the (2,2) mode")])
def test_bad_export_writes_nothing(runs, tmp_path, args, message):
    path = tmp_path / "waveform.h5"
    r = CliRunner().invoke(analyze.main, ["gw", str(runs["teukolsky"]), "--lvk", str(path), *args])
    assert r.exit_code == 2 and message in r.output and not path.exists()


def test_a_foreign_file_is_refused(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as h5:
        h5.attrs["type"] = "something else"
    r = CliRunner().invoke(analyze.main, ["gw", str(path)])
    assert r.exit_code == 2 and "not an LVK NR-injection file" in r.output
