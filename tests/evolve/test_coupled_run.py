"""The coupled particle-BSSN loop on a small star: it runs, stays near equilibrium, refuses."""

import numpy as np
from click.testing import CliRunner

from sphincs_cli import evolve
from stages.evolve.coupled_driver import CoupledRun
from stages.io.grid_file import read_grid
from stages.io.particle_file import read_particles
from stages.io.scene import load_scene
from stages.io.star_file import read_star
from stages.io.timeseries import read_timeseries

SCENE = "pipelines/scenes/tov-dynamic.toml"
SMALL = ["grid.points_per_level=16", "hydro.neighbours=40", "scene.t_end=2.0",
         "output.snapshot_every=2.0", "output.checkpoint_every=2.0"]


def test_coupled_steps_keep_the_star_near_equilibrium(star, tmp_path):
    scene = load_scene(SCENE, SMALL)
    run = CoupledRun.from_initial(scene, star, tmp_path)
    alpha_c = read_star(star)["profile"]["alpha"][0]
    run.run()
    rows = run.rows
    assert len(rows) >= 3 and all(np.isfinite(list(r.values())).all() for r in rows)
    rho = np.array([r["central_density"] for r in rows])
    assert np.abs(rho / rho[0] - 1).max() < 0.01
    H = np.array([r["H_L2"] for r in rows])
    assert H.max() < 1.5 * H[0]
    lapse = np.array([r["min_lapse_mesh"] for r in rows])
    assert np.abs(lapse / lapse[0] - 1).max() < 1e-3
    assert abs(lapse[0] / alpha_c - 1) < 0.02  # the mesh point nearest the centre
    counts = run.mapping
    assert counts["vacuum"] + sum(counts[f"order_{p}"] for p in range(5)) + \
        counts["restricted"] == counts["points"]
    assert counts["order_4"] > 0 and counts["vacuum"] > 0
    # every row counts the first stage's orders and fallbacks (a too-small ball falls back)
    last = rows[-1]
    assert last["lre_points"] == sum(last[f"lre_order_{p}"] for p in range(5)) + \
        last["lre_vacuum"] + last["lre_restricted"]
    assert "lre_rejected_too_few" in last
    assert (tmp_path / "metric.nc").exists() and (tmp_path / "checkpoint.h5").exists()


def test_constraint_norms_only_on_request(star, tmp_path):
    """Without "constraints" in output.diagnostics a coupled step computes no constraint norms
    (a Ricci pass over every level) but still records the mesh's minimum lapse."""
    scene = load_scene(SCENE, [*SMALL, "scene.t_end=0.5",
                               "output.diagnostics=['energy', 'baryon_number', 'con2prim']"])
    run = CoupledRun.from_initial(scene, star, tmp_path)
    run.run()
    assert run.rows and all("H_L2" not in r and np.isfinite(r["min_lapse_mesh"])
                            for r in run.rows)


def test_diagnostics_every_thins_the_rows_not_the_evolution(star, tmp_path):
    """output.diagnostics_every: rows (with their constraint norms and psi4) only every that
    much time, the same values there as in a run with a row per step, the same evolution."""
    runs = {}
    for every in (0.0, 0.5):
        scene = load_scene(SCENE, [*SMALL, "gw.radii=[9.0]",
                                   f"output.diagnostics_every={every}"])
        runs[every] = CoupledRun.from_initial(scene, star, tmp_path / str(every))
        runs[every].run()
    full, thin = runs[0.0], runs[0.5]
    assert np.array_equal(full.state.S, thin.state.S) and np.array_equal(full.u, thin.u)
    times = [r["time"] for r in thin.rows]
    assert len(times) >= 3 and np.all(np.diff(times) >= 0.5 - 1e-12) and len(times) < len(full.rows)
    by_time = {r["time"]: r for r in full.rows}
    for r in thin.rows:
        assert r["H_L2"] == by_time[r["time"]]["H_L2"]
    assert sum(r["con2prim_floored"] for r in thin.rows) <= sum(r["con2prim_floored"]
                                                                 for r in full.rows)
    assert thin.psi4.times == times


def test_coupled_restart_continues_exactly_and_refusals(star, tmp_path):
    def run(*args):
        return CliRunner().invoke(evolve.main, [SCENE, *SMALL, "output.checkpoint_every=0.5",
                                                "output.diagnostics_every=0.3", "gw.radii=[9.0]",
                                                *args])

    assert run("scene.t_end=1.0", "--initial", str(star), "--out", str(tmp_path / "a")).exit_code == 0
    assert run("scene.t_end=0.5", "--initial", str(star), "--out", str(tmp_path / "b")).exit_code == 0
    r = run("scene.t_end=1.0", "--out", str(tmp_path / "b"), "--restart")
    assert r.exit_code == 0, r.output
    (pa, _, _, ta), (pb, _, _, tb) = (read_particles(tmp_path / d / "checkpoint.h5",
                                                     kinds=("checkpoint",)) for d in "ab")
    assert ta["time"] == tb["time"] and np.array_equal(pa["S"], pb["S"])
    ua, ub = (read_grid(tmp_path / d / "metric.nc")[2] for d in "ab")
    assert np.array_equal(ua, ub)
    pa, pb = (read_timeseries(tmp_path / d / "diagnostics.nc", "psi4") for d in "ab")
    assert pa.sizes["time"] == len(read_timeseries(tmp_path / "a" / "diagnostics.nc")["time"])
    assert np.array_equal(pa["psi4_re"].values, pb["psi4_re"].values)
    # the restarted run keeps the continuous run's row times (output.diagnostics_every)
    ta, tb = (read_timeseries(tmp_path / d / "diagnostics.nc")["time"].values for d in "ab")
    assert np.array_equal(ta, tb) and len(ta) >= 2
    r = run("gw.radii=[5.0]", "--initial", str(star), "--out", str(tmp_path / "c"))
    assert r.exit_code == 2 and "outside the matter" in r.output
    r = run("grid.outer_boundary=10.0", "--initial", str(star), "--out", str(tmp_path / "c"))
    assert r.exit_code == 2 and "does not fit the mesh" in r.output
    assert not (tmp_path / "c").exists()
    (tmp_path / "b" / "metric.nc").unlink()
    r = run("--out", str(tmp_path / "b"), "--restart")
    assert r.exit_code == 2 and "no metric.nc" in r.output
    r = CliRunner().invoke(evolve.main, [SCENE, *SMALL, "--initial", str(star), "--out",
                                         str(tmp_path / "b"), "--grid", "x.nc"])
    assert r.exit_code == 2


def test_horizon_search_on_a_star_finds_none_and_the_run_goes_on(star, tmp_path):
    """A [horizons] table in a coupled scene: the TOV star is untrapped, so every search is
    recorded as not found in the diagnostics' horizons group; with lapse_below under the
    star's central lapse (0.67 on the mesh) no search is made at all."""
    from stages.io.timeseries import has_group
    from stages.spacetime.horizon import GROUP

    for below, searched in ((1.0, True), (0.3, False)):
        out = tmp_path / str(below)
        scene = load_scene(SCENE, [*SMALL, "scene.t_end=0.5", "output.checkpoint_every=0.5",
                                   f"horizons.lapse_below={below}", "horizons.every=0.25",
                                   "horizons.guess_radius=4.0", "horizons.l_max=4"])
        run = CoupledRun.from_initial(scene, star, out)
        run.run()
        assert has_group(out / "diagnostics.nc", GROUP) == searched
        if searched:
            found = read_timeseries(out / "diagnostics.nc", GROUP)["found"].values
            assert len(found) >= 2 and not found.any()
