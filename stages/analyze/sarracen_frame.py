"""A particle snapshot as a sarracen SarracenDataFrame (sarracen: SPH analysis and rendering in
Python, Harris & Tricco 2023, JOSS 8, 5263), with our kernel, smoothing lengths and units, so that
sarracen's interpolation and renders work on our particles.

  * Kernel: sarracen's own kernels are the M4, M5 and M6 splines; ours are Wendland C2/C4/C6
    (default C6) and M4. SphincsKernel gives sarracen any of ours: its weight w(q) is our
    numba kernel W(r = q h, h = 1) (support q < 2, 3D normalisation), and its line-of-sight
    table for column renders is our kernel integrated along z by Gauss-Legendre quadrature
    to 1e-10 (sarracen's default integrates its table by a 1000-point trapezoid rule).
  * Columns: x, y, z (position), h (smoothing length), vx, vy, vz (coordinate velocity),
    Sx, Sy, Sz, and every other per-particle dataset under its own name. Mass column
    baryon_number (nu), density column N_star (the computing-frame density N* = sum nu W that
    the SPH sums give), so sarracen's volume element is nu/N*, as in our SPH: the column of
    N_star integrates over the image to the baryon mass, and a slice of `density` is the rest
    frame n. sdf.units holds each column's units, sdf.params the time and the kernel.
"""

import functools
import tomllib

import numba
import numpy as np

from stages.errors import UserInputError
from stages.extras import need
from stages.io.particle_file import FIELD_UNITS, read_particles
from stages.physics.kernels import kernel_id, w, w_array

COLUMN_NODES = 32  # Gauss-Legendre nodes per panel of the line of sight


@functools.cache
def sphincs_kernel(name):
    """Our kernel `name` as a sarracen BaseKernel (module docstring); one object per kernel, so
    sarracen's numba functions, which take its weight as an argument, compile once for it."""
    base = need("sarracen.kernels", "viz", "sarracen rendering").BaseKernel
    kid = kernel_id(name)

    @numba.njit
    def weight(q, ndim):  # sarracen's signature; our kernels are 3D only
        return w(q, 1.0, kid)

    class SphincsKernel(base):
        def __init__(self):
            super().__init__()
            self.name = name
            self.w = weight

        @staticmethod
        def get_radius():
            return 2.0

        def get_column_kernel(self, samples=1000):
            """int W(sqrt(q^2 + z^2), 1) dz over the support at `samples` q in [0, 2]."""
            if self._column_cache is not None and len(self._column_cache) == samples:
                return self._column_cache
            q = np.linspace(0.0, 2.0, samples)[:, None]
            x, wts = np.polynomial.legendre.leggauss(COLUMN_NODES)
            # twice 0 <= z <= half, in two panels split at r = h: the kernels' kinks (r = 0
            # for Wendland, r = h for M4) are end points, where Gauss-Legendre needs no
            # smoothness
            kink = np.sqrt(np.maximum(1.0 - q * q, 0.0))
            half = np.sqrt(np.maximum(4.0 - q * q, 0.0))
            table = 0.0
            for lo, hi in ((0.0, kink), (kink, half)):
                z = lo + 0.5 * (hi - lo) * (x[None, :] + 1.0)
                r = np.sqrt(q * q + z * z)
                table = table + (hi - lo)[:, 0] * np.sum(w_array(r, 1.0, name) * wts, axis=1)
            self._column_cache = table
            return self._column_cache

    return SphincsKernel()


def snapshot_kernel(attrs):
    """The kernel name of a snapshot (its resolved scene's hydro.kernel; C6 where it has none)."""
    scene = attrs.get("scene")
    if not scene:
        return "wendland_c6"
    try:
        return tomllib.loads(scene)["hydro"]["kernel"]
    except (tomllib.TOMLDecodeError, KeyError):
        raise UserInputError("the snapshot's scene does not name its kernel") from None


def frame(arrays, attrs, kernel_name=None):
    """The SarracenDataFrame of a snapshot's (arrays, attrs) (module docstring)."""
    sarracen = need("sarracen", "viz", "a sarracen data frame")
    columns, units = {}, {}
    for key, value in arrays.items():
        value = np.asarray(value)
        if value.ndim == 2 and value.shape[1] == 3:
            names = {"position": "xyz", "velocity": ("vx", "vy", "vz")}.get(
                key, tuple(f"{key}{c}" for c in "xyz"))
            for c, col in enumerate(names):
                columns[col], units[col] = value[:, c], FIELD_UNITS.get(key, "code units")
        elif value.ndim == 1:
            col = "h" if key == "smoothing_length" else key
            columns[col], units[col] = value, FIELD_UNITS.get(key, "code units")
    name = kernel_name or snapshot_kernel(attrs)
    sdf = sarracen.SarracenDataFrame(columns, params={"time": float(attrs.get("time", 0.0)),
                                                      "kernel": name})
    sdf.xcol, sdf.ycol, sdf.zcol, sdf.hcol = "x", "y", "z", "h"
    sdf.mcol, sdf.rhocol = "baryon_number", "N_star"
    sdf.units = sdf.columns.to_series().map(units)
    sdf.kernel = sphincs_kernel(name)
    sdf.backend = "cpu"
    return sdf


def read_frame(path):
    """The SarracenDataFrame of the particle file `path`."""
    arrays, _, _, attrs = read_particles(path, kinds=("snapshot", "initial"))
    for key in ("smoothing_length", "N_star"):
        if key not in arrays:
            raise UserInputError(f"{path} has no {key}; sarracen's interpolation needs it")
    return frame(arrays, attrs)
