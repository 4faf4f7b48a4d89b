"""The quadrupole recorded by the driver ("quadrupole" in output.diagnostics): a rotating,
expanding ellipsoid of gas in flat space (400 particles, no periodic images, 35 steps)."""

import numpy as np
import pytest

from stages.evolve.driver import Run
from stages.initial_data.lattice import fcc_ball
from stages.io.particle_file import read_particles, write_particles
from stages.io.scene import load_scene
from stages.io.timeseries import read_timeseries
from stages.physics.eos import make_eos
from stages.physics.quadrupole import COMPONENTS, quadrupole, quadrupole_rate

GAMMA = 5 / 3


def scene(*extra):
    return load_scene("pipelines/scenes/shocktube.toml", [
        "hydro.neighbours=60", "domain.periodic=[]", "scene.t_end=5.0",
        "output.snapshot_every=2.5", "output.checkpoint_every=10.0",
        'output.diagnostics=["energy", "quadrupole"]', *extra])


@pytest.fixture(scope="module")
def blob(tmp_path_factory):
    """An ellipsoid (axes 1.5, 1, 1) rotating about z at 0.05 and expanding at 0.02 r, with
    P/rho = 0.05, so that pressure accelerates it: every I_ij changes, Iddot has an a x part."""
    n = 400
    x = fcc_ball(n, rng=7)
    x = x / np.abs(x).max() * np.array([1.5, 1.0, 1.0])
    v = np.c_[-0.05 * x[:, 1], 0.05 * x[:, 0], np.zeros(n)] + 0.02 * x
    rho, p = np.ones(n), np.full(n, 0.05)
    arrays = {"position": x, "velocity": v, "density": rho, "pressure": p,
              "specific_internal_energy": p / ((GAMMA - 1) * rho),
              "baryon_number": np.full(n, 2 * np.pi / n), "id": np.arange(n)}
    path = tmp_path_factory.mktemp("blob") / "blob.h5"
    write_particles(path, "initial", arrays, make_eos("ideal_gas", gamma=GAMMA, K=0.0).to_attrs(),
                    (np.full(3, -10.0), np.full(3, 10.0), ()))
    out = path.parent / "run"
    Run.from_initial(scene(), path, out).run()
    return path, out, read_timeseries(out / "diagnostics.nc")


def series(ds, name):
    return np.stack([ds[f"quadrupole_{name}_{c}"].values for c in COMPONENTS], axis=-1)


def test_moments_match_the_library_on_the_snapshots(blob):
    """I_ij and dI_ij/dt of a row are those of the snapshot of the same step (round-off: the
    same state, velocities and masses)."""
    _, out, ds = blob
    steps = ds["step"].values
    checked = 0
    for snap in sorted(out.glob("snap_*.h5")):
        arrays, _, _, attrs = read_particles(snap)
        row = np.flatnonzero(steps == attrs["step"])
        if row.size == 0:  # the last snapshot: no step starts from it
            continue
        x, v, nu = arrays["position"], arrays["velocity"], arrays["baryon_number"]
        np.testing.assert_allclose(series(ds, "I")[row[0]], quadrupole(nu, x), rtol=1e-13)
        np.testing.assert_allclose(series(ds, "Idot")[row[0]], quadrupole_rate(nu, x, v),
                                   rtol=1e-13, atol=1e-15)
        checked += 1
    assert checked == 2


def test_second_derivative_is_the_rate_of_the_first_to_the_forward_difference_error(blob):
    """Iddot (from the stage-1 forward difference of v) against the centred second-order
    difference of the recorded dI/dt: within the forward difference's O(dt) truncation,
    bounded by dt/2 max |d3I/dt3| (measured 0.2 of that bound, 3e-3 of max |Iddot|); and
    dI/dt against differences of I to the same order."""
    _, _, ds = blob
    t = ds["time"].values
    I, idot, iddot = series(ds, "I"), series(ds, "Idot"), series(ds, "Iddot")
    assert t.size > 30 and np.ptp(iddot[:, COMPONENTS.index("xy")]) > 0
    inner = slice(1, -1)
    err = np.max(np.abs(iddot - np.gradient(idot, t, axis=0))[inner])
    bound = 0.5 * np.diff(t).max() * np.max(np.abs(np.gradient(iddot, t, axis=0)))
    assert err < 0.5 * bound
    assert err < 1e-2 * np.max(np.abs(iddot))
    assert np.max(np.abs(idot - np.gradient(I, t, axis=0))[inner]) < 1e-3 * np.max(np.abs(idot))


def test_restart_records_the_same_quadrupole(blob, tmp_path):
    """No velocity history is kept: a run restarted from its checkpoint writes the rows an
    uninterrupted one does, bit for bit."""
    path, _, whole = blob
    first = Run.from_initial(scene("output.checkpoint_every=2.5"), path, tmp_path)
    first.run(t_end=2.5)
    again = Run.from_checkpoint(scene("output.checkpoint_every=2.5"), tmp_path / "checkpoint.h5",
                                tmp_path)
    again.run()
    ds = read_timeseries(tmp_path / "diagnostics.nc")
    for name in ("I", "Idot", "Iddot"):
        np.testing.assert_array_equal(series(ds, name), series(whole, name))
