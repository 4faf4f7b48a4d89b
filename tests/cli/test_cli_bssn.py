"""Vacuum bssn scenes from the command line: outputs, convergence, restarts, failures, refusals."""

import json

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from sphincs_cli import analyze, evolve
from stages.errors import SimulationError
from stages.evolve.vacuum_driver import VacuumRun
from stages.io.grid_file import read_grid
from stages.io.scene import load_scene

GAUGE = "pipelines/scenes/bssn-gauge-wave.toml"
PUNCTURE = "pipelines/scenes/bssn-puncture.toml"
SMALL_PUNCTURE = ["grid.levels=3", "grid.points_per_level=16", "grid.outer_boundary=16.0",
                  "vacuum.mass_radius=6.0", "output.diagnostics_every=0"]


def invoke(cli, args):
    return CliRunner().invoke(cli.main, args, catch_exceptions=False)


def test_gauge_wave_outputs_and_convergence(tmp_path):
    runs = []
    for n in (12, 24, 48):
        out = tmp_path / f"run_{n}"
        r = invoke(evolve, [GAUGE, f"grid.points_per_level={n}", "vacuum.amplitude=0.1",
                            "scene.t_end=0.125", "output.snapshot_every=0.125",
                            "output.diagnostics_every=0.025", "--out", str(out)])
        assert r.exit_code == 0, r.output
        runs.append(str(out))
    # snapshots are grid files xarray opens per level, with coordinates and the constraint
    with xr.open_dataset(tmp_path / "run_12" / "grid_000000.nc", group="level_00") as ds:
        assert {"W", "alpha", "H"} <= set(ds) and ds["x"].attrs["units"].startswith("Msun")
        assert ds["alpha"].sizes == {"z": 12, "y": 12, "x": 20}
    with xr.open_dataset(tmp_path / "run_12" / "diagnostics.nc") as ds:
        assert {"H_L2", "M_L2", "G_L2", "min_lapse", "solution_error"} <= set(ds)
        assert ds["time"].values[-1] == pytest.approx(0.125)
    r = invoke(analyze, ["constraints", *runs, "--json", "--plot", str(tmp_path / "c.png")])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["convergence_order"] > 3.6
    assert rep["convergence"]["solution_error"]["convergence_order"] > 3.6
    assert all(run["stable"] for run in rep["runs"]) and (tmp_path / "c.png").stat().st_size > 0


@pytest.mark.parametrize("subcycling", ["false", "true"])
def test_restart_continues_exactly(tmp_path, subcycling):
    straight, split = tmp_path / "straight", tmp_path / "split"
    base = [PUNCTURE, *SMALL_PUNCTURE, "output.checkpoint_every=0.5", "output.snapshot_every=1.0",
            f"bssn.subcycling={subcycling}"]
    assert invoke(evolve, [*base, "scene.t_end=1.0", "--out", str(straight)]).exit_code == 0
    assert invoke(evolve, [*base, "scene.t_end=0.5", "--out", str(split)]).exit_code == 0
    r = invoke(evolve, [*base, "scene.t_end=1.0", "--out", str(split), "--restart"])
    assert r.exit_code == 0, r.output
    a, b = (read_grid(d / "checkpoint.nc") for d in (straight, split))
    assert a[3]["time"] == b[3]["time"] and np.array_equal(a[2], b[2])
    with xr.open_dataset(straight / "diagnostics.nc") as da, \
            xr.open_dataset(split / "diagnostics.nc") as db:
        assert np.array_equal(da["time"].values, db["time"].values)
        assert np.allclose(da["H_L2"].values, db["H_L2"].values, rtol=1e-12, atol=0)
        assert abs(da["adm_mass"].values[-1] - 1.0) < 0.03


def test_subcycled_run_steps_at_the_coarsest_levels_dt_and_lands_on_output_times(tmp_path):
    """bssn.subcycling = true: a step is courant dx_0 (0.25 x 2.0 on this mesh), cut short to
    land on the snapshot at 0.7 and on t_end, and the run ends where the unsubcycled
    one does, its constraints within 5 %."""
    out = {}
    for on in ("false", "true"):
        out[on] = tmp_path / on
        r = invoke(evolve, [PUNCTURE, *SMALL_PUNCTURE, f"bssn.subcycling={on}", "scene.t_end=1.0",
                            "output.snapshot_every=0.7", "--out", str(out[on])])
        assert r.exit_code == 0, r.output
    assert "subcycled in time" in invoke(evolve, [PUNCTURE, "bssn.subcycling=true",
                                                   "--check-config"]).output
    times = [float(read_grid(p)[3]["time"]) for p in sorted(out["true"].glob("grid_*.nc"))]
    assert times == pytest.approx([0.0, 0.7])
    with xr.open_dataset(out["true"] / "diagnostics.nc") as sub, \
            xr.open_dataset(out["false"] / "diagnostics.nc") as plain:
        assert sub["time"].values == pytest.approx([0.0, 0.5, 0.7, 1.0])
        assert sub["dt"].values[:-1] == pytest.approx([0.5, 0.2, 0.3])
        assert plain["dt"].values[0] == pytest.approx(0.25 * 2.0 / 4)  # the finest level's
        assert abs(sub["H_L2"].values[-1] / plain["H_L2"].values[-1] - 1.0) < 0.05


def test_a_failing_step_stops_with_a_finite_checkpoint(tmp_path):
    scene = load_scene(PUNCTURE, [*SMALL_PUNCTURE, "scene.t_end=1.0"])
    run = VacuumRun.from_scene(scene, tmp_path)
    rhs, calls = run.system.rhs, []

    def broken(u, out, sources=None):
        calls.append(1)
        rhs(u, out, sources)
        if len(calls) > 8:  # the third step goes wrong
            out[0, 7, 5, 5, 5] = np.nan
        return out

    run.system.rhs = broken
    with pytest.raises(SimulationError, match=r"non-finite at t = .*\(step 3,"):
        run.run()
    _, _, data, attrs = read_grid(tmp_path / "checkpoint.nc")  # read_grid refuses NaN
    assert int(attrs["step"]) == 2 and np.all(np.isfinite(data))


@pytest.mark.parametrize("overrides,message", [
    (["grid.levels=2", "grid.points_per_level=18"], "multiple of 4"),
    (["bssn.courant=1.5"], "cannot be stable"),
    (["bssn.slicing=maximal"], "bssn.slicing must be one of"),
    (["grid.levels=2", "grid.points_per_level=48", "grid.transverse_points=0"],
     "periodic box has one level"),
    (["bssn.boundary=radiative", "grid.transverse_points=0"], "needs bssn.boundary = 'periodic'"),
    (["vacuum.amplitude=1.5"], "amplitude < 1"),
])
def test_bad_input_is_one_sentence(tmp_path, overrides, message):
    r = invoke(evolve, [GAUGE, *overrides, "--out", str(tmp_path / "r")])
    assert r.exit_code == 2 and message in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_vacuum_refuses_initial_data_and_a_coupled_scene_needs_particles(tmp_path):
    r = invoke(evolve, [GAUGE, "--initial", "x.h5", "--out", str(tmp_path / "r")])
    assert r.exit_code == 2 and "drop --initial" in r.output
    text = open(GAUGE).read()
    scene = tmp_path / "coupled.toml"
    scene.write_text(text[: text.index("[vacuum]")] + text[text.index("[output]"):])
    r = invoke(evolve, [str(scene), "--out", str(tmp_path / "r")])
    assert r.exit_code == 2 and "give the initial particle file with --initial" in r.output
    r = invoke(analyze, ["constraints", str(tmp_path)])
    assert r.exit_code == 2 and "no diagnostics.nc" in r.output


TEUKOLSKY = "pipelines/scenes/gw-teukolsky.toml"
SMALL_TEUKOLSKY = ["grid.points_per_level=32", "grid.outer_boundary=8.0", "gw.radii=[3.0, 5.0]",
                   "vacuum.width=2.0", "output.diagnostics_every=0.5"]


def test_psi4_is_recorded_as_a_group_and_a_restart_continues_it(tmp_path):
    straight, split = tmp_path / "straight", tmp_path / "split"
    base = [TEUKOLSKY, *SMALL_TEUKOLSKY, "output.checkpoint_every=1.0"]
    assert invoke(evolve, [*base, "scene.t_end=2.0", "--out", str(straight)]).exit_code == 0
    assert invoke(evolve, [*base, "scene.t_end=1.0", "--out", str(split)]).exit_code == 0
    r = invoke(evolve, [*base, "scene.t_end=2.0", "--out", str(split), "--restart"])
    assert r.exit_code == 0, r.output
    with xr.open_dataset(straight / "diagnostics.nc", group="psi4") as a, \
            xr.open_dataset(split / "diagnostics.nc", group="psi4") as b:
        assert a["psi4_re"].dims == ("time", "radius", "mode") and a.sizes["mode"] == 21
        assert list(a["radius"].values) == [3.0, 5.0] and a.attrs["tetrad"] == "BCL-5.6"
        assert list(a["l"].values[:5]) == [2] * 5 and list(a["m"].values[:5]) == [-2, -1, 0, 1, 2]
        assert np.allclose(a["time"].values, np.arange(0.0, 2.01, 0.5))
        assert np.array_equal(a["psi4_re"].values, b["psi4_re"].values)
        assert np.abs(a["psi4_re"].values[:, :, 2]).max() > 0  # the (2, 0) mode is there


@pytest.mark.parametrize("overrides,message", [
    (["gw.radii=[7.9]"], "radii must be <="),
    (["gw.radii=[]"], "non-empty list of lengths"),
    (["gw.radii=[-1.0]"], "must be > 0"),
    (["vacuum.amplitude=0.5"], "Teukolsky wave needs 0 < vacuum.amplitude < 0.01"),
])
def test_bad_extraction_input_is_one_sentence(tmp_path, overrides, message):
    r = invoke(evolve, [TEUKOLSKY, *SMALL_TEUKOLSKY, *overrides, "--out", str(tmp_path / "r")])
    assert r.exit_code == 2 and message in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
