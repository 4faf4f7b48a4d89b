"""BSSN time evolution on the nested mesh: one time step for all levels (METHOD.md 4, 5.5).

State: one array u (levels, NVAR, nx, ny, nz) (stages.spacetime.mesh). A step of RK4 or
SSP-RK3 evaluates the right-hand side of every level (stages.spacetime.bssn_rhs, with
Kreiss-Oliger dissipation), the coarsest level's outer ghosts by the radiative condition
(stages.spacetime.boundary) unless the box is periodic, and after each substep

  1. enforces det gt = 1 and tr At = 0 on every point (bssn_vars.enforce_constraints);
  2. fills ghosts level by level, coarse to fine: periodic or mirror fills on level 0, then on
     each finer level cubic prolongation from the level below into its outer ghosts (the
     levels share the time, so no interpolation in time is needed) and the mirror fills.

After the step, each fine level's interior is restricted (2^3 average) onto the coarse points
it covers, finest first, and the ghosts are filled again. dt = courant * dx_finest.

The step is the method of lines on centred differences; its Courant bound (stable_courant)
follows from the largest eigenvalue of the first-derivative stencil along the grid diagonal,
|lambda| dt <= sqrt(3) v rho_D courant, against the integrator's reach along the imaginary
axis (2 sqrt 2 for RK4, sqrt 3 for SSP-RK3), with v the fastest characteristic speed: 1, or
the gauge speed sqrt(f) of 1+log slicing.
"""

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import prange

from stages.errors import UserInputError
from stages.spacetime import bssn_rhs
from stages.spacetime import bssn_vars as bv
from stages.spacetime.boundary import radiative_rhs, speeds
from stages.spacetime.mesh import tensor_parity
from stages.spacetime.refinement import (
    fill_fine_ghosts,
    fill_mirror_ghosts,
    fill_periodic_ghosts,
    restrict,
)

INTEGRATORS = ("rk4", "ssprk3")
BOUNDARIES = ("radiative", "periodic")
# reach of each integrator along the imaginary axis; spectral radius of the centred first
# derivative of each order, max over theta of |sum_m c_m sin(m theta)|
_IMAGINARY_REACH = {"rk4": 2.0 * math.sqrt(2.0), "ssprk3": math.sqrt(3.0)}
_D1_RADIUS = {4: 1.3722, 6: 1.5861}

PARITY = tensor_parity(bv.BSSN_FIELDS)


@numba.njit(cache=True, parallel=True)
def _rk4_update(u, k, acc, stage, w, c):
    """acc += w k and stage = u + c k, in one pass over the flat arrays (c = 0: acc only)."""
    for i in prange(u.size):
        acc[i] += w * k[i]
        if c != 0.0:
            stage[i] = u[i] + c * k[i]


@numba.njit(cache=True, parallel=True)
def ssp_update(u, y, k, a, b, dt, out):
    """out = a u + b (y + dt k) over the flat arrays (out may be y): one SSP-RK3 stage
    combination, in one pass and without temporaries."""
    for i in prange(u.size):
        out[i] = a * u[i] + b * (y[i] + dt * k[i])


@dataclass(frozen=True)
class BSSNParams:
    fd_order: int = 4
    integrator: str = "rk4"
    courant: float = 0.25
    eps_ko: float = 0.2
    harmonic_f: float = 2.0  # d_t alpha = -f alpha^n K: (2, 1) 1+log, (1, 2) harmonic, f = 0 geodesic
    harmonic_n: float = 1.0
    shift_gamma_coeff: float = 0.75  # 0: the shift stays as it starts
    eta: float = 1.0
    advect_lapse: bool = False
    advect_shift: bool = False
    boundary: str = "radiative"

    @property
    def max_speed(self):
        return max(1.0, math.sqrt(self.harmonic_f))

    def stable_courant(self):
        return _IMAGINARY_REACH[self.integrator] / (
            math.sqrt(3.0) * self.max_speed * _D1_RADIUS[self.fd_order])


def check_params(params, layout):
    """One sentence for a parameter set that cannot work on this layout."""
    if params.fd_order not in _D1_RADIUS:
        raise UserInputError(f"bssn.fd_order must be 4 or 6, not {params.fd_order}")
    limit = params.stable_courant()
    if params.courant >= limit:
        raise UserInputError(
            f"bssn.courant = {params.courant:g} cannot be stable: {params.integrator} with "
            f"{params.fd_order}th-order differences and speed {params.max_speed:.3g} needs "
            f"courant < {limit:.3f} (0.25 is a safe choice)")
    if params.boundary == "periodic" and (layout.levels > 1 or layout.symmetry != "none"):
        raise UserInputError("a periodic box has one level and no symmetry; set grid.levels = 1 "
                             "and grid.symmetry = 'none', or use bssn.boundary = 'radiative'")
    if params.boundary == "radiative" and layout.transverse:
        raise UserInputError("a thin mesh (grid.transverse_points) needs bssn.boundary = "
                             "'periodic'")


class BSSNEvolution:
    """The vacuum (or externally sourced) BSSN system on a mesh layout."""

    def __init__(self, layout, params):
        check_params(params, layout)
        self.layout = layout
        self.params = params
        self.workspace = bssn_rhs.Workspace(layout.shape, layout.ghost)  # all levels share it
        self.speed = speeds(params.harmonic_f)
        self._scratch = None

    @property
    def dt(self):
        return self.params.courant * self.layout.dx(self.layout.levels - 1)

    def fill_ghosts(self, u):
        lay = self.layout
        for level in range(lay.levels):
            if level == 0 and self.params.boundary == "periodic":
                fill_periodic_ghosts(u[0], lay.ghost)
            if level > 0:
                fill_fine_ghosts(u, lay, level)
            fill_mirror_ghosts(u[level], lay, PARITY)

    def finish_substep(self, u):
        for level in range(self.layout.levels):
            bv.enforce_constraints(u[level])
        self.fill_ghosts(u)

    def rhs(self, u, out, sources=None):
        """d_t u on every level into out, ghosts included: level 0's outer ghosts by the
        radiative condition, the others filled as the state's are (mirror images, prolongation
        of the coarser level's rate), so that the rate is a grid function like u and can be
        interpolated to the particles near a symmetry plane or a level's edge."""
        p = self.params
        for level in range(self.layout.levels):
            bssn_rhs.rhs(u[level], self.layout.dx(level), p.fd_order, p.eta, p.eps_ko,
                         None if sources is None else sources[level], out[level],
                         harmonic_f=p.harmonic_f, harmonic_n=p.harmonic_n,
                         shift_gamma_coeff=p.shift_gamma_coeff, advect_lapse=p.advect_lapse,
                         advect_shift=p.advect_shift, ghost=self.layout.ghost,
                         workspace=self.workspace)
        if p.boundary == "radiative":
            radiative_rhs(u[0], out[0], self.layout, self.speed)
        self.fill_ghosts(out)
        return out

    def _buffers(self, u):
        if self._scratch is None or self._scratch[0].shape != u.shape:
            self._scratch = tuple(np.zeros_like(u) for _ in range(3))
        return self._scratch

    def step(self, u, dt, sources=None):
        """u advanced by dt (a new array; u is untouched)."""
        k, stage, acc = self._buffers(u)
        uf, kf, sf, af = (a.reshape(-1) for a in (u, k, stage, acc))  # flat views
        if self.params.integrator == "rk4":
            np.copyto(acc, u)
            src = u
            for weight, reach in ((1 / 6, 0.5), (1 / 3, 0.5), (1 / 3, 1.0), (1 / 6, 0.0)):
                self.rhs(src, k, sources)
                # acc collects the weighted slopes; stage is the next one's state u + reach dt k
                _rk4_update(uf, kf, af, sf, weight * dt, reach * dt)
                if reach:
                    self.finish_substep(stage)
                    src = stage
            new = acc.copy()
        else:  # SSP-RK3, Shu & Osher 1988
            self.rhs(u, k, sources)
            ssp_update(uf, uf, kf, 0.0, 1.0, dt, sf)
            self.finish_substep(stage)
            self.rhs(stage, k, sources)
            ssp_update(uf, sf, kf, 0.75, 0.25, dt, sf)
            self.finish_substep(stage)
            self.rhs(stage, k, sources)
            new = np.empty_like(u)
            ssp_update(uf, sf, kf, 1.0 / 3.0, 2.0 / 3.0, dt, new.reshape(-1))
        for level in range(self.layout.levels - 1, 0, -1):
            restrict(new, self.layout, level)
        self.finish_substep(new)
        return new
