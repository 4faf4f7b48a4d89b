"""Grid files (NetCDF via xarray): one group per mesh level, format 'sphincs-grid'.

Each group level_NN holds the grid functions as variables over (z, y, x), x varying fastest
(format version 2, the order XDMF and VTK read arrays in; version 1 stored (x, y, z) and is
still read), ghost points included (their width is the root attribute `ghost`; interior =
[ghost:-ghost] along each axis), with coordinate variables x, y, z in code units. Root attributes: format,
format_version, units, the mesh layout (levels, points_per_level, outer_boundary, symmetry,
ghost), provenance, and what the caller adds (e.g. the star the metric belongs to).
Open a level with xarray.open_dataset(path, group="level_00"). Every grid file but a
checkpoint (attribute kind) gets an XDMF sidecar NAME.xmf beside it (stages.io.xdmf) that
ParaView and VisIt open.
"""

from pathlib import Path

import netCDF4
import numpy as np
import xarray as xr

from stages.io.common import UNITS, FileFormatError, atomic_output, provenance
from stages.io.xdmf import levels_element, write_xdmf
from stages.spacetime.mesh import MeshLayout

FORMAT = "sphincs-grid"
VERSION = 2
VERSIONS = (1, 2)  # readable; 1 stored (x, y, z)
STORED = ("z", "y", "x")


def write_grid(path, layout, fields, data, attrs=None):
    """Write data (levels, nvar, nx, ny, nz) for the named fields atomically."""
    root = {"format": FORMAT, "format_version": VERSION, "units": UNITS, **layout.attrs(),
            "fields": " ".join(fields), **provenance(), **(attrs or {})}
    with atomic_output(path) as tmp:
        xr.Dataset(attrs=root).to_netcdf(tmp, mode="w", engine="netcdf4")
        for level in range(layout.levels):
            coords = {c: (c, layout.axis(level, d), {"units": "Msun (G = c = 1)"})
                      for d, c in enumerate("xyz")}
            ds = xr.Dataset({f: (STORED, data[level, v].T) for v, f in enumerate(fields)},
                            coords=coords,
                            attrs={"level": level, "dx": layout.dx(level),
                                   "half_width": layout.half_width(level)})
            ds.to_netcdf(tmp, mode="a", group=f"level_{level:02d}", engine="netcdf4",
                         encoding={f: {"zlib": True, "complevel": 1} for f in fields})
    if root.get("kind") != "checkpoint":
        path = Path(path)
        write_xdmf(path.with_suffix(".xmf"), [levels_element(
            path.name, path.stem, root.get("time"), layout,
            {f: data.dtype for f in fields})])


def write_sidecar(path):
    """The XDMF sidecar of an existing grid file (for runs written before sidecars existed);
    one sentence for a version-1 file, whose (x, y, z) order XDMF cannot describe."""
    path = Path(path)
    layout, fields, _, root = read_grid(path)
    if int(root["format_version"]) < 2:
        raise FileFormatError(f"{path} has grid format version 1 (z varying fastest), which "
                              f"XDMF cannot describe; rewrite it in version 2 first "
                              f"(sphincs-analyze xdmf --upgrade)")
    element = levels_element(path.name, path.stem, root.get("time"), layout,
                             {f: np.dtype(np.float64) for f in fields})
    write_xdmf(path.with_suffix(".xmf"), [element])
    return element


def upgrade(path):
    """Rewrite a version-1 grid file in version 2 (the same values and attributes, x fastest),
    atomically; a version-2 file is left as it is."""
    layout, fields, data, root = read_grid(path)
    if int(root["format_version"]) < 2:
        keep = {k: v for k, v in root.items() if k not in ("format", "format_version")}
        write_grid(path, layout, fields, data, keep)


def read_grid(path):
    """(layout, fields, data, root attrs); refuses a wrong or damaged file with one sentence."""
    try:
        with netCDF4.Dataset(path) as nc:
            root = {k: nc.getncattr(k) for k in nc.ncattrs()}
            groups = sorted(nc.groups)
    except (OSError, RuntimeError):
        raise FileFormatError(f"{path} is not a readable NetCDF grid file") from None
    if root.get("format") != FORMAT:
        raise FileFormatError(f"{path} is not a sphincs grid file (format {root.get('format')!r})")
    if int(root.get("format_version", -1)) not in VERSIONS:
        raise FileFormatError(f"{path} has grid format version {root.get('format_version')}; "
                              f"this version reads {', '.join(map(str, VERSIONS))}")
    try:
        layout = MeshLayout.from_attrs(root)
        fields = str(root["fields"]).split()
    except (KeyError, ValueError) as err:
        raise FileFormatError(f"{path} is a damaged grid file ({err})") from None
    want = [f"level_{level:02d}" for level in range(layout.levels)]
    if groups[: layout.levels] != want:
        raise FileFormatError(f"{path} is a damaged grid file: it should hold groups "
                              f"{', '.join(want)} but holds {', '.join(groups) or 'none'}")
    data = layout.empty(len(fields))
    for level in range(layout.levels):
        with xr.open_dataset(path, group=want[level], engine="netcdf4") as ds:
            for v, f in enumerate(fields):
                if f not in ds or set(ds[f].dims) != {"x", "y", "z"} \
                        or ds[f].transpose("x", "y", "z").shape != layout.shape:
                    raise FileFormatError(f"{path} is a damaged grid file: level {level} lacks "
                                          f"{f} of shape {layout.shape}")
                data[level, v] = ds[f].transpose("x", "y", "z").values
    if not np.all(np.isfinite(data)):
        raise FileFormatError(f"{path} is a damaged grid file: it holds NaN or inf")
    return layout, fields, data, root
