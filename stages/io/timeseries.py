"""Diagnostics time series (NetCDF via xarray): coordinate `time`, one variable per quantity."""

import numpy as np
import xarray as xr

from stages.io.common import UNITS, atomic_output, provenance


def write_timeseries(path, rows, attrs=None, groups=None):
    """rows: list of dicts with the same keys, one of them 'time'. Written atomically, with
    `groups` ({name: xarray.Dataset}) as netCDF groups of the same file (e.g. psi4 modes,
    whose dimensions are not the rows')."""
    keys = [k for k in rows[0] if k != "time"]
    data = {k: ("time", np.array([r[k] for r in rows])) for k in keys}
    ds = xr.Dataset(data, coords={"time": np.array([r["time"] for r in rows])})
    ds.attrs.update({"format": "sphincs-diagnostics", "format_version": 1, "units": UNITS,
                     **provenance(), **(attrs or {})})
    with atomic_output(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
        for name, group in (groups or {}).items():
            group.attrs.update({"units": UNITS})
            group.to_netcdf(tmp, engine="netcdf4", group=name, mode="a")


def read_timeseries(path, group=None):
    with xr.open_dataset(path, engine="netcdf4", group=group) as ds:
        return ds.load()


def has_group(path, group):
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        return group in nc.groups
