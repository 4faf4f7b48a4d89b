"""`sphincs-analyze ejecta` end to end: JSON, table, NetCDF series, plot, bad input."""

import json

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from sphincs_cli import analyze
from stages.analyze.ejecta import V_MIN
from tests.analyze.test_ejecta import flat_set, snapshot, write


def invoke(args):
    return CliRunner().invoke(analyze.main, ["ejecta", *args], catch_exceptions=False)


@pytest.fixture
def run(tmp_path):
    """Two snapshots: everything at rest and cold at t = 0, then the four groups of flat_set
    (0.17 Msun geodesically unbound with the default floor) at t = 1.5."""
    last = flat_set()
    m = len(last["baryon_number"])
    rest = snapshot(np.ones(m), np.full(m, 1e-9), np.zeros((m, 3)), last["baryon_number"],
                    last["position"], extra={"Ye": last["Ye"]})
    out = tmp_path / "run"
    out.mkdir()
    write(out / "snap_000000.h5", rest)
    write(out / "snap_000005.h5", last, time=1.5, step=5)
    return out


def test_json_series_and_plot(run, tmp_path):
    nc, png = tmp_path / "ejecta.nc", tmp_path / "ejecta.png"
    r = invoke([str(run), "--json", "--out", str(nc), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["v_min"] == V_MIN and rep["criterion"] == "geodesic" and rep["time"] == 1.5
    assert rep["M_ej_geodesic"] == pytest.approx(0.17, rel=1e-14)  # the fast and slow groups
    assert rep["M_ej_bernoulli"] == pytest.approx(rep["M_total"], rel=1e-14)  # all, h > 1
    assert rep["n_unbound"] == 5
    assert rep["v_ej_mean"] == pytest.approx((0.09 * 0.52 + 0.08 * 5e-4) / 0.17, rel=1e-12)
    assert rep["series"]["time"] == [0.0, 1.5]
    assert rep["series"]["M_ej_geodesic"][0] == 0.0 and rep["series"]["v_ej_mean"][0] is None
    assert rep["units"]["mass"].startswith("Msun") and rep["units"]["velocity"] == "c"
    for h in rep["histograms"].values():
        assert len(h["edges"]) == len(h["mass"]) + 1
    assert rep["histograms"]["Ye"]["mean"] == pytest.approx((0.09 * 0.3 + 0.08 * 0.4) / 0.17)
    assert rep["origin"]["n_found"] == 5 and rep["origin"]["r_mean"] == pytest.approx(10.0)
    ds = xr.open_dataset(nc, engine="netcdf4")
    assert ds["time"].values.tolist() == [0.0, 1.5] and ds.attrs["format"] == "sphincs-ejecta"
    np.testing.assert_allclose(ds["M_ej_geodesic"].values, [0.0, 0.17], rtol=1e-14)
    assert ds["M_ej_bernoulli"].attrs["units"] == "Msun (baryon mass)"
    assert ds["v_ej_mean"].attrs["units"] == "c" and "ms" in ds["time"].attrs["units"]
    ds.close()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_options_and_table(run):
    snap = run / "snap_000005.h5"
    r = invoke([str(snap), "--json", "--criterion", "bernoulli", "--v-min", "1e-3",
                "--tracer", "specific_internal_energy"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["n_snapshots"] == 1 and rep["n_unbound"] == 7  # hot at rest + fast
    assert rep["histograms"]["specific_internal_energy"]["mean"] == pytest.approx(
        (0.08 * 0.5 + 0.09 * 1e-9) / 0.17, rel=1e-12)
    r = invoke([str(run)])
    assert r.exit_code == 0, r.output
    assert "M_ej geodesic  0.17 Msun (5 particles)" in r.stdout
    assert "M_ej Bernoulli" in r.stdout and "tracer Ye" in r.stdout


def test_bad_input_is_one_sentence(run, tmp_path):
    (tmp_path / "empty").mkdir()
    foreign = tmp_path / "foreign.h5"
    foreign.write_text("not a particle file")
    cases = [([str(tmp_path / "empty")], "holds no snapshot"),
             ([str(foreign)], "not a readable HDF5 file"),
             ([str(run), "--tracer", "Xe"], "no per-particle float dataset 'Xe'"),
             ([str(run), "--v-min", "1.5"], "v_min must lie in [0, 1)")]
    for args, match in cases:
        out = tmp_path / "e.nc"
        r = invoke([*args, "--out", str(out)])
        assert r.exit_code == 2, (args, r.output)
        assert match in r.stderr and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)
        assert not out.exists()
