"""`sphincs-analyze merger` on a synthetic binary record with known answers: psi4 of a chirp
from 600 Hz to 1500 Hz whose amplitude peaks at t = 8 ms, then a remnant ringing at 3 kHz; two
snapshots with 0.17 Msun geodesically unbound (tests.analyze.test_ejecta's flat_set); a
constant baryon number; LORENE's figures in binary.h5 (f_GW = 590 Hz)."""

import json
from math import pi

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from sphincs_cli import analyze
from stages.analyze.merger import radiated_angular_momentum
from stages.analyze.waveform import Mode, areal_radius, tortoise
from stages.io.binary_file import write_binary
from stages.io.timeseries import write_timeseries
from stages.physics import units
from stages.physics.harmonics import modes_list
from tests.analyze.test_ejecta import flat_set, snapshot, write

F0, FM, F2 = 600.0, 1500.0, 3000.0  # Hz
TM = units.ms_to_code(8.0)
T_END = TM + units.ms_to_code(4.0)
TAU = units.ms_to_code(1.5)
A0, R = 1e-2, 1000.0
M_ADM = 2.9986
DT = 0.25
QUAD_PHASE = 0.3  # rad, the quadrupole strain's phase behind psi4's
# the analysis' retarded time u = t - r_*(areal radius of r = R about M_ADM)
R_STAR = tortoise(areal_radius(R, M_ADM), M_ADM)


def hz_to_omega(f):
    return 2.0 * pi * f * units.TIME_CGS


def strain(u):
    """r h^22: a chirp whose frequency and amplitude rise to FM and 4 A0 at TM, then a ringing
    at F2 decaying over TAU; the frequency switches smoothly over 0.1 ms just after TM, and the signal
    begins smoothly over the first 0.4 ms (an abrupt start rings through the integration)."""
    s = np.clip(u / TM, 0.0, None)
    step = 0.5 * (1.0 + np.tanh((u - TM - units.ms_to_code(0.15)) / units.ms_to_code(0.05)))
    omega = (1 - step) * hz_to_omega(F0 + (FM - F0) * s**3) + step * hz_to_omega(F2)
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (omega[1:] + omega[:-1]) * np.diff(u))])
    amp = np.where(u < TM, A0 * (1.0 + 3.0 * s**4), 4.0 * A0 * np.exp(-(u - TM) / TAU))
    ramp = 0.5 * (1.0 + np.tanh((u - units.ms_to_code(0.25)) / units.ms_to_code(0.06)))
    return ramp * amp * np.exp(-1j * phase)


def make_merger_run(path, span=T_END + R_STAR):
    """RUN with psi4 at R over t = 0 ... span (the signal reaches R at t = R_STAR)."""
    t = np.arange(0.0, span, DT)
    u = t - R_STAR
    H = np.where(u > 0.0, strain(np.maximum(u, 0.0)), 0.0)
    rpsi4 = np.gradient(np.gradient(H, DT), DT)
    path.mkdir(parents=True)
    # the quadrupole formula's record at coordinate time: the same (2,2) strain, emitted at t,
    # turned by QUAD_PHASE (r h22 = sqrt(4 pi/5) (Ixx'' - Iyy'' - 2i Ixy''), Iyy'' = -Ixx'')
    q = np.where(t > 0.0, strain(t), 0.0) * np.exp(-1j * QUAD_PHASE) / np.sqrt(4 * pi / 5)
    iddot = {"xx": q.real / 2, "yy": -q.real / 2, "xy": -q.imag / 2, "xz": 0 * t, "yz": 0 * t,
             "zz": 0 * t}
    write_timeseries(path / "diagnostics.nc",
                     [{"time": tk, "step": i, "baryon_number": 3.25,
                       "H_L2": 1e-6 * (1.0 + (tk > TM)), "M_L2": 2e-7,
                       **{f"quadrupole_Iddot_{c}": float(iddot[c][i]) for c in iddot}}
                      for i, tk in enumerate(t)], {"scene": "bns-merger"})
    modes = modes_list(2)
    values = np.zeros((t.size, 1, len(modes)), dtype=complex)
    values[:, 0, modes.index((2, 2))] = rpsi4 / R
    values[:, 0, modes.index((2, -2))] = np.conj(rpsi4) / R
    ds = xr.Dataset({"psi4_re": (("time", "radius", "mode"), values.real),
                     "psi4_im": (("time", "radius", "mode"), values.imag)},
                    coords={"time": t, "radius": np.array([R]),
                            "l": ("mode", [l for l, _ in modes]),
                            "m": ("mode", [m for _, m in modes])},
                    attrs={"format": "sphincs-psi4", "format_version": 1, "tetrad": "BCL-5.6",
                           "convention": "psi4 = hdd_plus - i hdd_cross", "adm_mass": 0.0,
                           "units": "code"})
    ds.to_netcdf(path / "diagnostics.nc", mode="a", group="psi4", engine="netcdf4")
    omega_orb = 0.5 * hz_to_omega(590.0)
    write_binary(path / "binary.h5", {
        "eos": {"kind": "polytrope", "parameters": "{}"},
        "binary": {"M_adm": M_ADM, "J_adm": 8.8356, "omega": omega_orb, "separation": 30.5,
                   "f_gw_initial_Hz": 590.0, "M_b1": 1.625, "M_b2": 1.625,
                   "star1_particles": 100, "matter_radius": 30.0, "lorene_resu": "resu.d"}})
    last = flat_set()
    m = len(last["baryon_number"])
    write(path / "snap_000000.h5", snapshot(np.ones(m), np.full(m, 1e-9), np.zeros((m, 3)),
                                            last["baryon_number"], last["position"]))
    write(path / "snap_000005.h5", last, time=1.5, step=5)
    return path


@pytest.fixture(scope="module")
def merger_run(tmp_path_factory):
    return make_merger_run(tmp_path_factory.mktemp("merger") / "run")


def test_merger_figures_of_a_synthetic_record(merger_run, tmp_path):
    png = tmp_path / "merger.png"
    # the record's r psi4 is H''(u) without the 1/r terms of a wave equation's solution, so it
    # is taken as it is (no extrapolation)
    r = CliRunner().invoke(analyze.main, ["merger", str(merger_run), "--extrapolate", "none",
                                          "--json", "--plot", str(png)], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["t_merger_ms"] == pytest.approx(8.0, abs=0.02)
    # the mean over u = 0.5 ... 2.5 ms (the phase's slope), 608.6 Hz; measured 603.9 (the
    # integration's start-up ringing, +-4 % in the instantaneous frequency over 1.5 ms, is
    # what the fit averages)
    mean = F0 + (FM - F0) * (2.5**4 - 0.5**4) / (4 * 2.0 * 8.0**3)
    assert rep["f_gw_initial_Hz"] == pytest.approx(mean, rel=0.015)
    assert rep["f_gw_merger_Hz"] == pytest.approx(FM, rel=0.05)
    assert rep["f2_Hz"] == pytest.approx(F2, rel=0.02)
    assert rep["checks"]["f_gw_initial_vs_lorene"]["pass"]
    assert rep["M_ej"] == pytest.approx(0.17, rel=1e-12) and rep["bh"] is None
    assert rep["baryon_drift"] == 0.0 and rep["checks"]["baryon_number"]["pass"]
    assert rep["E_gw"] > 0.0 and rep["J_gw"] > 0.0
    qp = rep["quadrupole_phase"]
    assert qp["offset_rad"] == pytest.approx(QUAD_PHASE, abs=0.02)
    # measured 0.097: psi4's strain rings at its start as above, the quadrupole's does not
    assert qp["max_departure_rad"] < 0.15 and rep["checks"]["psi4_vs_quadrupole_phase"]["pass"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # one radius, no extrapolation: no extrapolation error; the cut-off's is a small fraction
    assert rep["strain_error"]["extrapolation"] is None
    assert 0.0 < rep["strain_error"]["omega0"] < 0.1
    c = rep["constraints"]  # H_L2 doubles after TM: the median is the later value
    assert c["H_L2"]["initial"] == 1e-6 and c["H_L2"]["max"] == 2e-6
    assert c["H_L2"]["median"] == (2e-6 if T_END + R_STAR - TM > TM else 1e-6)
    assert c["H_L2"]["t_max_ms"] == pytest.approx(8.0, abs=0.01)
    assert c["M_L2"]["median"] == 2e-7


def test_radiated_angular_momentum_is_energy_over_omega_for_a_circular_mode():
    """A mode rotating as e^{-i w t} radiates dJ/dt = (m / w) dE/dt (dE/dt = |hdot|^2 / 16 pi):
    the (2, 2) and (2, -2) modes of a circular binary give J = 2 E / w."""
    t = np.linspace(0.0, 500.0, 20001)
    w = 0.1
    h = 0.3 * np.exp(-1j * w * t)
    modes = [Mode(2, 2, t, h, "strain"), Mode(2, -2, t, np.conj(h), "strain")]
    news = [m.derivative() for m in modes]
    E = sum(float(np.trapezoid(np.abs(n.values) ** 2, t)) for n in news) / (16 * pi)
    assert radiated_angular_momentum(modes, news) == pytest.approx(2.0 * E / w, rel=1e-5)


def test_a_run_that_is_not_a_binary_is_one_sentence(tmp_path):
    r = CliRunner().invoke(analyze.main, ["merger", str(tmp_path)], catch_exceptions=False)
    assert r.exit_code == 2 and "holds no binary.h5" in r.output


def test_a_record_too_short_for_the_strain_gets_null_gw_figures(tmp_path):
    run = make_merger_run(tmp_path / "run", span=units.ms_to_code(2.0))
    r = CliRunner().invoke(analyze.main, ["merger", str(run), "--json"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert "shorter than" in rep["gw_note"] and rep["t_merger_ms"] is None
    assert rep["E_gw"] is None and rep["M_ej"] == pytest.approx(0.17, rel=1e-12)
    assert "f_gw_initial_vs_lorene" not in rep["checks"]


def test_an_inspiral_record_has_no_merger_time(tmp_path):
    """A record that ends before the merger (here cut at 5 ms of retarded time, where the
    integrated strain's |h22| reaches 2.1x its early median 0.5 ms before the end, where the
    integration rings): t_merger, f_gw_merger and f2 are null (a merger needs T_POST of record
    after its peak), the early frequency is still measured."""
    run = make_merger_run(tmp_path / "run", span=units.ms_to_code(5.0) + R_STAR)
    r = CliRunner().invoke(analyze.main, ["merger", str(run), "--extrapolate", "none", "--json",
                                          "--plot", str(tmp_path / "m.png")],
                           catch_exceptions=False)
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["t_merger_ms"] is None and rep["f_gw_merger_Hz"] is None and rep["f2_Hz"] is None
    assert rep["f_gw_initial_Hz"] == pytest.approx(608.6, rel=0.015)
    assert rep["h22_peak"] > 0.0 and rep["quadrupole_phase"] is not None
