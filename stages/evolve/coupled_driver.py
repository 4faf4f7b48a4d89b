"""The coupled evolution of a bssn scene with particles: one loop, one time step (METHOD.md 4).

The state is the particles (x^i, S_i, e_hat) and the BSSN variables of every level, advanced
together by SSP-RK3 with dt = min(hydro criteria of the particle driver, courant dx_finest).
Each stage evaluation (METHOD.md 4):
  1. the metric of the stage's BSSN state at the particles (quintic Hermite), con2prim;
  2. T_munu of every particle, mapped to every level by LRE-MOOD (stages.coupling.tmunu),
     and the BSSN sources rho, S_i, S_ij with that level's metric;
  3. the BSSN right-hand side with those sources; its d_t of alpha, beta, gamma_ij at the
     particles give the energy equation's source Lambda;
  4. the SPH right-hand side.
After each stage the BSSN state gets its algebraic constraints and ghosts, after the step the
restriction (stages.spacetime.bssn_evolution). Initial metric: the star's TOV solution as BSSN
variables (K_ij = 0, beta = 0). The run directory adds metric.nc (the BSSN state at the last
checkpoint, written right after checkpoint.h5 and with its time; a restart continues from the
pair) to the particle driver's files, and the diagnostics (a row every
output.diagnostics_every, every step by default) add the minimum lapse on the mesh,
the constraint norms when output.diagnostics asks for "constraints" (a Ricci pass over every
level), and, with a [gw] table, the psi4 modes on spheres outside the star.
"""

import time

import numpy as np

from stages.coupling.tmunu import map_to_mesh, mesh_sources, particle_tmunu
from stages.errors import SimulationError, UserInputError
from stages.evolve.driver import Run
from stages.evolve.run_common import Psi4Record, RowSchedule
from stages.evolve.vacuum_driver import bssn_params
from stages.io.grid_file import read_grid, write_grid
from stages.io.scene import dump_scene
from stages.spacetime import bssn_diagnostics as bd
from stages.spacetime import bssn_vars as bv
from stages.spacetime.bssn_evolution import BSSNEvolution
from stages.spacetime.evolving import EvolvingSpacetime
from stages.spacetime.refinement import restrict
from stages.spacetime.rk import ssp_update
from stages.spacetime.tov_metric import tov_bssn

# The outer boundary's radiative condition assumes vacuum with 1/r fall-off: keep it at least
# this many stellar radii out.
BOUNDARY_MIN = 1.5


class CoupledRun(Run):
    def __init__(self, scene, state, box, outdir, rows=None, progress=None, problem=None,
                 spacetime=None, star=None):
        super().__init__(scene, state, box, outdir, rows=rows, progress=progress,
                         problem=problem, spacetime=spacetime, star=star)
        self.layout = spacetime.layout
        self.bssn = BSSNEvolution(self.layout, bssn_params(scene))
        self.weights = bd.composite_weights(self.layout)
        self.mapping = {}  # MOOD counters summed over the run
        self._sources0 = None
        self._sources = None  # the source buffers of _source_buffer
        self._buffers = None  # the rate and the two stage states, reused from step to step
        self.psi4 = None
        if "gw" in scene:
            surface = float(star["tov"]["R_iso"])
            if min(scene["gw"]["radii"]) <= surface:
                raise UserInputError(f"gw.radii must lie outside the star (R = {surface:.4g} in "
                                     f"isotropic coordinates): psi4 is the vacuum Weyl scalar")
            self.psi4 = Psi4Record(scene, self.layout, self.bssn.params.fd_order)
        if self.psi4 is not None and state is not None and state.step > 0:  # a restart
            self.psi4.restore(self.out / "diagnostics.nc", state.t)
        # rows (and psi4) every output.diagnostics_every of time; con2prim_floored counts the
        # floored evaluations since the last row
        self.schedule = RowSchedule(scene["output"]["diagnostics_every"])
        self._floored = 0

    @property
    def u(self):
        return self.spacetime.u

    @classmethod
    def _spacetime_for(cls, scene, star, layout, record, grid):
        if scene["bssn"]["subcycling"]:
            raise UserInputError("bssn.subcycling is for vacuum bssn scenes: the particles "
                                 "share every stage with the metric, so a scene with particles "
                                 "steps all levels together; set bssn.subcycling = false")
        if grid is not None:
            raise UserInputError("--grid gives the frozen metric of a cowling scene; a bssn "
                                 "scene starts from the star's TOV solution")
        if layout.outer < BOUNDARY_MIN * star.R_iso:
            raise UserInputError(
                f"the star (R_iso = {star.R_iso:.4g}) does not fit the mesh: the radiative outer "
                f"boundary must lie in vacuum, grid.outer_boundary >= {BOUNDARY_MIN:g} R_iso = "
                f"{BOUNDARY_MIN * star.R_iso:.4g} (now {layout.outer:.4g})")
        params = bssn_params(scene)
        u = tov_bssn(star, layout, params.fd_order)
        BSSNEvolution(layout, params).finish_substep(u)
        return EvolvingSpacetime(layout, u)

    # --- one stage ------------------------------------------------------------------------
    def _matter(self, ev, s, stage):
        """(levels, NSOURCE, ...) BSSN sources from the particles of an evaluation: T_munu
        mapped into the stage's source buffer, then turned into the sources in place."""
        t0 = time.perf_counter()
        T = particle_tmunu(ev.metric.g, ev.v, ev.n, ev.u, ev.p)
        grid, counts = map_to_mesh(self.layout, s.x, T, s.nu / ev.N, ev.h, full_set=True,
                                   sph_kernel=self.params.kernel, out=self._source_buffer(stage))
        for k, c in counts.items():
            self.mapping[k] = self.mapping.get(k, 0) + c
        self._counts = counts
        src = mesh_sources(grid, self.spacetime.adm)
        ev.timing["lre_mood"] = time.perf_counter() - t0
        return src

    def _source_buffer(self, stage):
        """The sources of stage 0 (kept for the step's constraint norms) and of the later
        stages (each consumed by its own right-hand side): two buffers, reused every step."""
        shape = (self.layout.levels, 10, *self.layout.shape)
        if self._sources is None or self._sources[0].shape != shape:
            self._sources = [np.zeros(shape) for _ in range(2)]
        return self._sources[min(stage, 1)]

    def _complete(self, ev, s, K, stage):
        """Steps 2-4 of the module doc for an evaluation whose primitives are known."""
        self._checked_primitives(ev, stage)
        src = self._matter(ev, s, stage)
        t0 = time.perf_counter()
        k = self.bssn.rhs(self.u, self._buffer(0), src)
        t1 = time.perf_counter()
        self.spacetime.update(self.u, k)
        ev.metric.dtg = self.spacetime.rate_at(s.x)
        ev.timing["bssn"] = t1 - t0
        ev.timing["metric"] = ev.timing.get("metric", 0.0) + time.perf_counter() - t1
        ev = self._checked(self.system.derivatives(ev, K), stage)
        return ev, k, src

    def _checked_primitives(self, ev, stage):
        if ev.failed:
            self._checked(ev, stage)

    def _stage(self, s, u, K, stage):
        self.spacetime.update(u)
        ev = self.system.primitives(s)
        return self._complete(ev, s, K, stage)[:2]

    def _buffer(self, i):
        """Scratch grid i (0: the rate, 1 and 2: the stage states): each is consumed before it
        is written again within a step (the rate of a stage by the next stage's state)."""
        if self._buffers is None or self._buffers[0].shape != self.u.shape:
            self._buffers = [np.zeros_like(self.u) for _ in range(3)]
        return self._buffers[i]

    def _grid_combine(self, a, b, wa, wb, dt, k, out):
        """wa a + wb (b + dt k) into out, then the substep's algebraic constraints and ghosts."""
        ssp_update(a.reshape(-1), b.reshape(-1), k.reshape(-1), wa, wb, dt, out.reshape(-1))
        self.bssn.finish_substep(out)
        return out

    def step(self, t_stop):
        u = self.u
        try:
            return self._step(t_stop, u)
        except SimulationError:
            self.spacetime.update(u)  # the checkpoint takes the step's initial metric
            raise

    def _step(self, t_stop, u):
        s = self.state
        ev0 = self.system.primitives(s)
        self._checked_primitives(ev0, 0)
        K, s_now = self.system.steer(s, ev0, s.dt_prev)
        ev0, k0, self._sources0 = self._complete(ev0, s, K, 0)
        counts0 = self._counts  # LRE-MOOD's orders and fallbacks at the step's first stage
        dt = min(self.hydro_dt(s, ev0), self.bssn.dt, t_stop - s.t)
        y1 = self._combine(s, s, 0.0, 1.0, dt, ev0)
        u1 = self._grid_combine(u, u, 0.0, 1.0, dt, k0, self._buffer(1))
        ev1, k1 = self._stage(y1, u1, K, 1)
        y2 = self._combine(s, y1, 0.75, 0.25, dt, ev1)
        u2 = self._grid_combine(u, u1, 0.75, 0.25, dt, k1, self._buffer(2))
        ev2, k2 = self._stage(y2, u2, K, 2)
        new = self._combine(s, y2, 1.0 / 3.0, 2.0 / 3.0, dt, ev2)
        u_new = np.empty_like(u)
        ssp_update(u.reshape(-1), u2.reshape(-1), k2.reshape(-1), 1.0 / 3.0, 2.0 / 3.0, dt,
                   u_new.reshape(-1))
        for level in range(self.layout.levels - 1, 0, -1):
            restrict(u_new, self.layout, level)
        self.bssn.finish_substep(u_new)
        if not np.all(np.isfinite(u_new)):
            raise SimulationError(f"the metric became non-finite at t = {s.t + dt:.6g} "
                                  f"(step {s.step + 1})")
        new.t, new.step, new.s_prev, new.dt_prev, new.K = s.t + dt, s.step + 1, s_now, dt, K
        self._floored += ev0.floored + ev1.floored + ev2.floored
        if self.schedule.due(s.t, self.rows):
            row = self._diagnostics(s, ev0, dt, self._floored, ev1)
            if "constraints" in self.diagnostics:  # a Ricci pass over every level: on request
                row |= bd.constraint_norms(u, self.layout, self.bssn.params, self.weights,
                                           self._sources0)
            row["min_lapse_mesh"] = bd.min_lapse(u, self.layout)
            row |= {f"lre_{k}": v for k, v in counts0.items()}
            if self.psi4 is not None:  # vacuum psi4: the spheres must lie outside the star
                self.psi4.record(s.t, u)
            self.rows.append(row)
            self._floored = 0
            self.schedule.made(s.t)
        self.state = new
        self.spacetime.update(u_new)
        return ev0

    # --- output -------------------------------------------------------------------------
    def timeseries_groups(self):
        return self.psi4.groups() if self.psi4 is not None else None

    def write_checkpoint(self, state=None):
        super().write_checkpoint(state)
        s = state or self.state
        write_grid(self.out / "metric.nc", self.layout, bv.BSSN_FIELDS, self.u,
                   {"kind": "checkpoint", "time": s.t, "step": s.step,
                    "scene": dump_scene(self.scene)})

    @classmethod
    def _spacetime_at_checkpoint(cls, outdir, t):
        """The BSSN state written with the particle checkpoint (same time, or refused)."""
        path = outdir / "metric.nc"
        if not path.exists():
            raise UserInputError(f"{outdir} holds no metric.nc to restart the metric from")
        layout, fields, u, attrs = read_grid(path)
        if tuple(fields) != bv.BSSN_FIELDS or float(attrs.get("time", -1.0)) != t:
            raise UserInputError(f"{path} does not hold the BSSN state of the particle "
                                 f"checkpoint at t = {t:.6g}; the run cannot be restarted")
        return EvolvingSpacetime(layout, np.ascontiguousarray(u))

