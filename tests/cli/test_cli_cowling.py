"""The Cowling pipeline from the command line: star, grid file, evolution, refusals."""

import json

import h5py
import pytest
from click.testing import CliRunner

from sphincs_cli import analyze, evolve
from sphincs_cli import id as id_cli

SCENE = "pipelines/scenes/tov-cowling.toml"
SMALL = ["grid.levels=2", "grid.points_per_level=16", "grid.outer_boundary=20.0",
         "hydro.neighbours=40", "scene.t_end=3.0", "output.snapshot_every=3.0"]


def invoke(cli, args):
    return CliRunner().invoke(cli.main, args, catch_exceptions=False)


@pytest.fixture(scope="module")
def star(tmp_path_factory):
    path = tmp_path_factory.mktemp("star") / "star.h5"
    r = invoke(id_cli, ["tov", "--eos", "polytrope", "--K", "100", "--gamma", "2", "--rho-c",
                        "1.28e-3", "--particles", "400", "--neighbours", "40", "-o", str(path)])
    assert r.exit_code == 0, r.output
    return path


def test_evolve_with_and_without_grid_file(star, tmp_path):
    out = tmp_path / "run"
    r = invoke(evolve, [SCENE, *SMALL, "--initial", str(star), "--out", str(out)])
    assert r.exit_code == 0, r.output
    # a star's progress reads in ms: t_end = 3 M is 0.01478 ms (3 x 4.925491 us)
    assert "/ 0.01478 ms, step" in r.output and "(0.01478 ms) after" in r.output
    with h5py.File(out / "snap_000000.h5") as h5:
        assert {"lapse", "mesh_level", "lorentz_factor", "div_r", "surface"} <= set(h5)
    assert (out / "snap_000000.xmf").is_file()  # the ParaView sidecar comes with the snapshot
    with h5py.File(star) as h5:
        alpha_c = h5["tov/alpha"][0]
    with h5py.File(out / "snap_000000.h5") as h5:
        # the particle nearest the centre sits within a smoothing length of it, where the
        # frozen lapse is the TOV central lapse to well below 1 %
        assert abs(h5["lapse"][...].min() / alpha_c - 1) < 5e-3
        assert 0 < h5["surface"][...].sum() < len(h5["surface"])
    r = invoke(analyze, ["run", str(out), "--json"])
    assert r.exit_code == 0, r.output
    health = json.loads(r.stdout)
    assert health["finite"] and health["baryon_number_drift"] == 0.0
    assert health["energy_drift"] < 1e-12 and health["con2prim_failed"] == 0
    assert health["surface_particles_final"] > 0 and health["outside_1p1R_final"] == 0
    (out / "scene.toml").write_text("not toml [")
    r = invoke(analyze, ["run", str(out), "--json"])
    assert r.exit_code == 2 and "scene.toml is missing or damaged" in r.output
    grid = tmp_path / "grid.nc"
    r = invoke(id_cli, ["grid", SCENE, *SMALL, "--star", str(star), "-o", str(grid)])
    assert r.exit_code == 0, r.output
    r = invoke(evolve, [SCENE, *SMALL, "--initial", str(star), "--out", str(tmp_path / "b"),
                        "--grid", str(grid)])
    assert r.exit_code == 0, r.output
    # a grid made for another mesh than the scene's is refused
    r = invoke(id_cli, ["grid", SCENE, "--star", str(star), "-o", str(grid)])
    assert r.exit_code == 0, r.output
    r = invoke(evolve, [SCENE, *SMALL, "--initial", str(star), "--out", str(tmp_path / "c"),
                        "--grid", str(grid)])
    assert r.exit_code == 2 and "points per level" in r.output


def test_refusals(star, tmp_path):
    r = invoke(evolve, [SCENE, *SMALL, "grid.outer_boundary=5.0", "--initial", str(star),
                        "--out", str(tmp_path / "a")])
    assert r.exit_code == 2 and "outside the mesh" in r.output
    r = invoke(evolve, [SCENE, *SMALL, "scene.spacetime=bssn", "--initial", str(star),
                        "--out", str(tmp_path / "a"), "--restart"])
    assert r.exit_code == 2 and "no checkpoint to restart from" in r.output


def test_help_lists_every_kind_of_scene():
    text = " ".join(invoke(evolve, ["--help"]).output.split())
    for kind in ('"minkowski"', '"cowling"', '"bssn" with a [vacuum] table',
                 '"bssn" with a star file as --initial'):
        assert kind in text
