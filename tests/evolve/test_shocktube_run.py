"""Small but real shock-tube runs: accuracy, conservation, restarts, stress cases."""

import numpy as np
import pytest

from stages.analyze.riemann_sr import solve
from stages.analyze.shocktube import l1_errors
from stages.evolve.driver import Run
from stages.initial_data.shocktube import build_tube
from stages.io.particle_file import read_particles, write_particles
from stages.io.scene import load_scene
from stages.physics.eos import make_eos

SCENE = "pipelines/scenes/shocktube.toml"
GAMMA = 5 / 3
MM1 = ((10.0, 40.0 / 3.0, 0.0), (1.0, 1e-6, 0.0))


def make_initial(tmp_path, left, right, nx, name="tube.h5"):
    arrays, lo, hi = build_tube(left, right, GAMMA, nx)
    path = tmp_path / name
    problem = {"problem_gamma": GAMMA, "problem_interface": 0.0}
    write_particles(path, "initial", arrays, make_eos("ideal_gas", gamma=GAMMA, K=0.0).to_attrs(),
                    (lo, hi, (0, 1, 2)), attrs=problem)
    return path


def scene(*overrides):
    return load_scene(SCENE, ["hydro.neighbours=60", *overrides])


def run(tmp_path, initial, sc, out="run"):
    r = Run.from_initial(sc, initial, tmp_path / out)
    r.run()
    return r


@pytest.fixture(scope="module")
def mm1_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mm1")
    initial = make_initial(tmp, *MM1, nx=32)
    return run(tmp, initial, scene("scene.t_end=0.2", "output.snapshot_every=0.1")), tmp


def test_mm1_profile_and_conservation(mm1_run):
    r, _ = mm1_run
    ev = r.system.primitives(r.state)
    exact = solve(*MM1, GAMMA)
    err = l1_errors(r.state.x[:, 0], ev.n, ev.v[:, 0], ev.p, r.state.nu / ev.N, exact, r.state.t)
    # a coarse tube (32 planes per unit length): the profile is right to ~10 % in L1
    assert err["L1_rho_rel"] < 0.12
    assert err["L1_v"] < 0.08
    rows = r.rows
    e = np.array([row["total_energy"] for row in rows])
    mom = np.array([row["momentum_x"] for row in rows])
    assert np.max(np.abs(e - e[0])) < 1e-12 * e[0]
    assert np.max(np.abs(mom - mom[0])) < 1e-12 * e[0]
    assert min(row["min_pressure"] for row in rows) > 0
    assert all(row["con2prim_failed"] == 0 for row in rows)


def test_restart_is_bitwise_identical(mm1_run, tmp_path):
    r_full, tmp = mm1_run
    initial = tmp / "tube.h5"
    half = run(tmp_path, initial, scene("scene.t_end=0.1", "output.snapshot_every=0.1"), "half")
    assert half.state.t == pytest.approx(0.1)
    resumed = Run.from_checkpoint(scene("scene.t_end=0.2", "output.snapshot_every=0.1"),
                                  tmp_path / "half" / "checkpoint.h5", tmp_path / "half")
    resumed.run()
    for key in ("x", "S", "e", "K"):
        np.testing.assert_array_equal(getattr(resumed.state, key), getattr(r_full.state, key))
    assert resumed.state.step == r_full.state.step
    a, *_ = read_particles(sorted((tmp_path / "half").glob("snap_*.h5"))[-1])
    b, *_ = read_particles(sorted((tmp / "run").glob("snap_*.h5"))[-1])
    np.testing.assert_array_equal(a["density"], b["density"])


def test_a_signal_finishes_the_step_checkpoints_it_and_the_restart_is_exact(mm1_run, tmp_path):
    """SIGTERM mid-run (a piece of a long run killed): the step in progress finishes, its state
    is checkpointed, RunStopped says how to go on, and --restart ends where the run without
    the signal does, bit for bit."""
    import os
    import signal

    from stages.errors import RunStopped

    r_full, tmp = mm1_run
    r = Run.from_initial(scene("scene.t_end=0.2", "output.snapshot_every=0.1"),
                         tmp / "tube.h5", tmp_path / "cut")

    def progress(t, t_end, step, wall):
        if step == 5:
            os.kill(os.getpid(), signal.SIGTERM)

    r.progress = progress
    with pytest.raises(RunStopped, match="SIGTERM at t = .*continue with --restart") as err:
        r.run()
    assert err.value.signum == signal.SIGTERM and r.state.step == 5
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler is taken back
    resumed = Run.from_checkpoint(scene("scene.t_end=0.2", "output.snapshot_every=0.1"),
                                  tmp_path / "cut" / "checkpoint.h5", tmp_path / "cut")
    assert resumed.state.step == 5
    resumed.run()
    for key in ("x", "S", "e", "K"):
        np.testing.assert_array_equal(getattr(resumed.state, key), getattr(r_full.state, key))


STRESS = {
    "mm2_pressure_ratio_1e5": ((1.0, 1000.0, 0.0), (1.0, 0.01, 0.0)),
    "colliding_flows": ((1.0, 1.0, 0.9), (1.0, 1.0, -0.9)),
    "expansion_into_vacuum": ((1.0, 1.0, 0.0), None),
}


@pytest.mark.parametrize("name", list(STRESS))
def test_stress_cases_stay_physical(tmp_path, name):
    initial = make_initial(tmp_path, *STRESS[name], nx=24)
    r = run(tmp_path, initial, scene("scene.t_end=0.04", "output.snapshot_every=0.04"))
    ev = r.system.primitives(r.state)
    assert ev.failed == 0
    assert np.all(np.isfinite(ev.p)) and np.all(ev.n > 0) and np.all(ev.p >= 0)
    assert all(row["con2prim_failed"] == 0 for row in r.rows)


def test_unrecoverable_failure_stops_with_a_usable_checkpoint(tmp_path, monkeypatch):
    from stages.evolve.sr_system import SimulationError, SRHydro

    initial = make_initial(tmp_path, *MM1, nx=24)
    sc = scene("scene.t_end=0.1", "output.snapshot_every=0.1", "output.checkpoint_every=0.1")
    r = Run.from_initial(sc, initial, tmp_path / "run")
    real = SRHydro.primitives

    def failing(self, state):
        ev = real(self, state)
        if state.step == 3:
            ev.failed = 7  # as if con2prim had found no physical state for 7 particles
        return ev

    monkeypatch.setattr(SRHydro, "primitives", failing)
    with pytest.raises(SimulationError, match="con2prim failed for 7 particles"):
        r.run()
    arrays, _, _, attrs = read_particles(tmp_path / "run" / "checkpoint.h5", kinds=("checkpoint",))
    assert int(attrs["step"]) == 3 and np.all(np.isfinite(arrays["S"]))
    monkeypatch.setattr(SRHydro, "primitives", real)
    resumed = Run.from_checkpoint(sc, tmp_path / "run" / "checkpoint.h5", tmp_path / "run")
    resumed.run()
    assert resumed.state.t == pytest.approx(0.1)
