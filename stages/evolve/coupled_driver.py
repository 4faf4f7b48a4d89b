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
variables (K_ij = 0, beta = 0), or for a LORENE binary's particle file its LORENE metric
(stages.evolve.binary_start; the run then holds binary.h5 where a star's holds star.h5).
The run directory adds metric.nc (the BSSN state at the last checkpoint, written right after
checkpoint.h5 and with its time; a restart continues from the pair) to the particle driver's
files, and the diagnostics (a row every
output.diagnostics_every, every step by default) add the minimum lapse on the mesh,
the constraint norms when output.diagnostics asks for "constraints" (a Ricci pass over every
level), and, with a [gw] table, the psi4 modes on spheres outside the star.

With bssn.subcycling the levels that the matter cannot reach within one of their steps step
on their own, Berger-Oliger fashion, and only the finer ones with the particles (the
subcycling section below); level 0's step is cut at the next output time, so checkpoints find
every level at the particles' time, and the rows between take the subcycled levels'
continuous extensions. Rows then add levels_subcycled, the number of such levels.

A collapse (issue 18): with a [collapse] table, the particles deep inside a black hole leave
the state at the start of a step for the swallowed account (stages.evolve.removal). When
fewer than one SPH neighbourhood would be left, the tail begins: the particles inside the
last horizon found leave too, and those outside go on as test particles on geodesics
(stages.evolve.geodesic_particles) until the hole takes them, while the metric evolves in
vacuum to the end of the run, so that the horizon settles; rows then count them as
geodesic_particles, and a restart recognises the tail by its particle count. Without a
horizon found the run ends there instead. collapse.add_level_below adds finer levels as the
mesh's minimum lapse falls, until a horizon is found; collapse.drop_level_above switches an
added level off once the horizon outgrows it (_regrid_if_due). Particles beyond the mesh move
in the monopole metric (GRHydro.metric_at) and are left out of T_munu.
"""

import time

import numpy as np

from stages.coupling.tmunu import map_to_mesh, mesh_sources, particle_tmunu, vacuum_counts
from stages.errors import SimulationError, UserInputError
from stages.evolve import binary_start
from stages.evolve.driver import Run, check_cold_eos
from stages.evolve.geodesic_particles import GeodesicParticles, hand_over
from stages.evolve.removal import SwallowedAccount
from stages.evolve.run_common import HorizonRecord, Psi4Record, RowSchedule
from stages.evolve.star_start import fluid_state
from stages.evolve.vacuum_driver import bssn_params
from stages.initial_data import bns
from stages.io.grid_file import read_grid, write_grid
from stages.io.scene import dump_scene
from stages.particles.tree import in_spatial_order
from stages.physics.eos import eos_from_attrs
from stages.spacetime import bssn_diagnostics as bd
from stages.spacetime import bssn_vars as bv
from stages.spacetime.adm_surface import ADMSurfaces
from stages.spacetime.bssn_evolution import PARITY, BSSNEvolution
from stages.spacetime.evolving import EvolvingSpacetime
from stages.spacetime.fd import reach
from stages.spacetime.mesh import MeshLayout
from stages.spacetime.refinement import add_finest_level, drop_finest_level, restrict
from stages.spacetime.rk import TABLEAUX, ssp_update
from stages.spacetime.subcycling import BergerOliger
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
        self._rest = None  # (levels, 6, ...) beta_0, Gt_0 of bssn.shift_rest = "initial"
        if self.bssn.params.shift_rest == "initial":
            self._set_shift_rest(state)
        self.mask_radius = scene["bssn"]["constraint_mask_radius"]  # a hole's interior
        self.weights = bd.composite_weights(self.layout, self.mask_radius)
        self._mask_used = self.mask_radius
        self.mapping = {}  # MOOD counters summed over the run
        self._sources0 = None
        self._sources = None  # the source buffers of _source_buffer
        self._buffers = None  # the rate and the two stage states, reused from step to step
        self._spare = None  # the next step's state (the last but one), reused
        self._composite = None  # the mesh at the particles' time for a row, when subcycled
        self.psi4 = None
        if "gw" in scene:
            surface, what = matter_radius(star)
            if min(scene["gw"]["radii"]) <= surface:
                raise UserInputError(f"gw.radii must lie outside the matter ({what} {surface:.4g}"
                                     f"): psi4 is the vacuum Weyl scalar")
            self.psi4 = Psi4Record(scene, self.layout, self.bssn.params.fd_order)
        radii = scene["output"]["adm_radii"]
        self.adm = ADMSurfaces(radii, self.layout) if radii else None
        self.horizons = (HorizonRecord(scene["horizons"], self.layout)
                         if "horizons" in scene else None)
        self.swallowed = SwallowedAccount(scene["collapse"]) if "collapse" in scene else None
        self.refinement = _refinement(scene)
        if state is not None and state.step > 0:  # a restart
            for record in (self.psi4, self.horizons, self.swallowed):
                if record is not None:
                    record.restore(self.out / "diagnostics.nc", state.t)
            if self.swallowed is not None and len(state.nu) < self.params.n_nb + 2:
                self._begin_tail()  # only the tail has fewer than one neighbourhood
        # rows (and psi4) every output.diagnostics_every of time; con2prim_floored counts the
        # floored evaluations since the last row
        self.schedule = RowSchedule(scene["output"]["diagnostics_every"])
        self._floored = 0
        # subcycling: the levels below `first` step on their own (module doc)
        self.clock = BergerOliger(self.bssn) if self.bssn.params.subcycling else None
        self.first = 0
        self._frozen = None  # their sources, held over each of their steps

    @property
    def u(self):
        return self.spacetime.u

    def _set_shift_rest(self, state):
        """bssn.shift_rest = "initial": the Gamma driver rests at the initial state's shift and
        Gt^i (BSSNEvolution.set_rest); a restart reads them from REST_FILE, which the first
        checkpoint writes beside the run."""
        path = self.out / REST_FILE
        if state is None or state.step == 0:
            u = self.spacetime.u
            rest = np.concatenate([u[:, bv.BETA:bv.BETA + 3], u[:, bv.GAM:bv.GAM + 3]], axis=1)
        else:
            if not path.exists():
                raise UserInputError(f"{self.out} holds no {REST_FILE}, the Gamma driver's rest "
                                     f"point (bssn.shift_rest = 'initial'): restart with the "
                                     f"bssn table of the run that wrote the checkpoint")
            layout, fields, rest, _ = read_grid(path)
            if tuple(fields) != REST_FIELDS or layout.shape != self.layout.shape \
                    or layout.levels != self.layout.levels:
                raise UserInputError(f"{path} is not the rest point of this run's mesh")
        self._rest = np.ascontiguousarray(rest)
        self.bssn.set_rest(self._rest[:, :3], self._rest[:, 3:])

    @classmethod
    def from_initial(cls, scene, path, outdir, progress=None, grid=None):
        if not binary_start.is_binary_file(path):
            return super().from_initial(scene, path, outdir, progress, grid)
        if grid is not None:
            raise UserInputError("--grid gives the frozen metric of a cowling scene; a binary "
                                 "takes its metric from its own grid file or LORENE solution")
        return cls._from_binary(scene, path, outdir, progress)

    @classmethod
    def _from_binary(cls, scene, path, outdir, progress):
        """A LORENE binary's particles and metric (stages.evolve.binary_start)."""
        arrays, eos_attrs, attrs = binary_start.read_binary_particles(path)
        check_cold_eos(scene, eos_attrs, path)
        binary_start.check_neighbours(scene, attrs, path)
        layout = MeshLayout.from_scene(scene["grid"])
        x = np.ascontiguousarray(arrays["position"], dtype=np.float64)
        v, nu = arrays["velocity"], arrays["baryon_number"]
        binary_start.check_symmetry(layout, x, v, nu, path)
        binary_start.check_fits(layout, x, path)
        data, gattrs = binary_start.binary_metric(layout, attrs, path,
                                                  eos_from_attrs(eos_attrs))
        record = binary_start.binary_record(eos_attrs, attrs, gattrs, arrays)
        arrays = in_spatial_order(arrays)  # after the record, which checks the file's order
        x = np.ascontiguousarray(arrays["position"], dtype=np.float64)
        v, nu = arrays["velocity"], arrays["baryon_number"]
        params = bssn_params(scene)
        u = bns.bssn_levels(layout, data, params.fd_order)
        BSSNEvolution(layout, params).finish_substep(u)
        lo = np.full(3, -layout.outer)
        run = cls(scene, None, (lo, -lo, ()), outdir, progress=progress,
                  spacetime=EvolvingSpacetime(layout, u), star=record)
        run.state = fluid_state(x, nu, v, run.system.metric_at(x), arrays, run.system,
                                run.params)
        return run

    @classmethod
    def _spacetime_for(cls, scene, star, layout, record, grid):
        if scene["bssn"]["subcycling"] and scene["bssn"]["integrator"] != "ssprk3":
            raise UserInputError("a subcycled scene with particles needs bssn.integrator = "
                                 "'ssprk3': the levels that step with the particles take the "
                                 "particles' SSP-RK3 stages")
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
        mapped into the stage's source buffer, then turned into the sources in place (on the
        levels that step with the particles; at stage 0 on all)."""
        t0 = time.perf_counter()
        if self.in_tail:  # test particles source nothing: vacuum
            grid, counts = self._source_buffer(stage), vacuum_counts(self.layout)
            grid.fill(0.0)
        else:
            T = particle_tmunu(ev.metric.g, ev.v, ev.n, ev.u, ev.p)
            T[ev.metric.level < 0] = 0.0  # off the mesh: in the monopole, sourcing nothing
            grid, counts = map_to_mesh(self.layout, s.x, T, s.nu / ev.N, ev.h, full_set=True,
                                       sph_kernel=self.params.kernel,
                                       out=self._source_buffer(stage))
        for k, c in counts.items():
            self.mapping[k] = self.mapping.get(k, 0) + c
        self._counts = counts
        src = mesh_sources(grid, self.spacetime.adm, 0 if stage == 0 else self.first)
        ev.timing["lre_mood"] = time.perf_counter() - t0
        return src

    def _source_buffer(self, stage):
        """The sources of stage 0 (kept for the step's constraint norms) and of the later
        stages (each consumed by its own right-hand side): two buffers, reused every step."""
        shape = (self.layout.levels, 10, *self.layout.shape)
        if self._sources is None or self._sources[0].shape != shape:
            self._sources = [np.zeros(shape) for _ in range(2)]
        return self._sources[min(stage, 1)]

    def _complete(self, ev, s, K, stage, t_stop=None):
        """Steps 2-4 of the module doc for an evaluation whose primitives are known; at stage
        0 of a subcycled run, first the steps of the levels below `first` that are due."""
        self._checked_primitives(ev, stage)
        src = self._matter(ev, s, stage)
        if stage == 0 and self.clock is not None:
            self._subcycle(s, ev, src, t_stop)
        t0 = time.perf_counter()
        k = self.bssn.rhs(self.u, self._buffer(0), src, self.first)
        t1 = time.perf_counter()
        self.spacetime.update(self.u, k, self.first)
        ev.metric.dtg = self.spacetime.rate_at(s.x)
        ev.timing["bssn"] = t1 - t0
        ev.timing["metric"] = ev.timing.get("metric", 0.0) + time.perf_counter() - t1
        ev = self._checked(self.system.derivatives(ev, K), stage)
        return ev, k, src

    def _checked_primitives(self, ev, stage):
        if ev.failed:
            self._checked(ev, stage)

    def _stage(self, s, u, K, stage):
        self.spacetime.update(u, first=self.first)
        ev = self.system.primitives(s)
        return self._complete(ev, s, K, stage)[:2]

    def _buffer(self, i):
        """Scratch grid i (0: the rate, 1 and 2: the stage states): each is consumed before it
        is written again within a step (the rate of a stage by the next stage's state)."""
        if self._buffers is None or self._buffers[0].shape != self.u.shape:
            self._buffers = [np.zeros_like(self.u) for _ in range(3)]
        return self._buffers[i]

    def _grid_combine(self, a, b, wa, wb, dt, k, out, t, stage):
        """wa a + wb (b + dt k) into out on the levels that step with the particles, then the
        stage's algebraic constraints and ghosts (the outer shell of level `first` from the
        level below it, within that level's own step)."""
        f = self.first
        ssp_update(a[f:].reshape(-1), b[f:].reshape(-1), k[f:].reshape(-1), wa, wb, dt,
                   out[f:].reshape(-1))
        self.bssn.finish_substep(out, f, self._shell(t, dt, stage))
        return out

    # --- subcycling -----------------------------------------------------------------------
    # The levels below `first` step Berger-Oliger fashion (stages.spacetime.subcycling), each
    # at its own courant dx_l, with the sources of the particles at the start of its step held
    # over the step; levels first .. finest step with the particles, at their dt, the outer
    # shell of level `first` interpolated in space and time from the level below it. Frozen
    # sources change a level's step only where the matter is, and within one step of SSP-RK3
    # that change spreads 2 r points (r the stencil's reach, fd.reach), then 2 more into the
    # prolongation of the finer level's shell; a level subcycles only while the particles'
    # supports, widened by what light crosses in its step, stay BAND points of it inside the
    # next finer level, where restriction overwrites whatever it computed. So the subcycled
    # levels are those of the vacuum outside the matter's domain of dependence, exactly
    # (to the scheme's order), and the particles sit in the levels that step with them.
    def _band(self):
        return (TABLEAUX["ssprk3"].stages - 1) * reach(self.bssn.params.fd_order) + 2

    def _clear(self, level, extent, dt):
        """Whether the matter (box half-width `extent` of the particles' supports) stays clear
        of level `level`'s part outside the next finer level for a step of dt."""
        lay = self.layout
        return extent + dt <= lay.half_width(level + 1) - self._band() * lay.dx(level)

    def _partition(self, s, ev, t):
        """`first`: the coarsest level that must step with the particles. Only levels that
        have reached t may change side: a subcycled level inside its step stays subcycled."""
        extent = float(np.max(np.max(np.abs(s.x), axis=1) + 2.0 * ev.h)) if len(s.x) else 0.0
        courant = self.bssn.params.courant
        level = 0
        while level < self.layout.levels - 1:
            if level < self.first and not self.clock.synced(level, t):
                level += 1
                continue
            if not self._clear(level, extent, courant * self.layout.dx(level)):
                break
            level += 1
        self.first = level

    def _subcycle(self, s, ev, src, t_stop):
        """At stage 0 of a step from s.t: repartition, then every due subcycled level takes
        its step with its sources of now, and the shell of level `first` is that of now."""
        t = s.t
        self._partition(s, ev, t)
        f = self.first
        if f == 0:
            return
        if self._frozen is None:
            self._frozen = np.zeros((self.layout.levels - 1, *src.shape[1:]))
        for level in range(f):
            if self.clock.synced(level, t):
                np.copyto(self._frozen[level], src[level])
        dt0 = self.bssn.params.courant * self.layout.dx(0)
        if t_stop is not None:
            dt0 = min(dt0, t_stop - t)
        self.clock.step_due(self.u, t, f, self._frozen, dt0)
        self.bssn.fill_level_ghosts(self.u[f], f, self._shell(t, 0.0, 0))

    def _shell(self, t, dt, stage):
        """The outer shell's source for level `first` at a stage of a step from t by dt."""
        if self.first == 0:
            return None
        return self.clock.shell(self.first, t, dt, stage)

    def _step_limit(self, t):
        """The end of the step of the level below `first`, where the particles' steps land."""
        if self.first == 0:
            return np.inf
        return self.clock.clock[self.first - 1]

    def synchronised(self, u, t):
        """The mesh u at the particles' time t: u itself, or, while subcycled levels are
        inside a step, a new array with their continuous extensions at t restricted from the
        finer levels (BergerOliger.at)."""
        if self.first == 0:
            return u
        if self._composite is None or self._composite.shape != u.shape:
            self._composite = np.empty_like(u)
        return self.clock.at(u, t, self.first, self._composite)

    def step(self, t_stop):
        self._regrid_if_due()
        u = self.u
        try:
            return self._step(t_stop, u)
        except SimulationError:
            # the checkpoint takes the step's initial metric, every level at its time
            self.spacetime.update(self.synchronised(u, self.state.t))
            raise

    def _constraint_weights(self):
        """The norms' weights: without the points inside bssn.constraint_mask_radius and,
        once a horizon is found, inside its smallest coordinate radius (no constraint is
        meant to converge inside a hole)."""
        h = self._last_horizon() if self.swallowed is not None else None
        radius = max(self.mask_radius, h["radius_min"] if h is not None else 0.0)
        if radius != self._mask_used:
            self.weights = bd.composite_weights(self.layout, radius)
            self._mask_used = radius
        return self.weights

    # --- the tail of a collapse (module doc) ----------------------------------------------
    @property
    def in_tail(self):
        return isinstance(self.system, GeodesicParticles)

    def _begin_tail(self):
        self.system = GeodesicParticles(self.eos, self.params, self.spacetime,
                                        self.system.exterior_mass)

    def _remove_swallowed(self, s, ev0):
        """(state, its stage-0 evaluation) after the removals due at the start of a step;
        the tail begins when fewer than one neighbourhood would be left (module doc)."""
        horizon = self._last_horizon()
        lapse = ev0.metric.g[:, 0]
        # a test particle leaves as it crosses the horizon; the fluid deeper inside
        doomed = self.swallowed.doomed(s, lapse, horizon, 1.0 if self.in_tail else None)
        left = int(np.count_nonzero(~doomed))
        if not self.in_tail and np.any(doomed) and left < self.params.n_nb + 2:
            if horizon is None:
                self.ended = (f"at t = {s.t:.6g} {len(doomed) - left} of {len(doomed)} particles "
                              f"have a lapse below collapse.removal_lapse, and the {left} left "
                              f"are fewer than one SPH neighbourhood ({self.params.n_nb + 1}); "
                              f"without a horizon found (a [horizons] table) they cannot go on "
                              f"as test particles")
                return s, ev0
            doomed |= self.swallowed.doomed(s, lapse, horizon, 1.0)
            keep = ~doomed
            enthalpy = 1.0 + ev0.u[keep] + ev0.p[keep] / ev0.n[keep]
            s = hand_over(self.swallowed.remove(s, doomed), enthalpy, ev0.metric.g[keep])
            self._begin_tail()
        elif np.any(doomed):
            s = self.swallowed.remove(s, doomed)
        else:
            return s, ev0
        self.state = s
        return s, self.system.primitives(s)

    def _last_horizon(self):
        """The record row of the last horizon found, or None."""
        rows = self.horizons.rows if self.horizons is not None else []
        return next((r for r in reversed(rows) if r["found"]), None)

    # --- levels added during a collapse ---------------------------------------------------
    def _regrid_if_due(self):
        """Before a horizon is found: a finer level when the mesh's minimum lapse falls below
        the next threshold of collapse.add_level_below, up to grid.max_levels
        (refinement.add_finest_level). After: the finest added level is switched off while the
        last horizon's largest radius exceeds collapse.drop_level_above times its half-width
        (refinement.drop_finest_level; the puncture and the collapse both showed the horizon's
        area drifting when a level edge lies that close). Then everything that depends on the
        layout is made anew (the time step follows from the finest dx). Decided from the state
        and the horizon record alone, so a restart repeats it exactly."""
        if self.refinement is None:
            return
        thresholds, base, most, drop_above = self.refinement
        added = self.layout.levels - base
        horizon = self._last_horizon()
        if horizon is None:
            if (self.layout.levels >= most or added >= len(thresholds)
                    or bd.min_lapse(self.u, self.layout) >= thresholds[added]):
                return
            layout, u = add_finest_level(self.layout, self.u)
        else:
            finest = self.layout.half_width(self.layout.levels - 1)
            if added == 0 or not drop_above or horizon["radius_max"] <= drop_above * finest:
                return
            layout, u = drop_finest_level(self.layout, self.u)
        self.layout = layout
        self.bssn = BSSNEvolution(layout, self.bssn.params)
        self.bssn.finish_substep(u)
        self.weights = bd.composite_weights(layout, self._mask_used)
        self.spacetime = EvolvingSpacetime(layout, u)
        self.system.spacetime = self.spacetime
        if self.horizons is not None:
            self.horizons.layout = layout

    def _step(self, t_stop, u):
        s = self.state
        ev0 = self.system.primitives(s)
        if self.swallowed is not None:  # the particles deep inside a hole leave first
            s, ev0 = self._remove_swallowed(s, ev0)
            if self.ended:
                return ev0
        self._checked_primitives(ev0, 0)
        K, s_now = self.system.steer(s, ev0, s.dt_prev)
        ev0, k0, self._sources0 = self._complete(ev0, s, K, 0, t_stop)
        counts0 = self._counts  # LRE-MOOD's orders and fallbacks at the step's first stage
        f = self.first
        dt = min(np.inf if self.in_tail else self.hydro_dt(s, ev0), t_stop - s.t,
                 self.bssn.params.courant * self.layout.dx(self.layout.levels - 1))
        end = self._step_limit(s.t)
        lands = end - s.t <= dt * (1.0 + 1e-9)  # on the end of the subcycled levels' step
        if lands:
            dt = end - s.t
        y1 = self._combine(s, s, 0.0, 1.0, dt, ev0)
        u1 = self._grid_combine(u, u, 0.0, 1.0, dt, k0, self._buffer(1), s.t, 1)
        ev1, k1 = self._stage(y1, u1, K, 1)
        y2 = self._combine(s, y1, 0.75, 0.25, dt, ev1)
        u2 = self._grid_combine(u, u1, 0.75, 0.25, dt, k1, self._buffer(2), s.t, 2)
        ev2, k2 = self._stage(y2, u2, K, 2)
        new = self._combine(s, y2, 1.0 / 3.0, 2.0 / 3.0, dt, ev2)
        if self._spare is None or self._spare.shape != u.shape:
            self._spare = np.empty_like(u)
        u_new = self._spare
        u_new[:f] = u[:f]
        ssp_update(u[f:].reshape(-1), u2[f:].reshape(-1), k2[f:].reshape(-1), 1.0 / 3.0,
                   2.0 / 3.0, dt, u_new[f:].reshape(-1))
        for level in range(self.layout.levels - 1, f, -1):
            restrict(u_new, self.layout, level, parity=PARITY)
        self.bssn.finish_substep(u_new, f, self._shell(s.t, dt, 3))
        t_new = end if lands else s.t + dt
        if f:
            self.clock.close(u_new, t_new, f)
        if not np.all(np.isfinite(u_new)):
            raise SimulationError(f"the metric became non-finite at t = {s.t + dt:.6g} "
                                  f"(step {s.step + 1})")
        new.t, new.step, new.s_prev, new.dt_prev, new.K = t_new, s.step + 1, s_now, dt, K
        self._floored += ev0.floored + ev1.floored + ev2.floored
        if self.schedule.due(s.t, self.rows):
            row = self._diagnostics(s, ev0, dt, self._floored, ev1)
            mesh = self.synchronised(u, s.t)
            if "constraints" in self.diagnostics:  # a Ricci pass over every level: on request
                row |= bd.constraint_norms(mesh, self.layout, self.bssn.params,
                                           self._constraint_weights(), self._sources0)
            row["min_lapse_mesh"] = bd.min_lapse(mesh, self.layout)
            row |= {f"lre_{k}": v for k, v in counts0.items()}
            if self.clock is not None:
                row["levels_subcycled"] = f
            if self.swallowed is not None:
                row |= self.swallowed.row()
                row["geodesic_particles"] = len(s.nu) if self.in_tail else 0
            if self.refinement is not None:
                row["mesh_levels"] = self.layout.levels
            if self.adm is not None:
                row |= self.adm.row(mesh, self.layout)
            if self.psi4 is not None:  # vacuum psi4: the spheres must lie outside the star
                self.psi4.record(s.t, mesh)
            if self.horizons is not None and self.horizons.due(s.t, row["min_lapse_mesh"],
                                                               initial=s.step == 0):
                self.horizons.record(s.t, mesh)
            self.rows.append(row)
            self._floored = 0
            self.schedule.made(s.t)
        self.state = new
        self.spacetime.update(u_new)
        self._spare = u
        return ev0

    # --- output -------------------------------------------------------------------------
    def timeseries_groups(self):
        return {**(self.psi4.groups() if self.psi4 else {}),
                **(self.horizons.groups() if self.horizons else {}),
                **(self.swallowed.groups() if self.swallowed else {})} or None

    def write_checkpoint_mesh(self, s):
        if self._rest is not None and not (self.out / REST_FILE).exists():
            write_grid(self.out / REST_FILE, self.layout, REST_FIELDS, self._rest,
                       {"kind": "gauge_rest"})
        write_grid(self.out / "metric.nc", self.layout, bv.BSSN_FIELDS, self.u,
                   {"kind": "checkpoint", "time": s.t, "step": s.step,
                    "scene": dump_scene(self.scene)})

    @classmethod
    def from_checkpoint(cls, scene, path, outdir, progress=None):
        run = super().from_checkpoint(scene, path, outdir, progress)
        grid = scene["grid"]
        if run.layout.levels > (grid["max_levels"] or grid["levels"]):
            raise UserInputError(f"the checkpoint's mesh has {run.layout.levels} levels, more "
                                 f"than grid.max_levels = {grid['max_levels']} allows; restart "
                                 f"with grid.max_levels = {run.layout.levels} or more")
        if run.swallowed is not None:  # rows of a run that began before the tail existed
            for row in run.rows:
                row.setdefault("geodesic_particles", 0)
        return run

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


# the Gamma driver's rest point of bssn.shift_rest = "initial" (CoupledRun._set_shift_rest)
REST_FILE = "gauge_rest.nc"
REST_FIELDS = ("beta_x", "beta_y", "beta_z", "Gt_x", "Gt_y", "Gt_z")


def matter_radius(star):
    """(radius, what it is) beyond which a run's initial data are vacuum."""
    if "binary" in star:
        return float(star["binary"]["matter_radius"]), "the particles' supports reach r ="
    return float(star["tov"]["R_iso"]), "the star's isotropic radius R ="


def _refinement(scene):
    """(thresholds, base levels, most levels, drop fraction) of a scene that adds levels, or
    None. (A restart with another grid.max_levels is refused before this, as a different
    scene.)"""
    grid = scene["grid"]
    thresholds = scene.get("collapse", {}).get("add_level_below", [])
    most = grid["max_levels"] or grid["levels"]
    if most < grid["levels"]:
        raise UserInputError(f"grid.max_levels ({most}) must be 0 or at least grid.levels "
                             f"({grid['levels']})")
    if not thresholds or most == grid["levels"]:
        return None
    if scene["bssn"]["subcycling"]:
        raise UserInputError("collapse.add_level_below does not yet work with bssn.subcycling: "
                             "set one of them off")
    if scene["bssn"]["shift_rest"] != "zero":
        raise UserInputError("collapse.add_level_below does not yet work with bssn.shift_rest = "
                             "'initial' (an added level has no rest point): set one of them off")
    return thresholds, grid["levels"], most, scene["collapse"]["drop_level_above"]
