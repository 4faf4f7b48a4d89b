"""BSSN time evolution on the nested mesh: one time step for all levels (METHOD.md 4, 5.5).

State: one array u (levels, NVAR, nx, ny, nz) (stages.spacetime.mesh). A step of RK4 or
SSP-RK3 (stages.spacetime.rk) evaluates the right-hand side of every level
(stages.spacetime.bssn_rhs, with Kreiss-Oliger dissipation), the coarsest level's outer ghosts
by the radiative condition (stages.spacetime.boundary) unless the box is periodic, and after
each substep

  1. enforces det gt = 1 and tr At = 0 on every point (bssn_vars.enforce_constraints);
  2. fills ghosts level by level, coarse to fine: periodic or mirror fills on level 0, then on
     each finer level cubic prolongation from the level below into its outer ghosts (the
     levels share the time, so no interpolation in time is needed) and the mirror fills.

After the step, each fine level's interior is restricted (2^3 average) onto the coarse points
it covers, finest first, and the ghosts are filled again. dt = courant * dx_finest.

With params.subcycling, `advance` steps the levels Berger-Oliger fashion instead, each at its
own dt_l = courant * dx_l, the finer ones interpolated in time at their refinement boundaries
(stages.spacetime.subcycling); the driver's step is then the coarsest level's. `advance` is
what drivers call ("advance the mesh to t + dt"); `step` is the step of all levels together.

The step is the method of lines on centred differences; its Courant bound (stable_courant)
follows from the largest eigenvalue of the first-derivative stencil along the grid diagonal,
|lambda| dt <= sqrt(3) v rho_D courant, against the integrator's reach along the imaginary
axis (2 sqrt 2 for RK4, sqrt 3 for SSP-RK3), with v the fastest characteristic speed: 1, or
the gauge speed sqrt(f) of 1+log slicing.
"""

import math
from dataclasses import dataclass

import numpy as np

from stages.errors import UserInputError
from stages.spacetime import bssn_rhs
from stages.spacetime import bssn_vars as bv
from stages.spacetime.boundary import radiative_rhs, speeds
from stages.spacetime.mesh import tensor_parity
from stages.spacetime.refinement import (
    fill_mirror_ghosts,
    fill_periodic_ghosts,
    prolong_ghosts,
    restrict,
)
from stages.spacetime.rk import integrate
from stages.spacetime.subcycling import BergerOliger

BOUNDARIES = ("radiative", "periodic")
# reach of each integrator along the imaginary axis; spectral radius of the centred first
# derivative of each order, max over theta of |sum_m c_m sin(m theta)|
_IMAGINARY_REACH = {"rk4": 2.0 * math.sqrt(2.0), "ssprk3": math.sqrt(3.0)}
_D1_RADIUS = {4: 1.3722, 6: 1.5861}
# reach along the negative real axis (|R(z)| <= 1 for z in [-reach, 0])
_REAL_REACH = {"rk4": 2.7853, "ssprk3": 2.5127}

PARITY = tensor_parity(bv.BSSN_FIELDS)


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
    subcycling: bool = False  # Berger-Oliger: each level at its own dt_l = courant dx_l
    ko_lapse: tuple | None = None  # (eps_max, threshold, width) of bssn_rhs.lapse_dissipation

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
    damping = params.shift_gamma_coeff * params.eta  # d_t beta^i = C (Gt^i - eta beta^i)
    dt0 = params.courant * layout.dx(0)
    if params.subcycling and damping * dt0 >= _REAL_REACH[params.integrator]:
        raise UserInputError(
            f"with bssn.subcycling level 0 steps by courant dx_0 = {dt0:.3g}, and the Gamma "
            f"driver's damping C eta = {damping:.3g} needs a step below "
            f"{_REAL_REACH[params.integrator] / damping:.3g} with {params.integrator}: lower "
            f"bssn.eta, bssn.courant or grid.outer_boundary, or add a level inside")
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
        self._subcycler = None

    @property
    def dt(self):
        """The driver's step: courant dx of the finest level, or with subcycling of the
        coarsest (each finer level then takes its own courant dx_l)."""
        level = 0 if self.params.subcycling else self.layout.levels - 1
        return self.params.courant * self.layout.dx(level)

    def fill_level_ghosts(self, level_data, level, coarse=None):
        """One level's ghosts (NVAR, nx, ny, nz): level 0's periodic images, the outer shell of
        a finer level by prolongation of `coarse` (the level below at this level's time; None
        leaves the shell alone), then the mirror images."""
        lay = self.layout
        if level == 0 and self.params.boundary == "periodic":
            fill_periodic_ghosts(level_data, lay.ghost)
        if coarse is not None:
            prolong_ghosts(coarse, level_data, lay, level)
        fill_mirror_ghosts(level_data, lay, PARITY)

    def fill_ghosts(self, u, first=0, shell=None):
        """The ghosts of levels first, first + 1, ..., coarse to fine, each finer shell from
        the level below; the outer shell of level `first` > 0 from `shell` (its parent at this
        time, as BergerOliger.shell gives it; None leaves that shell alone)."""
        for level in range(first, self.layout.levels):
            coarse = (shell if level == first else u[level - 1]) if level else None
            self.fill_level_ghosts(u[level], level, coarse)

    def finish_substep(self, u, first=0, shell=None):
        """Algebraic constraints and ghosts of levels first, first + 1, ... (fill_ghosts)."""
        for level in range(first, self.layout.levels):
            bv.enforce_constraints(u[level])
        self.fill_ghosts(u, first, shell)

    def _interior_rate(self, y, level, out, sources):
        """d_t of one level on its interior points, and on level 0's outer ghosts by the
        radiative condition."""
        p = self.params
        bssn_rhs.rhs(y, self.layout.dx(level), p.fd_order, p.eta, p.eps_ko, sources, out,
                     harmonic_f=p.harmonic_f, harmonic_n=p.harmonic_n,
                     shift_gamma_coeff=p.shift_gamma_coeff, advect_lapse=p.advect_lapse,
                     advect_shift=p.advect_shift, ghost=self.layout.ghost,
                     workspace=self.workspace, ko_lapse=p.ko_lapse)
        if level == 0 and p.boundary == "radiative":
            radiative_rhs(y, out, self.layout, self.speed)

    def level_rate(self, y, level, out, sources=None):
        """d_t of one level y into out, its periodic and mirror ghosts filled as the state's; a
        finer level's outer shell is left alone (its stages take it from the level below)."""
        self._interior_rate(y, level, out, sources)
        self.fill_level_ghosts(out, level)
        return out

    def rhs(self, u, out, sources=None, first=0):
        """d_t u on levels first, first + 1, ... into out, ghosts included: level 0's outer
        ghosts by the radiative condition, the others filled as the state's are (mirror images,
        prolongation of the coarser level's rate; level `first` > 0 keeps its outer shell), so
        that the rate is a grid function like u and can be interpolated to the particles near a
        symmetry plane or a level's edge. The levels below `first` are left as they are."""
        for level in range(first, self.layout.levels):
            self._interior_rate(u[level], level, out[level],
                                None if sources is None else sources[level])
        self.fill_ghosts(out, first)
        return out

    def _buffers(self, u):
        if self._scratch is None or self._scratch[0].shape != u.shape:
            self._scratch = tuple(np.zeros_like(u) for _ in range(3))
        return self._scratch

    def step(self, u, dt, sources=None):
        """Every level advanced together by dt (a new array; u is untouched); sources
        (levels, NSOURCE, ...) or None, held over the step."""
        k, stage, acc = self._buffers(u)
        new = integrate(self.params.integrator, u, dt,
                        lambda y, s, out: self.rhs(y, out, sources),
                        lambda y, s: self.finish_substep(y), (k,) * 4, stage, acc)
        for level in range(self.layout.levels - 1, 0, -1):
            restrict(new, self.layout, level)
        self.finish_substep(new)
        return new

    def advance(self, u, dt, t=0.0, sources=None):
        """The mesh from t to t + dt (a new array; u is untouched): `step`, or with subcycling
        one step of the coarsest level with the finer ones catching up. sources: None, per
        level (levels, NSOURCE, ...), or a callable (level, time) -> (NSOURCE, ...) that
        subcycling calls at each stage's time (unsubcycled: once, at t)."""
        if not self.params.subcycling:
            if callable(sources):
                sources = [sources(level, t) for level in range(self.layout.levels)]
            return self.step(u, dt, sources)
        if self._subcycler is None:
            self._subcycler = BergerOliger(self)
        return self._subcycler.advance(u, dt, t, sources)
