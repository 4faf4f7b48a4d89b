"""What every evolution loop shares: output schedules, the restart check, the psi4 record."""

import math

import numpy as np
import xarray as xr

from stages.errors import UserInputError
from stages.io.timeseries import has_group, read_timeseries
from stages.spacetime.psi4 import Extraction


def next_multiple(t, every):
    """The first multiple of `every` after t (output times land on multiples)."""
    return (math.floor(t / every + 1e-9) + 1) * every


class RowSchedule:
    """When a bssn run's next row of diagnostics is due: every `every` of time (0: every step).
    The first call takes the rows already made (a restart's restored ones), so a restarted run
    keeps the continuous run's row times; a row that already exists at t is not made again."""

    def __init__(self, every):
        self.every = every
        self.next = None

    def due(self, t, rows):
        if self.next is None:
            self.next = rows[-1]["time"] + self.every if rows else t
        if rows and rows[-1]["time"] == t:
            return False
        return t >= self.next - 1e-12 * max(1.0, t)

    def made(self, t):
        """A row was made at t."""
        self.next = t + self.every


def check_same_physics(scene, old, path, tables):
    """A restart must continue the same physics: the tables of the resolved scene `old` that
    wrote the checkpoint must equal the scene's, but for t_end and the name."""
    for table in tables:
        a = {k: v for k, v in old.get(table, {}).items() if k not in ("t_end", "name")}
        b = {k: v for k, v in scene.get(table, {}).items() if k not in ("t_end", "name")}
        if a != b:
            raise UserInputError(f"the checkpoint {path} was written by a different scene "
                                 f"([{table}] differs); restart with the scene that made it")


class Psi4Record:
    """psi4 modes on the extraction spheres of a bssn scene's [gw] table, one sample per
    diagnostics row; written as the group "psi4" of diagnostics.nc (dims time, radius, mode;
    coordinates l(mode), m(mode)), the format the GW analysis reads (GW.md C.9)."""

    GROUP = "psi4"

    def __init__(self, scene, layout, fd_order):
        gw = scene["gw"]
        self.extraction = Extraction(layout, gw["radii"], gw["l_max"], gw["n_theta"],
                                     gw["n_phi"], fd_order)
        self.times, self.values = [], []
        self.adm_mass = 0.0

    def record(self, t, u):
        if not (self.times and self.times[-1] == t):
            self.times.append(t)
            self.values.append(self.extraction(u))

    def dataset(self):
        ex = self.extraction
        v = np.array(self.values).reshape(len(self.times), len(ex.radii), len(ex.modes))
        dims = ("time", "radius", "mode")
        ds = xr.Dataset({"psi4_re": (dims, v.real), "psi4_im": (dims, v.imag)},
                        coords={"time": np.array(self.times), "radius": ex.radii,
                                "l": ("mode", [l for l, _ in ex.modes]),
                                "m": ("mode", [m for _, m in ex.modes])})
        ds.attrs.update({
            "format": "sphincs-psi4", "format_version": 1, "tetrad": "BCL-5.6",
            "convention": "psi4 = hdd_plus - i hdd_cross",
            "normalisation": "psi4^lm(t, r) = oint psi4 conj(-2Y_lm) dOmega (not times r); "
                             "LAL's -2Y_lm", "adm_mass": self.adm_mass,
            "n_theta": ex.n_theta, "n_phi": ex.n_phi, "fd_order": ex.fd_order,
            "origin": "0 0 0", "radius_kind": "coordinate"})
        return ds

    def groups(self):
        return {self.GROUP: self.dataset()} if self.times else {}

    def restore(self, path, t):
        """Keep the samples of an earlier run up to time t (a restart)."""
        if not (path.exists() and has_group(path, self.GROUP)):
            return
        ds = read_timeseries(path, self.GROUP)
        if list(ds["radius"].values) != list(self.extraction.radii) or \
                ds.sizes["mode"] != len(self.extraction.modes):
            raise UserInputError(f"{path} holds psi4 on other spheres or modes than the scene's "
                                 f"[gw] table; restart with the scene that made it")
        keep = ds["time"].values <= t * (1 + 1e-12)
        self.times = list(ds["time"].values[keep])
        vals = ds["psi4_re"].values[keep] + 1j * ds["psi4_im"].values[keep]
        self.values = list(vals)
