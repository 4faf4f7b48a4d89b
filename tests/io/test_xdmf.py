"""XDMF sidecars, read by VTK's own XDMF reader (vtkXdmfReader of the vtk wheel, what ParaView
uses): a particle snapshot and a grid file written by the writers the runs use, the temporal
collections of `sphincs-analyze xdmf`, and a version-1 grid file it refuses or upgrades."""

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from sphincs_cli import analyze
from stages.io.grid_file import read_grid, write_grid
from stages.io.particle_file import FIELD_UNITS, write_particles
from stages.spacetime.mesh import MeshLayout

vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

LAYOUT = MeshLayout(levels=2, points=8, outer=4.0, symmetry="bitant")
FIELDS = ["alpha", "W", "H"]


def particles(n, seed):
    rng = np.random.default_rng(seed)
    return {"position": rng.normal(size=(n, 3)), "velocity": rng.normal(size=(n, 3)),
            "baryon_number": rng.random(n), "density": rng.random(n),
            "specific_internal_energy": rng.random(n), "pressure": rng.random(n),
            "smoothing_length": rng.random(n), "id": np.arange(n, dtype=np.int64),
            "surface": (rng.random(n) > 0.5).astype(np.int8)}


def read(path):
    reader = vtk.vtkXdmfReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader


def point_arrays(data):
    pd = data.GetPointData()
    return {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}


@pytest.fixture
def run(tmp_path):
    """Two snapshots and two grid files as a run writes them."""
    box = (np.full(3, -5.0), np.full(3, 5.0), ())
    for step, t in ((0, 0.0), (10, 2.5)):
        write_particles(tmp_path / f"snap_{step:06d}.h5", "snapshot", particles(40, step),
                        {"name": "polytrope"}, box, time=t, step=step)
        data = np.random.default_rng(step).normal(size=(LAYOUT.levels, len(FIELDS), *LAYOUT.shape))
        write_grid(tmp_path / f"grid_{step:06d}.nc", LAYOUT, FIELDS, data,
                   {"kind": "snapshot", "time": t, "step": step})
    return tmp_path


def test_vtk_reads_a_snapshot_sidecar(run):
    """Points at the particles' positions, every per-particle field under its own name with
    its values, the snapshot's time, units in the XML."""
    ref = particles(40, 10)
    reader = read(run / "snap_000010.xmf")
    out = reader.GetOutputDataObject(0)
    assert out.GetNumberOfPoints() == 40
    np.testing.assert_array_equal(vtk_to_numpy(out.GetPoints().GetData()), ref["position"])
    arrays = point_arrays(out)
    assert set(arrays) == set(ref) - {"position"}
    for k, v in arrays.items():
        np.testing.assert_array_equal(v, ref[k])
    info = reader.GetOutputInformation(0)
    assert info.Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()) == (2.5,)
    text = (run / "snap_000010.xmf").read_text()
    assert FIELD_UNITS["density"] in text and "c (coordinate velocity)" in text


def test_vtk_reads_a_grid_sidecar_without_ghosts(run):
    """One uniform grid per level: the interior points only, origin at the first interior
    point (z = dx/2 in bitant symmetry), spacing dx, values those of the interior, x fastest."""
    _, _, data, _ = read_grid(run / "grid_000010.nc")
    out = read(run / "grid_000010.xmf").GetOutputDataObject(0)
    assert out.GetNumberOfBlocks() == LAYOUT.levels
    g = LAYOUT.ghost
    for level in range(LAYOUT.levels):
        image = out.GetBlock(level)
        dx = LAYOUT.dx(level)
        assert image.GetDimensions() == (8, 8, 4)  # bitant: half the points along z
        np.testing.assert_allclose(image.GetSpacing(), (dx, dx, dx))
        np.testing.assert_allclose(image.GetOrigin(), (-3.5 * dx, -3.5 * dx, 0.5 * dx))
        arrays = point_arrays(image)
        assert list(arrays) == FIELDS
        for v, f in enumerate(FIELDS):
            interior = data[level, v, g:-g, g:-g, g:-g]
            np.testing.assert_array_equal(arrays[f], interior.transpose(2, 1, 0).ravel())
            x, y, z = image.GetPoint(17)  # the point's coordinates hold its value
            i, j, k = (round((c - o) / dx) for c, o in zip((x, y, z), image.GetOrigin(), strict=True))
            assert arrays[f][17] == interior[i, j, k]


def test_the_run_opens_as_a_time_series(run):
    r = CliRunner().invoke(analyze.main, ["xdmf", str(run)], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    for name in ("particles.xmf", "grids.xmf"):
        info = read(run / name).GetOutputInformation(0)
        assert info.Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS()) == (0.0, 2.5)


def test_a_version_1_grid_file_is_refused_or_upgraded(tmp_path):
    """Version 1 stored (x, y, z), z fastest, which XDMF cannot describe: the command says so
    in one sentence, and with --upgrade rewrites it in version 2 with the same values."""
    data = np.random.default_rng(3).normal(size=(LAYOUT.levels, 1, *LAYOUT.shape))
    path = tmp_path / "grid_000000.nc"
    write_grid(path, LAYOUT, ["alpha"], data, {"kind": "snapshot", "time": 0.0})
    old = tmp_path / "old.nc"  # the same file as version 1 wrote it
    root = xr.open_dataset(path).attrs | {"format_version": 1}
    xr.Dataset(attrs=root).to_netcdf(old)
    for level in range(LAYOUT.levels):
        with xr.open_dataset(path, group=f"level_{level:02d}") as ds:
            ds.transpose("x", "y", "z").to_netcdf(old, mode="a", group=f"level_{level:02d}")
    old.replace(path)
    path.with_suffix(".xmf").unlink()
    np.testing.assert_array_equal(read_grid(path)[2], data)  # version 1 still reads
    r = CliRunner().invoke(analyze.main, ["xdmf", str(tmp_path)])
    assert r.exit_code == 2 and "version 1" in r.output and "--upgrade" in r.output
    r = CliRunner().invoke(analyze.main, ["xdmf", str(tmp_path), "--upgrade"])
    assert r.exit_code == 0, r.output
    _, _, back, attrs = read_grid(path)
    assert int(attrs["format_version"]) == 2
    np.testing.assert_array_equal(back, data)
    assert read(path.with_suffix(".xmf")).GetOutputDataObject(0).GetNumberOfBlocks() == 2


def test_checkpoints_get_no_sidecar(tmp_path):
    data = np.zeros((LAYOUT.levels, 1, *LAYOUT.shape))
    write_grid(tmp_path / "checkpoint.nc", LAYOUT, ["alpha"], data, {"kind": "checkpoint"})
    assert not (tmp_path / "checkpoint.xmf").exists()
