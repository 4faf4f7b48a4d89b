"""LVK numerical-relativity injection files (HDF5, Schmidt, Harry & Pfeiffer 2017, format 2;
the groups and attributes lalsimulation reads: GW.md C.8).

Layout:
    /                     attrs type = "NRinjection", Format, name, masses, spins, eta, LNhat,
                          nhat, f_lower_at_1MSUN, Lmax, ... (stages.analyze.lvk.lvk_record)
    /amp_l{l}_m{m}        datasets X (time in units of M), Y (r h/M), and deg, tol, errors
    /phase_l{l}_m{m}      the same for the phase (radians)
    /Omega-vs-time        X, Y: the orbital frequency in units of 1/M
    /NRTimes              the times X of the (2,2) mode (what sxs's loader wants)
    /auxiliary-info       attrs: our mass unit, the strain conventions, provenance
Every group holds X, Y, deg, tol and errors, as lvcnrpy requires of format 3: deg = 3 (the
natural cubic spline lalsimulation rebuilds with), tol = 0 and errors = 0 (every sample is a
knot: nothing is decimated).
"""

import re
from dataclasses import dataclass

import h5py
import numpy as np

from stages.io.common import FileFormatError, atomic_output, provenance

TYPE = "NRinjection"
_MODE = re.compile(r"amp_l(\d+)_m(-?\d+)$")


@dataclass(frozen=True)
class LVKRecord:
    """What an LVK file holds: root attributes, per mode (l, m) the arrays (X, amp, phase),
    Omega-vs-time (X, Y) and the attributes of auxiliary-info."""

    attrs: dict
    modes: dict
    omega: tuple
    auxiliary: dict


def _spline_group(h5, name, x, y):
    g = h5.create_group(name)
    g.create_dataset("X", data=np.asarray(x, dtype=np.float64))
    g.create_dataset("Y", data=np.asarray(y, dtype=np.float64))
    g.create_dataset("deg", data=3)
    g.create_dataset("tol", data=0.0)
    g.create_dataset("errors", data=np.zeros(len(x)))


def write_lvk(path, record):
    """Write an LVKRecord (stages.analyze.lvk) atomically."""
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            for k, v in record.attrs.items():
                h5.attrs[k] = v
            for (l, m), (x, amp, phase) in record.modes.items():
                _spline_group(h5, f"amp_l{l}_m{m}", x, amp)
                _spline_group(h5, f"phase_l{l}_m{m}", x, phase)
            _spline_group(h5, "Omega-vs-time", *record.omega)
            h5.create_dataset("NRTimes", data=record.modes[(2, 2)][0])
            aux = h5.create_group("auxiliary-info")
            for k, v in {**record.auxiliary, **provenance()}.items():
                aux.attrs[k] = v


def read_lvk(path):
    """The LVKRecord of an LVK injection file; one sentence for anything else."""
    try:
        h5 = h5py.File(path, "r")
    except OSError:
        raise FileFormatError(f"{path} is not a readable HDF5 file") from None
    with h5:
        attrs = {k: _text(v) for k, v in h5.attrs.items()}
        if attrs.get("type") != TYPE:
            raise FileFormatError(f"{path} is not an LVK NR-injection file (its attribute "
                                  f"'type' is {attrs.get('type')!r}, not {TYPE!r})")
        try:
            modes = {}
            for name in h5:
                hit = _MODE.match(name)
                if hit:
                    l, m = int(hit.group(1)), int(hit.group(2))
                    ph = h5[f"phase_l{l}_m{m}"]
                    modes[(l, m)] = (h5[name]["X"][...], h5[name]["Y"][...], ph["Y"][...])
            omega = tuple(h5["Omega-vs-time"][k][...] for k in "XY")
            aux = {k: _text(v) for k, v in h5["auxiliary-info"].attrs.items()} \
                if "auxiliary-info" in h5 else {}
        except KeyError as err:
            raise FileFormatError(f"{path} is a damaged LVK file ({err})") from None
    if not modes:
        raise FileFormatError(f"{path} holds no amp_l*_m* modes")
    for (l, m), (x, amp, phase) in modes.items():
        if not (x.shape == amp.shape == phase.shape and np.all(np.diff(x) > 0)):
            raise FileFormatError(f"{path}: the mode ({l},{m}) needs increasing X and one "
                                  f"amp and phase per X")
    return LVKRecord(attrs, modes, omega, aux)


def _text(v):
    return v.decode() if isinstance(v, bytes) else v
