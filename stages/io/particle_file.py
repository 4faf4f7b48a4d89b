"""Particle files (HDF5, format 'sphincs-particles'): initial data, snapshots and checkpoints.

Layout (code units, c = 1):
    /            attrs format, format_version, units, kind ("initial" | "snapshot" |
                 "checkpoint"), time, step; per-particle datasets (DESIGN.md "Files"):
                 position (N,3), velocity (N,3), baryon_number, density (rest frame n),
                 specific_internal_energy, pressure, smoothing_length, lorentz_factor, id,
                 N_star, S (N,3), e_hat, dissipation; a checkpoint adds s_prev and the attrs
                 dt_prev and the resolved scene (TOML text)
    /eos         attrs name, kind, parameters (JSON)
    /box         attrs lo (3,), hi (3,), periodic (axes)
    /provenance  attrs package_version, command_line, git_commit, created_utc
A snapshot gets an XDMF sidecar snap_NNNNNN.xmf beside it (stages.io.xdmf) for ParaView and
VisIt, with the units of FIELD_UNITS.
"""

from pathlib import Path

import h5py
import numpy as np

from stages.io.common import FileFormatError, atomic_output, open_checked, write_header
from stages.io.xdmf import particles_element, write_xdmf
from stages.physics import units as u

FORMAT = "sphincs-particles"
VERSION = 1
_LENGTH = f"Msun ({u.LENGTH_KM:.7g} km)"
_DENSITY = f"Msun^-2 ({u.DENSITY_CGS:.4g} g/cm^3 of baryon rest mass)"
FIELD_UNITS = {  # per-particle datasets (code units, G = c = Msun = 1)
    "position": _LENGTH, "smoothing_length": _LENGTH, "velocity": "c (coordinate velocity)",
    "baryon_number": "Msun of baryon rest mass", "density": _DENSITY + ", rest frame",
    "N_star": _DENSITY + ", computing frame", "specific_internal_energy": "c^2",
    "pressure": f"Msun^-2 ({u.PRESSURE_CGS:.4g} dyn/cm^2)", "lorentz_factor": "1",
    "S": "c (canonical momentum per baryon)", "e_hat": "c^2 (canonical energy per baryon)",
    "lapse": "1", "id": "1", "dissipation": "1", "mesh_level": "1", "div_r": "1", "surface": "1",
}
REQUIRED = ("position", "velocity", "baryon_number", "density", "specific_internal_energy",
            "pressure", "id")


def write_particles(path, kind, arrays, eos_attrs, box, time=0.0, step=0, attrs=None):
    """Write a particle file atomically. box = (lo, hi, periodic axes)."""
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            write_header(h5, FORMAT, VERSION)
            h5.attrs["kind"] = kind
            h5.attrs["time"] = float(time)
            h5.attrs["step"] = int(step)
            for k, v in (attrs or {}).items():
                h5.attrs[k] = v
            for k, v in arrays.items():
                h5.create_dataset(k, data=v)
            g = h5.create_group("eos")
            for k, v in eos_attrs.items():
                g.attrs[k] = v
            b = h5.create_group("box")
            b.attrs["lo"], b.attrs["hi"] = np.asarray(box[0]), np.asarray(box[1])
            b.attrs["periodic"] = np.asarray(box[2], dtype=np.int64)
    if kind == "snapshot":
        write_xdmf(_sidecar(path), [particles_element(
            Path(path).name, Path(path).stem, time,
            {k: (np.shape(v), np.asarray(v).dtype) for k, v in arrays.items()}, FIELD_UNITS)])


def write_sidecar(path):
    """The XDMF sidecar of an existing snapshot (for runs written before sidecars existed)."""
    with open_checked(path, FORMAT, (VERSION,)) as h5:
        datasets = {k: (v.shape, v.dtype) for k, v in h5.items() if isinstance(v, h5py.Dataset)}
        time = float(h5.attrs.get("time", 0.0))
    if "position" not in datasets:
        raise FileFormatError(f"{path} is a damaged particle file: position missing")
    element = particles_element(Path(path).name, Path(path).stem, time, datasets, FIELD_UNITS)
    write_xdmf(_sidecar(path), [element])
    return element


def snapshot_time(path):
    """The time attribute of a particle file, without reading its datasets."""
    with open_checked(path, FORMAT, (VERSION,)) as h5:
        return float(h5.attrs.get("time", 0.0))


def _sidecar(path):
    return Path(path).with_suffix(".xmf")


def read_particles(path, kinds=("initial", "snapshot", "checkpoint")):
    """(arrays, eos_attrs, box, attrs); one sentence for a wrong, damaged or foreign file."""
    with open_checked(path, FORMAT, (VERSION,)) as h5:
        kind = _text(h5.attrs.get("kind"))
        if kind not in kinds:
            raise FileFormatError(f"{path} is a {kind} file; expected one of: {', '.join(kinds)}")
        try:
            arrays = {k: np.asarray(v[...]) for k, v in h5.items() if isinstance(v, h5py.Dataset)}
            eos_attrs = {k: _text(v) for k, v in h5["eos"].attrs.items()}
            box = (np.asarray(h5["box"].attrs["lo"]), np.asarray(h5["box"].attrs["hi"]),
                   tuple(int(a) for a in h5["box"].attrs["periodic"]))
            attrs = {k: _text(v) for k, v in h5.attrs.items()}
        except (KeyError, OSError) as err:
            raise FileFormatError(f"{path} is a damaged particle file (missing {err})") from None
    missing = [k for k in REQUIRED if k not in arrays]
    if missing:
        raise FileFormatError(f"{path} is a damaged particle file: {', '.join(missing)} missing")
    n = len(arrays["position"])
    for k, v in arrays.items():
        if len(v) != n:
            raise FileFormatError(f"{path} is a damaged particle file: {k} has {len(v)} rows, not {n}")
        if v.dtype.kind == "f" and not np.all(np.isfinite(v)):
            raise FileFormatError(f"{path} is a damaged particle file: {k} holds NaN or inf")
    return arrays, eos_attrs, box, attrs


def _text(v):
    return v.decode() if isinstance(v, bytes) else v
