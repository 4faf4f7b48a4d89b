"""Gravitational-wave data in files: psi4 modes and quadrupole moments of a run, strain out.

psi4 (written by the bssn evolution when the scene has a [gw] table): RUN/diagnostics.nc, group
`psi4`, dims (time, radius, mode), coords time and radius (coordinate extraction radius, code
units), l(mode), m(mode) in modes_list order; data vars psi4_re, psi4_im, the modes
psi4^{lm}(t, r) = oint psi4 conj(-2Y_lm) dOmega, not multiplied by r; attrs format
(sphincs-psi4) and format_version (1) where present, tetrad, convention (which sign relates
psi4 to h, CONVENTIONS), adm_mass (optional), units.

Quadrupole (any particle run with "quadrupole" in output.diagnostics): the root of
diagnostics.nc holds quadrupole_Iddot_<ij> per step (stages.physics.quadrupole.COMPONENTS).

Strain (sphincs-analyze gw --out): format sphincs-strain, version 1, written atomically.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from stages.errors import UserInputError
from stages.io.common import UNITS, atomic_output, provenance
from stages.io.timeseries import has_group, read_timeseries
from stages.physics.quadrupole import COMPONENTS

# the convention attribute -> the factor that makes psi4 = d2/dt2 (h+ - i hx) (GW.md C.3)
CONVENTIONS = {"psi4 = hdd_plus - i hdd_cross": 1.0, "psi4 = -(hdd_plus - i hdd_cross)": -1.0}
DIAGNOSTICS_FORMAT = "sphincs-diagnostics"
PSI4_FORMAT, PSI4_VERSION = "sphincs-psi4", 1
STRAIN_FORMAT, STRAIN_VERSION = "sphincs-strain", 1
QUADRUPOLE = tuple(f"quadrupole_Iddot_{c}" for c in COMPONENTS)


@dataclass(frozen=True)
class Psi4Data:
    """psi4^{lm}(t, r) of a run (values: complex (time, radius, mode), in the sign convention
    psi4 = d2/dt2 (h+ - i hx) whatever the file used)."""

    t: np.ndarray
    radii: np.ndarray
    modes: list
    values: np.ndarray
    tetrad: str
    convention: str
    adm_mass: float | None


def _diagnostics_path(run_dir):
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserInputError(f"run directory {run_dir} does not exist")
    path = run_dir / "diagnostics.nc"
    if not path.is_file():
        raise UserInputError(f"{run_dir} holds no diagnostics.nc; is it a run directory?")
    return path


def _open(path, group=None):
    """The dataset (or group; None where the file has no such group), loaded."""
    try:
        if group is not None and not has_group(path, group):
            return None
        return read_timeseries(path, group)
    except OSError as err:
        raise UserInputError(f"{path} is not a readable NetCDF file ({err})") from None


def _check_diagnostics(path, ds):
    found = ds.attrs.get("format")
    if found != DIAGNOSTICS_FORMAT:
        raise UserInputError(f"{path} is not a {DIAGNOSTICS_FORMAT} file (format {found!r})")


def read_psi4(run_dir):
    """The psi4 modes of RUN as Psi4Data; one sentence for a run without them or a foreign
    file."""
    path = _diagnostics_path(run_dir)
    _check_diagnostics(path, _open(path))
    ds = _open(path, "psi4")
    if ds is None:
        raise UserInputError(f"{run_dir} holds no psi4 data: add a [gw] table to the scene "
                             f"(extraction radii, l_max) and run it again, or analyse the "
                             f"quadrupole formula (--source quadrupole)")
    found = (ds.attrs.get("format", PSI4_FORMAT), int(ds.attrs.get("format_version", 1)))
    if found != (PSI4_FORMAT, PSI4_VERSION):
        raise UserInputError(f"the psi4 group of {path} has format {found[0]!r} version "
                             f"{found[1]}; this program reads {PSI4_FORMAT} version {PSI4_VERSION}")
    missing = [k for k in ("psi4_re", "psi4_im", "time", "radius", "l", "m")
               if k not in ds.variables]
    if missing:
        raise UserInputError(f"the psi4 group of {path} lacks {', '.join(missing)}; it was "
                             f"not written by this program")
    convention = str(ds.attrs.get("convention", ""))
    if convention not in CONVENTIONS:
        raise UserInputError(f"the psi4 group of {path} has the unknown sign convention "
                             f"{convention!r}; this program reads {' or '.join(CONVENTIONS)}")
    values = CONVENTIONS[convention] * (
        ds["psi4_re"].transpose("time", "radius", "mode").values
        + 1j * ds["psi4_im"].transpose("time", "radius", "mode").values)
    t, values = _increasing(ds["time"].values, values)
    bad = ~np.isfinite(values).all(axis=(1, 2))
    if bad.any():
        raise UserInputError(f"psi4 in {path} is not finite from t = {t[np.argmax(bad)]:.6g} on; "
                             f"the run failed there")
    mass = ds.attrs.get("adm_mass")
    mass = float(mass) if mass is not None and float(mass) > 0.0 else None
    modes = [(int(l), int(m)) for l, m in zip(ds["l"].values, ds["m"].values, strict=True)]
    return Psi4Data(t, ds["radius"].values.astype(np.float64), modes, values,
                    str(ds.attrs.get("tetrad", "unknown")), convention, mass)


def _increasing(t, values):
    """Samples in increasing time; of repeated times (a run continued from a checkpoint) the
    last."""
    t = np.asarray(t, dtype=np.float64)
    order = np.argsort(t, kind="stable")
    t, values = t[order], values[order]
    keep = np.r_[t[1:] != t[:-1], True]
    return t[keep], values[keep]


def read_quadrupole(run_dir):
    """(t, d2I_ij/dt2 of shape (time, 6)) recorded by a particle run; one sentence without."""
    path = _diagnostics_path(run_dir)
    ds = _open(path)
    _check_diagnostics(path, ds)
    if not all(k in ds.data_vars for k in QUADRUPOLE):
        raise UserInputError(f"{run_dir} holds no quadrupole data: add \"quadrupole\" to "
                             f"output.diagnostics of the scene and run it again")
    return _increasing(ds["time"].values,
                       np.stack([ds[k].values for k in QUADRUPOLE], axis=-1).astype(np.float64))


def write_strain(path, t, modes, values, polarisations, attrs, at_distance=None):
    """The strain file: r h^{lm} (time, mode) as strain_re/strain_im, r h+ and r hx of the
    observer as h_plus/h_cross, and, given (h+, hx) at a distance, h_plus_at_distance and
    h_cross_at_distance (dimensionless). Written atomically."""
    ls, ms = (np.array(c, dtype=np.int64) for c in zip(*modes, strict=True))
    values = np.asarray(values)
    data = {"strain_re": (("time", "mode"), values.real), "strain_im": (("time", "mode"), values.imag),
            "h_plus": ("time", polarisations[0]), "h_cross": ("time", polarisations[1])}
    if at_distance is not None:
        data |= {"h_plus_at_distance": ("time", at_distance[0]),
                 "h_cross_at_distance": ("time", at_distance[1])}
    ds = xr.Dataset(data, coords={"time": np.asarray(t), "l": ("mode", ls), "m": ("mode", ms)})
    ds.attrs.update({"format": STRAIN_FORMAT, "format_version": STRAIN_VERSION, "units": UNITS,
                     **provenance(), **attrs})
    with atomic_output(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")
