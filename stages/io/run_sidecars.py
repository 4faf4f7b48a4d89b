"""XDMF sidecars for a whole run directory (sphincs-analyze xdmf): one per snapshot and grid
file, and the temporal collections particles.xmf and grids.xmf that open the run as one time
series (stages.io.xdmf)."""

from pathlib import Path

from stages.errors import UserInputError
from stages.io import grid_file, particle_file
from stages.io.xdmf import write_xdmf


def write_run_sidecars(run_dir, upgrade=False):
    """Sidecars of every snap_*.h5 and grid_*.nc of RUN (older ones replaced) and the two
    collections; with `upgrade`, version-1 grid files are first rewritten in version 2.
    Returns the paths written."""
    run = Path(run_dir)
    if not run.is_dir():
        raise UserInputError(f"run directory {run} does not exist")
    written = []
    for pattern, module, name in (("snap_*.h5", particle_file, "particles.xmf"),
                                  ("grid_*.nc", grid_file, "grids.xmf")):
        files = sorted(run.glob(pattern))
        if upgrade and module is grid_file:
            for f in files:
                grid_file.upgrade(f)
        grids = [module.write_sidecar(f) for f in files]
        written += [f.with_suffix(".xmf") for f in files]
        if grids:
            write_xdmf(run / name, grids, temporal=True)
            written.append(run / name)
    if not written:
        raise UserInputError(f"{run} holds no snapshots (snap_*.h5) or grid files (grid_*.nc)")
    return written
