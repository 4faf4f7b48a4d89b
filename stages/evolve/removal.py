"""Particles swallowed by a black hole: removed from the evolution, kept in an account.

A particle whose lapse falls below collapse.removal_lapse (the talk's 0.02; METHOD.md 5.6), or
that lies within collapse.horizon_fraction of the smallest coordinate radius of the last
apparent horizon found, is deep inside the hole: nothing it does can reach the outside, and
its con2prim becomes ill-conditioned as alpha -> 0. It is taken out of the state at the start
of a step, so it no longer sources T_munu nor enters any neighbour sum. Its id, the time, its
baryon number nu, its energy nu e_hat and its position go to the account, written as the
group "swallowed" of diagnostics.nc (dim particle), so that

    sum of nu over the live particles + swallowed_baryon_number = the initial sum

to round-off, and the ejecta analysis, which matches particles by id, sees who was lost when.

Why the state shrinks instead of carrying a mask: every particle kernel (neighbours, density,
forces, the mapping to the mesh) would otherwise test the mask in its inner loop, and the
dead would still cost memory and tree work for the rest of the run; removal is rare (a few
events per collapse), so one compaction per event is the cheaper and simpler contract.
"""

import numpy as np
import xarray as xr

from stages.evolve.sr_system import State
from stages.io.timeseries import has_group, read_timeseries

_PER_PARTICLE = ("x", "S", "e", "K", "nu", "ids", "p", "s_prev", "h")


class SwallowedAccount:
    GROUP = "swallowed"

    def __init__(self, table):
        self.removal_lapse = float(table["removal_lapse"])
        self.horizon_fraction = float(table["horizon_fraction"])
        self.ids, self.times, self.nu, self.energy, self.x = [], [], [], [], []

    def doomed(self, s, lapse, horizon=None, fraction=None):
        """Mask of the particles of state s to remove: lapse (n,) below the removal lapse, or
        within `fraction` (default collapse.horizon_fraction) of the smallest coordinate
        radius of horizon, a found horizon's record row or None."""
        mask = lapse < self.removal_lapse
        fraction = self.horizon_fraction if fraction is None else fraction
        if horizon is not None and fraction > 0.0:
            centre = np.array([horizon["centre_x"], horizon["centre_y"], horizon["centre_z"]])
            r = np.linalg.norm(s.x - centre, axis=1)
            mask |= r < fraction * horizon["radius_min"]
        return mask

    def remove(self, s, mask):
        """The state s without the particles of mask, which go to the account at time s.t."""
        self.ids.extend(s.ids[mask].tolist())
        self.times.extend([s.t] * int(np.count_nonzero(mask)))
        self.nu.extend(s.nu[mask].tolist())
        self.energy.extend((s.nu[mask] * s.e[mask]).tolist())
        self.x.extend(s.x[mask].tolist())
        keep = ~mask
        arrays = {k: (None if getattr(s, k) is None else getattr(s, k)[keep].copy())
                  for k in _PER_PARTICLE}
        return State(**arrays, t=s.t, step=s.step, dt_prev=s.dt_prev)

    def row(self):
        """The account's totals, for every diagnostics row."""
        return {"swallowed_particles": len(self.ids),
                "swallowed_baryon_number": float(np.sum(self.nu)),
                "swallowed_energy": float(np.sum(self.energy))}

    def dataset(self):
        x = np.array(self.x).reshape(-1, 3)
        ds = xr.Dataset({"time": ("particle", np.array(self.times)),
                         "baryon_number": ("particle", np.array(self.nu)),
                         "energy": ("particle", np.array(self.energy)),
                         "x": ("particle", x[:, 0]), "y": ("particle", x[:, 1]),
                         "z": ("particle", x[:, 2])},
                        coords={"id": ("particle", np.array(self.ids, dtype=np.int64))})
        ds.attrs.update({"format": "sphincs-swallowed", "format_version": 1,
                         "removal_lapse": self.removal_lapse,
                         "horizon_fraction": self.horizon_fraction,
                         "energy": "nu e_hat, the canonical energy of the removed particle"})
        return ds

    def groups(self):
        return {self.GROUP: self.dataset()} if self.ids else {}

    def restore(self, path, t):
        """Keep the removals of an earlier run before time t (a restart from a checkpoint at
        t, which was written before the step from t removed anything)."""
        if not (path.exists() and has_group(path, self.GROUP)):
            return
        ds = read_timeseries(path, self.GROUP)
        keep = ds["time"].values < t
        self.ids = ds["id"].values[keep].tolist()
        self.times = ds["time"].values[keep].tolist()
        self.nu = ds["baryon_number"].values[keep].tolist()
        self.energy = ds["energy"].values[keep].tolist()
        self.x = np.stack([ds[c].values[keep] for c in "xyz"], axis=1).tolist()
