"""Nested cubic mesh levels (box in box), cell-centred, with ghost zones and mirror symmetry.

Level l (0 = coarsest) covers [-R_l, R_l]^3 with R_l = outer / 2^l and the same number of
points per direction on every level, so the spacing halves with the extent:
dx_l = 2 R_l / points (METHOD.md 5.5). Points sit at cell centres,
    x_i = -R_l + (i - ghost + 1/2) dx_l,   i = 0 .. points + 2 ghost - 1,
so no point lies on a symmetry plane or on the origin (a puncture never sits on a node), and a
fine level's points are never a coarse level's points (restriction averages 2^3 children).

Symmetry: "bitant" keeps z >= 0, "octant" keeps x, y, z >= 0. A mirrored axis holds points/2
interior points from 0 to R_l; its ghosts below 0 are mirror images of interior points,
    x_i = (i - ghost + 1/2) dx_l,
and a field's value there is parity * value at -x (parity -1 for a component that changes sign
under the reflection, e.g. beta^z or gamma_xz for z -> -z).

A periodic single-level mesh may be thin: `transverse` points along y and z (same spacing), for
plane-wave tests whose fields do not depend on y or z (Alcubierre et al. 2004).

Grid functions of one kind are one array (levels, nvar, nx, ny, nz), ghosts included
(DESIGN.md: arrays per level; all levels share a shape, so one array holds them all).
"""

from dataclasses import dataclass

import numpy as np

from stages.errors import UserInputError

SYMMETRIES = {"none": (False, False, False), "bitant": (False, False, True),
              "octant": (True, True, True)}

# The 3+1 metric as grid functions, in the order every kernel uses (METHOD.md 2.1).
ADM_FIELDS = ("alpha", "beta_x", "beta_y", "beta_z",
              "gamma_xx", "gamma_xy", "gamma_xz", "gamma_yy", "gamma_yz", "gamma_zz")


def tensor_parity(fields):
    """(nvar, 3) reflection parities from the axis letters after the '_' of each field name:
    a component changes sign under x_d -> -x_d once per index d it carries."""
    par = np.ones((len(fields), 3), dtype=np.int64)
    for v, name in enumerate(fields):
        idx = name.split("_", 1)[1] if "_" in name else ""
        for d, axis in enumerate("xyz"):
            if idx.count(axis) % 2:
                par[v, d] = -1
    return par


@dataclass(frozen=True)
class MeshLayout:
    levels: int
    points: int  # interior points per direction on a level with no symmetry
    outer: float  # half-width of level 0 (code units)
    symmetry: str = "none"
    ghost: int = 4
    transverse: int = 0  # points along y and z of a thin single level; 0: `points`

    def __post_init__(self):
        if self.symmetry not in SYMMETRIES:
            raise UserInputError(f"unknown mesh symmetry '{self.symmetry}'; use one of "
                                 f"{', '.join(SYMMETRIES)}")
        if self.levels < 1 or self.points < 8 or self.points % 2:
            raise UserInputError(f"a mesh needs at least one level and an even number (>= 8) of "
                                 f"points per direction, not {self.levels} levels of {self.points}")
        if not self.outer > 0.0:
            raise UserInputError(f"the outer boundary must be > 0, not {self.outer}")
        if self.levels > 1 and self.points % 4:
            raise UserInputError(f"nested levels need a multiple of 4 points per direction (a fine "
                                 f"level's cells must halve whole coarse cells), not {self.points}")
        if self.transverse and (self.levels > 1 or self.symmetry != "none"
                                or self.transverse < self.ghost or self.transverse % 2):
            raise UserInputError(f"a thin mesh (transverse = {self.transverse} points) must be one "
                                 f"level without symmetry, with an even number >= {self.ghost} "
                                 f"of transverse points")

    @classmethod
    def from_scene(cls, grid):
        return cls(levels=grid["levels"], points=grid["points_per_level"],
                   outer=grid["outer_boundary"], symmetry=grid["symmetry"],
                   transverse=grid.get("transverse_points", 0))

    @property
    def mirrored(self):
        return SYMMETRIES[self.symmetry]

    def half_width(self, level):
        return self.outer / 2.0**level

    def dx(self, level):
        return 2.0 * self.half_width(level) / self.points

    def _points(self, d):
        return self.transverse if self.transverse and d > 0 else self.points

    @property
    def shape(self):
        """(nx, ny, nz) of one level's arrays, ghosts included."""
        return tuple((self._points(d) // 2 if m else self._points(d)) + 2 * self.ghost
                     for d, m in enumerate(self.mirrored))

    def origin(self, level):
        """(3,) coordinates of array index (0, 0, 0) of a level."""
        dx = self.dx(level)
        return np.array([(0.0 if m else -0.5 * self._points(d) * dx) + (0.5 - self.ghost) * dx
                         for d, m in enumerate(self.mirrored)])

    def axis(self, level, d):
        """Coordinates of the points along axis d (ghosts included)."""
        return self.origin(level)[d] + self.dx(level) * np.arange(self.shape[d])

    def interior(self, d):
        """Slice of the interior points along axis d."""
        return slice(self.ghost, self.shape[d] - self.ghost)

    def meta(self):
        """(origin (L,3), dx (L,), mirrored (3,) bool) as kernels take them."""
        return (np.array([self.origin(l) for l in range(self.levels)]),
                np.array([self.dx(l) for l in range(self.levels)]),
                np.array(self.mirrored, dtype=np.bool_))

    def coordinates(self, level):
        """(x, y, z) broadcastable coordinate arrays of a level."""
        x, y, z = (self.axis(level, d) for d in range(3))
        return x[:, None, None], y[None, :, None], z[None, None, :]

    def empty(self, nvar):
        return np.zeros((self.levels, nvar, *self.shape))

    def attrs(self):
        return {"levels": self.levels, "points_per_level": self.points,
                "outer_boundary": self.outer, "symmetry": self.symmetry, "ghost": self.ghost,
                "transverse_points": self.transverse}

    @classmethod
    def from_attrs(cls, a):
        return cls(levels=int(a["levels"]), points=int(a["points_per_level"]),
                   outer=float(a["outer_boundary"]), symmetry=str(a["symmetry"]),
                   ghost=int(a["ghost"]), transverse=int(a.get("transverse_points", 0)))
