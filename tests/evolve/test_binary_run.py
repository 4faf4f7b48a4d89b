"""A binary neutron star evolved from LORENE data (issue 19): a small binary (300 particles per
star, 3 levels of 24 points in bitant symmetry) on the 9x7x4 LORENE solution, a few coupled
steps from the particle file of `sphincs-id bns`.

What the physics fixes: the baryon number of the particles is exact; the orbit diagnostics give
the LORENE separation of the baryon centres and the phase of a binary on the x axis; the first
constraint norms are those of `sphincs-analyze id` (the same particles mapped on the same mesh,
with the metric interpolated instead of LORENE's own at the particles); a run in two pieces
ends bit for bit where one run ends. Bad input (a mesh symmetry the orbit lacks, stars beyond
the finest level, a particle file without its metric, psi4 inside the matter) is refused in one
sentence with exit 2.
"""

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from sphincs_cli import evolve as evolve_cli
from sphincs_cli import id as id_cli
from stages.io.grid_file import read_grid, write_grid
from stages.io.timeseries import read_timeseries
from stages.physics import units
from stages.spacetime.bssn_evolution import BSSNEvolution

ROOT = Path(__file__).resolve().parents[2]
SCENE = str(ROOT / "pipelines" / "scenes" / "bns-merger.toml")
# the mesh of the particle file's grid (sphincs-id bns' default layout for 24 points: 3
# levels, outer boundary 4 separations) and a short run
MESH = ["grid.levels=3", "grid.points_per_level=24", "grid.symmetry='bitant'",
        "hydro.neighbours=40", "bssn.subcycling=false", "scene.t_end=3.0",
        "output.diagnostics_every=0.0", "output.snapshot_every=10.0",
        "output.checkpoint_every=1.5", "gw.radii=[50.0, 60.0]", "output.adm_radii=[50.0, 75.0]"]


def invoke(cli, args):
    return CliRunner().invoke(cli.main, args, catch_exceptions=False)


@pytest.fixture(scope="module")
def small_binary(binary9, tmp_path_factory):
    resu, _ = binary9
    out = tmp_path_factory.mktemp("small_binary") / "bns.h5"
    r = invoke(id_cli, ["bns", "--lorene", str(resu), "--particles", "600", "--neighbours", "40",
                        "--apm-iterations", "5", "--equatorial-symmetry", "--points", "24",
                        "--json", "-o", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    return out, summary["outer"], summary


def _mesh(outer):
    return [*MESH, f"grid.outer_boundary={outer!r}"]


@pytest.fixture(scope="module")
def binary_run(small_binary, tmp_path_factory):
    path, outer, _ = small_binary
    run = tmp_path_factory.mktemp("binary_run") / "run"
    r = invoke(evolve_cli, [SCENE, *_mesh(outer), "--initial", str(path), "--out", str(run)])
    assert r.exit_code == 0, r.output
    assert "binary: M_ADM" in r.output and "constraints at t = 0: H_L2" in r.output
    return run


def test_binary_run_conserves_baryons_and_follows_the_orbit(binary_run, small_binary):
    ds = read_timeseries(binary_run / "diagnostics.nc")
    nu = ds["baryon_number"].values
    assert np.all(nu == nu[0])
    path, _, summary = small_binary
    figs = read_grid(path.with_suffix(".nc"))[3]
    assert nu[0] == pytest.approx(summary["lorene"]["mass1_b"] + summary["lorene"]["mass2_b"],
                                  rel=1e-12)
    for name in ("H_L2", "M_L2", "min_lapse_mesh", "separation", "max_density"):
        assert np.all(np.isfinite(ds[name].values)), name
    # the baryon centres sit on the x axis, as far apart as LORENE's stars' mass centres
    sep = units.lorene_km_to_code(float(figs["lorene_dist_mass"]))
    assert ds["separation"].values[0] == pytest.approx(sep, rel=0.02)
    assert abs(ds["orbital_phase"].values[0]) < 1e-2
    assert abs(ds["star1_z"].values[0]) < 1e-2 and ds["star1_x"].values[0] < 0.0
    # the orbit turns anticlockwise (LORENE's Omega about +z) within a few M
    assert ds["orbital_phase"].values[-1] > ds["orbital_phase"].values[0]
    assert (binary_run / "binary.h5").is_file() and not (binary_run / "star.h5").exists()
    # the conformal factor's flux at r = 75 is LORENE's M_ADM (measured 3.0026 against 3.0007)
    m_adm = summary["lorene"]["mass_adm"]
    assert ds["M_psi_r75"].values[0] == pytest.approx(m_adm, rel=2e-3)
    assert np.all(np.isfinite(ds["J_adm_r75"].values))


def test_binary_run_starts_with_the_constraints_of_the_initial_data(binary_run, small_binary):
    """Measured: H_L2 4.0305e-5 against 4.0295e-5, M_L2 6.3068e-6 against 6.3076e-6 (the id's
    densities from LORENE's metric at the particles, the run's from the interpolated one)."""
    _, _, summary = small_binary
    ds = read_timeseries(binary_run / "diagnostics.nc")
    of_id = summary["checks"]["constraints"]["particle_matter"]
    for name in ("H_L2", "M_L2"):
        assert ds[name].values[0] == pytest.approx(of_id[name], rel=0.01), name


def test_binary_run_restarts_bit_for_bit(binary_run, small_binary, tmp_path):
    path, outer, _ = small_binary
    piece = tmp_path / "run"
    r = invoke(evolve_cli, [SCENE, *_mesh(outer), "scene.t_end=1.5", "--initial", str(path),
                            "--out", str(piece)])
    assert r.exit_code == 0, r.output
    r = invoke(evolve_cli, [SCENE, *_mesh(outer), "--restart", "--out", str(piece)])
    assert r.exit_code == 0, r.output
    with h5py.File(binary_run / "checkpoint.h5") as a, h5py.File(piece / "checkpoint.h5") as b:
        assert float(a.attrs["time"]) == float(b.attrs["time"])
        for key in ("position", "S", "e_hat"):
            assert np.array_equal(a[key][...], b[key][...]), key


def test_a_driver_at_rest_at_the_initial_state_keeps_lorenes_shift(binary_run, small_binary,
                                                                   tmp_path):
    """bssn.shift_rest = 'initial': the Gamma driver rests at LORENE's shift, which the
    integrated driver (rest point zero) removes at the rate C eta; in two pieces the run ends
    bit for bit where one run does (the rest point read back from gauge_rest.nc)."""
    path, outer, _ = small_binary
    rest = [SCENE, *_mesh(outer), "bssn.shift_rest='initial'"]
    whole, piece = tmp_path / "whole", tmp_path / "piece"
    for args in ([*rest, "--initial", str(path), "--out", str(whole)],
                 [*rest, "scene.t_end=1.5", "--initial", str(path), "--out", str(piece)],
                 [*rest, "--restart", "--out", str(piece)]):
        r = invoke(evolve_cli, args)
        assert r.exit_code == 0, r.output
    with h5py.File(whole / "checkpoint.h5") as a, h5py.File(piece / "checkpoint.h5") as b:
        for key in ("position", "S", "e_hat"):
            assert np.array_equal(a[key][...], b[key][...]), key
    _, fields, beta0, _ = read_grid(whole / "gauge_rest.nc")
    assert fields[:3] == ["beta_x", "beta_y", "beta_z"]
    finest = -1
    change = {}
    for name, run in (("rest", whole), ("zero", binary_run)):
        _, names, u, attrs = read_grid(run / "metric.nc")
        assert float(attrs["time"]) == 3.0
        shift = u[finest, names.index("beta_x"):names.index("beta_x") + 3]
        change[name] = np.abs(shift - beta0[finest, :3]).max()
    top = np.abs(beta0[finest, :3]).max()
    # the integrated driver: 1 - exp(-C eta t) = 0.89 of the shift gone by t = 3 (measured
    # 0.078 of 0.092); at rest at it 0.0010
    assert change["zero"] > 0.5 * top and change["rest"] < 0.05 * top, (change, top)


def _corotating(path, out, omega, turn_velocities):
    """A copy of the particle and grid files in coordinates turning at omega about z: beta' =
    beta + omega z x r on every level and, if turn_velocities, v' = v - omega z x r (the
    particles' U, and so their S, unchanged); no LORENE solution named, so the grid file is
    the metric."""
    out.mkdir()
    layout, fields, data, attrs = read_grid(path.with_suffix(".nc"))
    data = np.array(data)
    for level in range(layout.levels):
        x, y, _ = layout.coordinates(level)
        data[level, fields.index("beta_x")] -= omega * y + 0.0 * x
        data[level, fields.index("beta_y")] += omega * x + 0.0 * y
    write_grid(out / "bns.nc", layout, fields, data, attrs)
    shutil.copy(path, out / "bns.h5")
    with h5py.File(out / "bns.h5", "r+") as h5:
        x, v = h5["position"][:], h5["velocity"][:]
        if turn_velocities:
            v[:, 0] += omega * x[:, 1]
            v[:, 1] -= omega * x[:, 0]
        h5["velocity"][...] = v
        h5.attrs["lorene_resu"] = "none"
    return out / "bns.h5"


def test_on_lorenes_metric_held_the_corotating_stars_stay_in_place(small_binary, tmp_path,
                                                                    monkeypatch):
    """LORENE's binary is helically symmetric: in coordinates turning at its Omega its metric
    is stationary and its stars stand still. With that metric held (the BSSN rate zero) the
    particles, their gravity and LORENE's velocities alone decide whether they do: a check of
    the particle side of the orbit that no coordinate effect of the evolving gauge enters.
    The same run with the inertial velocities kept shows what a velocity error of Omega r
    does. Measured over 20 M: separation change 0.023 M, phase 5.8e-4 rad against 1.24 M and
    0.17 rad with the velocities unturned (on the 42 km binary, 2 x 3000 particles, over 91 M:
    28.423 -> 28.414 M, omega' below 3e-5 against Omega = 0.0100)."""
    path, outer, _ = small_binary
    omega = float(read_grid(path.with_suffix(".nc"))[3]["lorene_omega_code"])
    monkeypatch.setattr(BSSNEvolution, "rhs", lambda self, u, out, sources=None, first=0:
                        out.fill(0.0) or out)
    moved = {}
    for turned in (True, False):
        start = _corotating(path, tmp_path / f"turned_{turned}", omega, turned)
        run = start.parent / "run"
        r = invoke(evolve_cli, [SCENE, *_mesh(outer), "scene.t_end=20.0", "--initial", str(start),
                                "--out", str(run)])
        assert r.exit_code == 0, r.output
        ds = read_timeseries(run / "diagnostics.nc")
        sep, phase = ds["separation"].values, np.unwrap(ds["orbital_phase"].values)
        moved[turned] = (np.abs(sep - sep[0]).max(), np.abs(phase - phase[0]).max())
    assert moved[True][0] < 0.05 and moved[True][1] < 0.003, moved
    assert moved[False][0] > 20 * moved[True][0] and moved[False][1] > 10 * moved[True][1], moved


@pytest.mark.parametrize("extra, words", [
    (["grid.symmetry='octant'"], "not symmetric under x -> -x"),
    (["grid.levels=4"], "beyond the finest level's half-width"),
    (["gw.radii=[10.0]"], "must lie outside the matter"),
    (["hydro.neighbours=60"], "were placed for 40 SPH neighbours"),
])
def test_bad_binary_scenes_are_one_sentence(small_binary, tmp_path, extra, words):
    path, outer, _ = small_binary
    r = invoke(evolve_cli, [SCENE, *_mesh(outer), *extra, "--initial", str(path),
                            "--out", str(tmp_path / "run")])
    assert r.exit_code == 2 and words in r.output, r.output
    assert "Traceback" not in r.output and not (tmp_path / "run" / "checkpoint.h5").exists()


def test_binary_without_its_metric_is_one_sentence(small_binary, tmp_path):
    path, outer, _ = small_binary
    alone = tmp_path / "alone.h5"
    shutil.copy(path, alone)
    with h5py.File(alone, "a") as h5:
        h5.attrs["lorene_resu"] = str(tmp_path / "gone" / "resu.d")
    r = invoke(evolve_cli, [SCENE, *_mesh(outer), "--initial", str(alone),
                            "--out", str(tmp_path / "run")])
    assert r.exit_code == 2 and "has no metric for this mesh" in r.output, r.output


def test_binary_is_refused_by_a_cowling_scene(small_binary, tmp_path):
    path, _, _ = small_binary
    r = invoke(evolve_cli, [str(ROOT / "pipelines" / "scenes" / "tov-cowling.toml"), "--initial", str(path),
                            "--out", str(tmp_path / "run")])
    assert r.exit_code == 2 and "only a bssn scene evolves" in r.output, r.output


@pytest.fixture(scope="module")
def sly_binary(tmp_path_factory):
    """The SLy binary (piecewise polytrope, 2 x 1.3 Msun) by LORENE at 9x7x4 and 2 x 300
    particles on the same small mesh (about 1 min)."""
    from tests.conftest import NO_LORENE

    if NO_LORENE is not None:
        pytest.skip(f"LORENE not installed ({NO_LORENE})")
    out = tmp_path_factory.mktemp("sly_binary") / "bns.h5"
    r = invoke(id_cli, ["bns", "--eos", "SLy", "--baryon-mass", "1.4232", "--separation", "45km",
                        "--resolution", "9", "--particles", "600", "--neighbours", "40",
                        "--apm-iterations", "5", "--equatorial-symmetry", "--points", "24",
                        "--json", "-o", str(out)])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    return out, summary["outer"], summary


def test_piecewise_polytrope_binary_runs(sly_binary, tmp_path):
    """Measured: the first H_L2 4.73e-5 against the id's 5.04e-5 (2.6 finest points per
    isotropic radius of these stars), M_psi at r = 75 2.5610 against LORENE's M_ADM 2.5621."""
    path, outer, summary = sly_binary
    with h5py.File(path) as h5:
        assert json.loads(h5["eos"].attrs["parameters"])["gammas"] == [3.005, 2.988, 2.851]
    run = tmp_path / "run"
    scene = str(ROOT / "pipelines" / "scenes" / "bns-merger-sly.toml")
    r = invoke(evolve_cli, [scene, *_mesh(outer), "--initial", str(path), "--out", str(run)])
    assert r.exit_code == 0, r.output
    ds = read_timeseries(run / "diagnostics.nc")
    nu = ds["baryon_number"].values
    assert np.all(nu == nu[0]) and np.all(np.isfinite(ds["H_L2"].values))
    of_id = summary["checks"]["constraints"]["particle_matter"]["H_L2"]
    assert ds["H_L2"].values[0] == pytest.approx(of_id, rel=0.1)
    assert ds["M_psi_r75"].values[0] == pytest.approx(summary["lorene"]["mass_adm"], rel=2e-3)
