"""`sphincs-analyze gw` end to end on run directories written here: psi4 modes of an analytic
outgoing l = 2 wave at three radii (the data contract of stages.io.gw_file), the particle
quadrupole of a circular binary, the strain file, the figure, and bad input."""

import json
from math import pi, sqrt

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from sphincs_cli import analyze
from stages.io.gw_file import QUADRUPOLE
from stages.io.timeseries import write_timeseries
from stages.physics.harmonics import modes_list
from stages.physics.quadrupole import quadrupole_acceleration

A, OMEGA, S, U0 = 1e-3, 0.2, 40.0, 300.0  # r h^22 = A e^{-(u-u0)^2/2s^2} e^{-i omega u}
RADII = (50.0, 100.0, 200.0)
CONVENTION = "psi4 = hdd_plus - i hdd_cross"


def invoke(args):
    return CliRunner().invoke(analyze.main, args, catch_exceptions=False)


def strain_and_derivatives(u):
    """H = r h^22 at null infinity and its first two derivatives."""
    v = u - U0
    g = np.exp(-(v**2) / (2 * S * S))
    e = A * np.exp(-1j * OMEGA * u)
    dg, d2g = -v / S**2 * g, (v**2 / S**4 - 1 / S**2) * g
    return g * e, (dg - 1j * OMEGA * g) * e, (d2g - 2j * OMEGA * dg - OMEGA**2 * g) * e


def psi4_22(t, r):
    """psi4^22 (not times r) of the outgoing flat-space l = 2 wave: r psi4 = H'' + 2 H'/r + 3 H/r^2
    (f1' = 2 f0, f2' = 3/2 f1; GW.md C.7), at u = t - r."""
    H, dH, d2H = strain_and_derivatives(t - r)
    return (d2H + 2 * dH / r + 3 * H / r**2) / r


def make_psi4_run(path, convention=CONVENTION, group=True, nan_from=None, fmt="sphincs-psi4"):
    """RUN/diagnostics.nc with a psi4 group: modes (2, +-2) of the wave (equatorial symmetry:
    X^{2,-2} = conj X^{22}), the others zero, t = 0..1000 every 0.5 (NaN from t = nan_from)."""
    t = np.arange(0.0, 1000.0 + 0.25, 0.5)
    path.mkdir(parents=True, exist_ok=True)
    diag = path / "diagnostics.nc"
    write_timeseries(diag, [{"time": tk, "step": i} for i, tk in enumerate(t)], {"scene": "test"})
    if not group:
        return path
    modes = modes_list(2)
    values = np.zeros((t.size, len(RADII), len(modes)), dtype=complex)
    for i, r in enumerate(RADII):
        values[:, i, modes.index((2, 2))] = psi4_22(t, r)
        values[:, i, modes.index((2, -2))] = np.conj(psi4_22(t, r))
    if nan_from is not None:
        values[t >= nan_from] = np.nan
    sign = -1.0 if convention.startswith("psi4 = -") else 1.0
    ds = xr.Dataset({"psi4_re": (("time", "radius", "mode"), sign * values.real),
                     "psi4_im": (("time", "radius", "mode"), sign * values.imag)},
                    coords={"time": t, "radius": np.array(RADII),
                            "l": ("mode", [l for l, _ in modes]), "m": ("mode", [m for _, m in modes])},
                    attrs={"format": fmt, "format_version": 1, "tetrad": "BCL-5.6",
                           "convention": convention, "adm_mass": 0.0, "units": "code"})
    ds.to_netcdf(diag, mode="a", group="psi4", engine="netcdf4")
    return path


@pytest.fixture(scope="module")
def psi4_run(tmp_path_factory):
    return make_psi4_run(tmp_path_factory.mktemp("gw") / "run")


def gw_json(run, *args):
    r = invoke(["gw", str(run), "--json", *args])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def energy_of_two_modes():
    """2 x int |H'|^2/(16 pi) du = 2 A^2 s sqrt(pi) (omega^2 + 1/(2 s^2)) / (16 pi)."""
    return 2 * A**2 * S * sqrt(pi) * (OMEGA**2 + 1 / (2 * S * S)) / (16 * pi)


def test_nakano_strain_amplitude_frequency_energy(psi4_run, tmp_path):
    plot, out = tmp_path / "gw.png", tmp_path / "strain.nc"
    rep = gw_json(psi4_run, "--plot", str(plot), "--out", str(out), "--distance", "40 Mpc")
    assert rep["extrapolation"] == "nakano" and rep["radius"] == 200.0 and rep["mass"] == 0.0
    by = {(m["l"], m["m"]): m for m in rep["modes"]}
    h22 = by[(2, 2)]
    # measured: amplitude 1 - 2e-6, peak time +4e-3, frequencies 0.2 within 1e-6
    assert h22["amplitude_max"] == pytest.approx(A, rel=1e-4)
    assert h22["t_amplitude_max"] == pytest.approx(U0, abs=0.5)
    assert h22["at_amplitude_max"]["omega"] == pytest.approx(OMEGA, rel=1e-4)
    assert h22["spectral_peak"]["omega"] == pytest.approx(OMEGA, rel=1e-4)
    assert h22["spectral_peak"]["f_kHz"] == pytest.approx(OMEGA / (2 * pi * 4.925491e-3), rel=1e-4)
    assert by[(2, -2)]["spectral_peak"]["omega"] == pytest.approx(-OMEGA, rel=1e-4)
    assert h22["omega0"] == pytest.approx(0.25 * OMEGA, rel=0.05)  # 0.25 x the psi4 peak
    assert h22["omega0_error"] < 1e-5
    assert h22["extrapolation_error"] < 1e-2  # Nakano at 50 and 100 against 200
    assert by[(2, 0)]["amplitude_max"] == 0.0 and by[(2, 0)]["energy"] == 0.0
    assert rep["energy_total"] == pytest.approx(energy_of_two_modes(), rel=1e-3)
    # on the z axis only the (2, 2) mode is seen: |r h| = A -2Y_22(0) = A sqrt(5/4 pi)
    ob = rep["observer"]
    assert ob["amplitude_max"] == pytest.approx(A * sqrt(5 / (4 * pi)), rel=1e-4)
    assert ob["distance_Mpc"] == pytest.approx(40.0, rel=1e-12)
    d_msun = 40e6 * 3.0856775814913673e18 / 1.4766250e5
    assert ob["amplitude_max_at_distance"] == pytest.approx(ob["amplitude_max"] / d_msun, rel=1e-6)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with xr.open_dataset(out, engine="netcdf4") as ds:
        assert ds.attrs["format"] == "sphincs-strain" and ds.attrs["extrapolation"] == "nakano"
        assert list(ds["l"].values) == [2] * 5 and list(ds["m"].values) == [-2, -1, 0, 1, 2]
        rh = ds["strain_re"].values + 1j * ds["strain_im"].values
        H = strain_and_derivatives(ds["time"].values)[0]
        keep = np.abs(ds["time"].values - U0) < 4 * S
        assert np.max(np.abs(rh[keep, 4] - H[keep])) < 1e-4 * A
        assert np.max(np.hypot(ds["h_plus"], ds["h_cross"])) == pytest.approx(ob["amplitude_max"])
        assert "h_plus_at_distance" in ds and "omega0" in ds.attrs


def test_extrapolation_methods_and_observer(psi4_run):
    poly = gw_json(psi4_run, "--extrapolate", "polynomial", "--modes", "2,2;2,-2")
    assert [(m["l"], m["m"]) for m in poly["modes"]] == [(2, 2), (2, -2)]
    assert poly["modes"][0]["amplitude_max"] == pytest.approx(A, rel=1e-4)
    raw = gw_json(psi4_run, "--extrapolate", "none", "--radius", "100")
    # r h at r = 100 keeps 2 int H dt/r ~ 2i H/(omega r): a phase error of 0.1 rad, the amplitude
    # only at second order (|1 + 2i/(omega r) - 3/(omega r)^2| = 0.9975; measured 0.9974); the
    # spread between the radii (0.1 of the peak against r = 50) shows it
    h22 = raw["modes"][4]
    assert 0.996 < h22["amplitude_max"] / A < 0.999
    assert h22["extrapolation_error"] > 0.05
    cyclic = gw_json(psi4_run, "--omega0", "1.6 kHz", "--modes", "2,2")  # omega0 = 2 pi f
    assert cyclic["modes"][0]["omega0"] == pytest.approx(2 * pi * 1.6 * 4.925491e-3, rel=1e-6)
    assert cyclic["modes"][0]["amplitude_max"] == pytest.approx(A, rel=1e-4)
    # in the equatorial plane the (2, +-2) modes add up to a real sum: no cross polarisation
    side = gw_json(psi4_run, "--theta", str(pi / 2))
    assert side["observer"]["h_cross_max"] < 1e-9 * side["observer"]["h_plus_max"]
    assert side["observer"]["h_plus_max"] == pytest.approx(2 * sqrt(5 / (64 * pi)) * A, rel=1e-3)


def test_flipped_sign_convention_flips_the_strain(tmp_path):
    base = gw_json(make_psi4_run(tmp_path / "a"), "--modes", "2,2", "--theta", "0.3")
    flipped = gw_json(make_psi4_run(tmp_path / "b", "psi4 = -(hdd_plus - i hdd_cross)"),
                      "--modes", "2,2", "--theta", "0.3")
    assert flipped["modes"][0]["amplitude_max"] == pytest.approx(base["modes"][0]["amplitude_max"],
                                                                 rel=1e-12)
    r = invoke(["gw", str(make_psi4_run(tmp_path / "b"))])
    assert r.exit_code == 0 and "radiated energy" in r.output


def make_binary_run(path, m1=1.4, m2=1.2, sep=40.0, n_orbits=3, n=1200):
    """A particle run's diagnostics.nc with the quadrupole rows of a circular binary."""
    omega = sqrt((m1 + m2) / sep**3)
    masses = np.array([m1, m2])
    rho = np.array([m2, m1]) / (m1 + m2) * sep
    rows = []
    for i, t in enumerate(np.linspace(0.0, n_orbits * 2 * pi / omega, n)):
        ang = omega * t + np.array([0.0, pi])
        x = np.stack([rho * np.cos(ang), rho * np.sin(ang), np.zeros(2)], -1)
        v = omega * np.stack([-x[:, 1], x[:, 0], np.zeros(2)], -1)
        iddot = quadrupole_acceleration(masses, x, v, -omega**2 * x)
        rows.append({"time": t, "step": i, **dict(zip(QUADRUPOLE, iddot, strict=True))})
    path.mkdir(parents=True, exist_ok=True)
    write_timeseries(path / "diagnostics.nc", rows, {"scene": "binary"})
    return path, omega, m1 * m2 / (m1 + m2), sep


def test_quadrupole_source_gives_the_binary_strain_and_peters_luminosity(tmp_path):
    run, omega, mu, sep = make_binary_run(tmp_path / "bin")
    rep = gw_json(run, "--source", "quadrupole")
    h22 = rep["modes"][4]
    assert (h22["l"], h22["m"]) == (2, 2) and rep["time"] == "coordinate t"
    assert h22["amplitude_max"] == pytest.approx(8 * sqrt(pi / 5) * mu * sep**2 * omega**2,
                                                 rel=1e-12)
    assert h22["instantaneous_max"]["omega"] == pytest.approx(2 * omega, rel=1e-10)
    assert h22["spectral_peak"]["omega"] == pytest.approx(2 * omega, rel=2e-3)
    # Peters' quadrupole luminosity 32/5 mu^2 a^4 Omega^6 over the span, times the factor
    # (sin x / x)^2, x = 2 Omega dt, that the second-order differences of the news leave
    # (1 - 3.3e-4 here)
    span = 3 * 2 * pi / omega
    x = 2 * omega * span / 1199
    assert rep["energy_total"] == pytest.approx(
        32 / 5 * mu**2 * sep**4 * omega**6 * span * (np.sin(x) / x) ** 2, rel=1e-5)


@pytest.mark.parametrize("args,match", [
    (["--radius", "77"], "the radii are 50, 100, 200"),
    (["--modes", "3,3"], "mode 3,3 is not in"),
    (["--modes", "2;x"], "--modes must be 'l,m;l,m;...'"),
    (["--omega0", "0.005"], "shorter than two periods"),
    (["--extrapolate", "polynomial", "--radius", "100"], "uses every radius"),
    (["--source", "quadrupole"], "holds no quadrupole data"),
    (["--omega0", "0.1", "--f-cut", "0.3"], "not both"),
    (["--distance", "-3 Mpc"], "must be positive"),
])
def test_bad_input_is_one_sentence(psi4_run, args, match):
    r = invoke(["gw", str(psi4_run), *args])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert match in r.stderr, r.stderr


def test_runs_without_psi4_or_with_a_foreign_convention(tmp_path):
    for run, match in ((make_psi4_run(tmp_path / "plain", group=False),
                        "holds no psi4 data: add a [gw] table to the scene"),
                       (make_psi4_run(tmp_path / "odd", convention="psi4 = hdd_plus"),
                        "unknown sign convention"),
                       (make_psi4_run(tmp_path / "nan", nan_from=700.0),
                        "is not finite from t = 700 on"),
                       (make_psi4_run(tmp_path / "alien", fmt="kuibit"),
                        "this program reads sphincs-psi4 version 1"),
                       (tmp_path / "missing", "does not exist")):
        r = invoke(["gw", str(run)])
        assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert match in r.stderr, r.stderr
    r = invoke(["gw", str(make_binary_run(tmp_path / "bin")[0]), "--source", "quadrupole",
                "--omega0", "0.1"])
    assert r.exit_code == 2 and "applies to psi4" in r.stderr
