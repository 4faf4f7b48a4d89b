"""Apparent horizons from the command line: a [horizons] table in a vacuum scene, the
kerr-schild data kind at t_end = 0, the puncture's horizon during a run and across a restart,
`sphincs-analyze horizons`, and the refusals."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sphincs_cli import analyze, evolve
from stages.io.timeseries import read_timeseries
from stages.spacetime import kerr_schild as ks
from stages.spacetime.horizon import GROUP

PUNCTURE = "pipelines/scenes/bssn-puncture.toml"
SMALL_PUNCTURE = ["grid.levels=4", "grid.points_per_level=24", "grid.outer_boundary=12.0",
                  "vacuum.mass_radius=5.0", "output.diagnostics_every=0.5"]
KERR = ["vacuum.data='kerr-schild'", "vacuum.spin=0.6", "grid.levels=2",
        "grid.points_per_level=32", "grid.outer_boundary=8.0", "grid.symmetry='bitant'",
        "scene.t_end=0", "horizons.guess_radius=2.5", "horizons.l_max=8",
        "vacuum.mass_radius=0"]


def invoke(cli, args):
    return CliRunner().invoke(cli.main, args, catch_exceptions=False)


def test_kerr_schild_data_set_has_its_horizon(tmp_path):
    """scene.t_end = 0 finds the horizon of the data set: area 8 pi M r+, chi = 0.6 by both
    measures, the Christodoulou mass 1."""
    r = invoke(evolve, [PUNCTURE, *KERR, "--out", str(tmp_path / "ks")])
    assert r.exit_code == 0, r.output
    r = invoke(analyze, ["horizons", str(tmp_path / "ks"), "--json", "--plot",
                         str(tmp_path / "h.png")])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["found"] and rep["time"] == 0.0 and rep["finds"] == 1
    assert abs(rep["area"] / (8 * np.pi * ks.horizon_radius(1.0, 0.6)) - 1) < 1e-4
    assert abs(rep["chi"] - 0.6) < 1e-3 and abs(rep["chi_flat"] - 0.6) < 1e-3
    assert abs(rep["M_christodoulou"] - 1) < 1e-4 and rep["residual"] < 1e-3
    assert {"time", "found", "area", "M_irr", "chi", "chi_flat", "M_christodoulou", "centre",
            "radius_mean", "residual", "series"} <= set(rep)
    assert (tmp_path / "h.png").stat().st_size > 0


def test_puncture_records_its_horizon_and_a_restart_keeps_the_record(tmp_path):
    """Every 1 M on the puncture (finest dx = M/4): the irreducible mass stays near 1 while
    the gauge moves the horizon out in coordinates; a restart at 2 M continues the record."""
    base = [PUNCTURE, *SMALL_PUNCTURE, "horizons.every=1.0", "horizons.guess_radius=0.6",
            "output.checkpoint_every=2.0", "output.snapshot_every=4.0"]
    assert invoke(evolve, [*base, "scene.t_end=4.0", "--out", str(tmp_path / "a")]).exit_code == 0
    assert invoke(evolve, [*base, "scene.t_end=2.0", "--out", str(tmp_path / "b")]).exit_code == 0
    r = invoke(evolve, [*base, "scene.t_end=4.0", "--out", str(tmp_path / "b"), "--restart"])
    assert r.exit_code == 0, r.output
    a, b = (read_timeseries(tmp_path / d / "diagnostics.nc", GROUP) for d in "ab")
    assert list(a["time"].values) == list(b["time"].values) == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert np.all(a["found"].values == 1)
    assert np.abs(a["M_irr"].values - 1).max() < 0.02
    assert np.allclose(a["area"].values, b["area"].values, rtol=1e-6)
    assert a["radius_mean"].values[-1] > a["radius_mean"].values[0]


@pytest.mark.parametrize("overrides,message", [
    (["vacuum.spin=1.2"], "vacuum.spin must be in (-1, 1)"),
    (["horizons.lapse_below=0"], "horizons.lapse_below must be in (0, 1]"),
    (["horizons.centre=[20.0, 0.0, 0.0]"], "must lie on the mesh"),
    (["horizons.centre=[0.0, 0.0, 0.5]"], "on its mirror planes"),
    (["horizons.centre=[0.0, 0.0]"], "three coordinates"),
    (["vacuum.mass_radius=9.0"], "vacuum.mass_radius = 9 must lie inside"),
])
def test_bad_horizon_input_is_one_sentence(tmp_path, overrides, message):
    r = invoke(evolve, [PUNCTURE, *KERR, *overrides, "--out", str(tmp_path / "r")])
    assert r.exit_code == 2 and message in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_a_finder_that_fails_says_so_and_the_run_goes_on(tmp_path):
    """Flat space has no horizon: every find is recorded as not found, the run completes."""
    r = invoke(evolve, [PUNCTURE, *KERR, "vacuum.data='noise'", "vacuum.amplitude=0",
                        "bssn.boundary='periodic'", "grid.levels=1", "grid.symmetry='none'",
                        "--out", str(tmp_path / "flat")])
    assert r.exit_code == 0, r.output
    rep = json.loads(invoke(analyze, ["horizons", str(tmp_path / "flat"), "--json"]).stdout)
    assert not rep["found"] and rep["failures"] == 1 and rep["first_found_time"] is None
