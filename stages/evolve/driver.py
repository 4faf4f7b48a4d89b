"""The evolution loop of particle scenes: SSP-RK3 steps, outputs, checkpoints, restarts.

SSP-RK3 (Shu & Osher 1988; METHOD.md 4): y1 = y + dt L(y); y2 = 3/4 y + 1/4 (y1 + dt L(y1));
y^{n+1} = 1/3 y + 2/3 (y2 + dt L(y2)), with dt = courant min_a min(h_a / v_sig,a, sqrt(h_a/|dS_a/dt|),
e_a/|dS_a/dt|, e_a/|de_a/dt|) from the stage-0 evaluation, clipped so that steps land on output times. Positions stay unwrapped within a
step (each evaluation folds a copy into the periodic box), so the stage combinations never mix
images. The dissipation parameters are steered once per step from the stage-0 primitives.

Run directory: scene.toml (the resolved scene), snap_NNNNNN.h5, diagnostics.nc, checkpoint.h5;
a mesh scene adds star.h5 (the background star, no particles; binary.h5 for a binary) and
spacetime.nc (the metric on the mesh), from which a restart rebuilds the spacetime.
A step whose con2prim fails, or that produces a non-finite or non-positive density or pressure,
stops the run: the checkpoint then holds the last good state and the error says what happened.
"""

import math
import time
import tomllib
from pathlib import Path

import numpy as np

from stages.errors import UserInputError
from stages.evolve.binary_start import is_binary_file, orbit_row
from stages.evolve.con2prim import prim_to_cons
from stages.evolve.gr_system import GRHydro
from stages.evolve.run_common import (
    check_same_physics,
    next_multiple,
    stop_if_signalled,
    stop_on_signal,
)
from stages.evolve.sr_system import HydroParams, SimulationError, SRHydro, State
from stages.evolve.star_start import star_state
from stages.initial_data.tov import TOVStar
from stages.io.binary_file import read_binary, write_binary
from stages.io.grid_file import read_grid, write_grid
from stages.io.particle_file import read_particles, write_particles
from stages.io.scene import dump_scene
from stages.io.star_file import read_star, write_star
from stages.io.timeseries import read_timeseries, write_timeseries
from stages.particles.indicators import quality_indicators, surface_flags
from stages.particles.periodic import wrap
from stages.particles.tree import in_spatial_order
from stages.physics.eos import eos_from_attrs, make_eos
from stages.physics.kernels import w_array
from stages.physics.quadrupole import (
    COMPONENTS,
    quadrupole,
    quadrupole_acceleration,
    quadrupole_rate,
)
from stages.spacetime.frozen import FrozenSpacetime
from stages.spacetime.mesh import ADM_FIELDS, MeshLayout
from stages.spacetime.tov_metric import star_identity, tov_adm_fields

AXES = {"x": 0, "y": 1, "z": 2}


def hydro_params(scene):
    h = scene["hydro"]
    return HydroParams(kernel=h["kernel"], neighbours=h["neighbours"], gradients=h["gradients"],
                       reconstruction=h["reconstruction"], conduction=h["conduction"], K_max=h["dissipation_max"],
                       K_min=h["dissipation_min"], eps0=h["trigger_eps0"], eps1=h["trigger_eps1"],
                       decay_time=h["decay_time"], courant=h["courant"],
                       tol=h["con2prim_tolerance"], max_it=h["con2prim_max_iterations"])


def scene_eos(scene):
    e = scene["eos"]
    return make_eos(e["kind"], K=e["K"], gamma=e["gamma"], gamma_th=e["gamma_th"])


class Run:
    """One evolution: the system, its state, and the run directory it writes."""

    def __init__(self, scene, state, box, outdir, rows=None, progress=None, problem=None,
                 spacetime=None, star=None):
        self.scene = scene
        self.eos = scene_eos(scene)
        self.params = hydro_params(scene)
        lo, hi, _ = box
        self.spacetime = spacetime
        self.star = star  # the background star record of a mesh scene
        if spacetime is None:
            axes = tuple(AXES[a] for a in scene["domain"]["periodic"])
            self.system = SRHydro(self.eos, self.params, lo, hi, axes)
        else:
            axes = ()
            # beyond the mesh, the monopole of the star's ADM mass (stages.spacetime.monopole)
            self.system = GRHydro(self.eos, self.params, spacetime,
                                  exterior_mass=background_mass(star))
        self.box = (lo, hi, axes)
        self.diagnostics = set(scene["output"]["diagnostics"])
        self.state = state
        self.out = Path(outdir)
        self.rows = rows or []
        self.progress = progress
        self.wall = 0.0
        self.problem = problem or {}  # attrs that describe the problem (e.g. Riemann states)
        self.ended = None  # why the run ended before t_end, when the physics ends it

    # --- construction -------------------------------------------------------------------
    @classmethod
    def from_initial(cls, scene, path, outdir, progress=None, grid=None):
        if scene["scene"]["spacetime"] != "minkowski":
            return cls._from_star(scene, path, outdir, progress, grid)
        arrays, eos_attrs, box, attrs = read_particles(path, kinds=("initial", "snapshot"))
        _check_eos(scene, eos_attrs, path)
        eos = scene_eos(scene)
        N, S, e = prim_to_cons(arrays["density"], arrays["specific_internal_energy"],
                               arrays["velocity"], eos.table)
        n = len(N)
        h = arrays.get("smoothing_length")
        if h is None:  # a spacing estimate sets the first image margin; h is recomputed exactly
            vol = np.prod(box[1] - box[0]) / n
            h = np.full(n, 0.5 * (hydro_params(scene).n_nb * vol * 3 / (4 * math.pi)) ** (1 / 3))
        params = hydro_params(scene)
        state = State(x=arrays["position"].copy(), S=S, e=e, K=np.full(n, params.K_min),
                      nu=arrays["baryon_number"].copy(), ids=arrays["id"].copy(),
                      p=arrays["pressure"].copy(), h=np.asarray(h, dtype=np.float64))
        return cls(scene, state, box, outdir, progress=progress, problem=_problem(attrs))

    @classmethod
    def _from_star(cls, scene, path, outdir, progress, grid):
        """A star in a frozen metric: the metric from the star's TOV solution on the scene's mesh,
        or from a grid file that must belong to the same star and hold the scene's levels."""
        if is_binary_file(path):
            raise UserInputError(f"{path} is a binary's particle file, which only a bssn scene "
                                 f"evolves (scene.spacetime = 'bssn'), with its own metric")
        record = read_star(path)
        if not record["particles"]:
            raise UserInputError(f"{path} holds no particles; make them with sphincs-id tov "
                                 f"--particles N")
        check_cold_eos(scene, record["eos"], path)
        star = TOVStar.from_record(record)
        layout = MeshLayout.from_scene(scene["grid"])
        spacetime = cls._spacetime_for(scene, star, layout, record, grid)
        lo = np.full(3, -layout.outer)
        run = cls(scene, None, (lo, -lo, ()), outdir, progress=progress, spacetime=spacetime,
                  star={"eos": record["eos"], "tov": record["tov"], "profile": record["profile"]})
        x = record["particles"]["position"]
        level = spacetime.at_particles(np.ascontiguousarray(x, dtype=np.float64))[3]
        if np.any(level < 0):
            far = np.linalg.norm(x[level < 0], axis=1).max()
            raise UserInputError(f"{int(np.count_nonzero(level < 0))} particles of {path} lie "
                                 f"outside the mesh (the farthest at r = {far:.4g}); enlarge "
                                 f"grid.outer_boundary (now {layout.outer:.4g})")
        particles = in_spatial_order(record["particles"])
        run.state = star_state(scene, star, particles, run.system, run.params)
        return run

    @classmethod
    def _spacetime_for(cls, scene, star, layout, record, grid):
        """The frozen metric of the star, from its TOV solution or a grid file."""
        data = tov_adm_fields(star, layout) if grid is None else _grid_for(grid, layout, record)
        return FrozenSpacetime(layout, data)

    @classmethod
    def _spacetime_at_checkpoint(cls, outdir, t):
        """The frozen metric a mesh run wrote at its start."""
        layout, _, data, _ = read_grid(outdir / "spacetime.nc")
        return FrozenSpacetime(layout, data)

    @classmethod
    def from_checkpoint(cls, scene, path, outdir, progress=None):
        arrays, eos_attrs, box, attrs = read_particles(path, kinds=("checkpoint",))
        _check_eos(scene, eos_attrs, path)
        check_same_physics(scene, tomllib.loads(attrs["scene"]), path,
                           ("scene", "eos", "hydro", "domain", "grid"))
        spacetime = star = None
        if scene["scene"]["spacetime"] != "minkowski":
            star = read_background(Path(outdir))
            spacetime = cls._spacetime_at_checkpoint(Path(outdir), float(attrs["time"]))
        state = State(x=arrays["position"], S=arrays["S"], e=arrays["e_hat"],
                      K=arrays["dissipation"], nu=arrays["baryon_number"], ids=arrays["id"],
                      t=float(attrs["time"]), step=int(attrs["step"]), p=arrays["pressure"],
                      s_prev=arrays["s_prev"] if "s_prev" in arrays else None,
                      dt_prev=float(attrs["dt_prev"]), h=arrays["smoothing_length"])
        run = cls(scene, state, box, outdir, progress=progress, problem=_problem(attrs),
                  spacetime=spacetime, star=star)
        diag = Path(outdir) / "diagnostics.nc"
        if diag.exists():
            ds = read_timeseries(diag)
            keep = ds["time"].values <= state.t
            run.rows = [{k: float(ds[k].values[i]) if k != "time" else float(ds["time"].values[i])
                         for k in ["time", *ds.data_vars]} for i in np.nonzero(keep)[0]]
        return run

    # --- stepping -----------------------------------------------------------------------
    def _combine(self, a, b, wa, wb, dt, ev):
        """wa * a + wb * (b + dt L(b)) for the evolved arrays."""
        return State(x=wa * a.x + wb * (b.x + dt * ev.dx), S=wa * a.S + wb * (b.S + dt * ev.dS),
                     e=wa * a.e + wb * (b.e + dt * ev.de), K=a.K, nu=a.nu, ids=a.ids, t=a.t,
                     step=a.step, p=ev.p, s_prev=a.s_prev, dt_prev=a.dt_prev, h=ev.h)

    def _checked(self, ev, stage):
        if ev.failed:
            raise SimulationError(f"con2prim failed for {ev.failed} particles at t = {self.state.t:.6g} "
                                  f"(step {self.state.step}, stage {stage})")
        if not (np.all(np.isfinite(ev.dS)) and np.all(np.isfinite(ev.de))):
            raise SimulationError(f"non-finite right-hand side at t = {self.state.t:.6g} (step {self.state.step})")
        return ev

    def step(self, t_stop):
        """One SSP-RK3 step, ending no later than t_stop. Returns the stage-0 evaluation."""
        s = self.state
        ev0 = self.system.primitives(s)
        if ev0.failed:
            self._checked(ev0, 0)
        # the state itself stays untouched, so a failed step leaves a checkpointable state
        K, s_now = self.system.steer(s, ev0, s.dt_prev)
        ev0 = self._checked(self.system.derivatives(ev0, K), 0)
        # signal-speed and force criteria (METHOD.md 4), and a relativistic one: no stage may
        # change a particle's momentum or energy by more than a fraction of its energy, which
        # is what keeps states physical where the pressure jumps by many decades
        dt = min(self.hydro_dt(s, ev0), t_stop - s.t)
        y1 = self._combine(s, s, 0.0, 1.0, dt, ev0)
        ev1 = self._checked(self.system.evaluate(y1, K), 1)
        y2 = self._combine(s, y1, 0.75, 0.25, dt, ev1)
        ev2 = self._checked(self.system.evaluate(y2, K), 2)
        new = self._combine(s, y2, 1.0 / 3.0, 2.0 / 3.0, dt, ev2)
        new.t, new.step, new.s_prev, new.dt_prev, new.K = s.t + dt, s.step + 1, s_now, dt, K
        wrap(new.x, self.box[0], self.box[1], self.box[2])
        # the row describes the step's initial state, where ev0 was evaluated
        self.rows.append(self._diagnostics(s, ev0, dt, ev0.floored + ev1.floored + ev2.floored,
                                           ev1))
        self.state = new
        return ev0

    def hydro_dt(self, s, ev0):
        accel = np.linalg.norm(ev0.dS, axis=1)
        tiny = 1e-300
        return self.params.courant * float(min(
            np.min(ev0.h / np.maximum(ev0.vsig, 1e-30)),
            np.min(np.sqrt(ev0.h / np.maximum(accel, tiny))),
            np.min(np.abs(s.e) / np.maximum(accel, tiny)),
            np.min(np.abs(s.e) / np.maximum(np.abs(ev0.de), tiny))))

    def _diagnostics(self, s, ev, dt, floored, ev1):
        """One row for the step from state s (stage-0 evaluation ev, stage-1 evaluation ev1 at
        the Euler predictor s + dt L(s))."""
        row = {"time": s.t, "step": s.step, "dt": dt, "total_energy": float(np.sum(s.nu * s.e)),
               "baryon_number": float(np.sum(s.nu)), "con2prim_floored": floored,
               "con2prim_failed": 0, "dissipation_mean": _over(np.mean, s.K),
               "dissipation_max": _over(np.max, s.K), "min_density": _over(np.min, ev.n),
               "max_density": _over(np.max, ev.n), "min_pressure": _over(np.min, ev.p),
               "max_lorentz_factor": _over(np.max, ev.gamma)}
        if "momentum" in self.diagnostics:
            mom = (s.nu[:, None] * s.S).sum(axis=0)
            row |= {"momentum_x": mom[0], "momentum_y": mom[1], "momentum_z": mom[2]}
        fluid = len(s.nu) > self.params.n_nb and np.all(ev.N > 0.0)  # not a collapse's tail
        if "central_density" in self.diagnostics:
            row["central_density"] = (central_density(s.x, s.nu, ev.N, ev.n, self.params.n_nb,
                                                      self.params.kernel)
                                      if fluid else float("nan"))
        if "surface" in self.diagnostics:
            r = np.linalg.norm(s.x, axis=1)
            row |= {"max_radius": _over(np.max, r),
                    "radius_999": float(np.quantile(r, 0.999)) if len(r) else float("nan")}
        if "quadrupole" in self.diagnostics:
            row |= quadrupole_row(s.nu, s.x, ev.v, (ev1.v - ev.v) / dt)
        if "orbit" in self.diagnostics and self.star is not None and "binary" in self.star:
            row |= orbit_row(s.ids, s.nu, s.x, self.star["binary"]["star1_particles"])
        if ev.metric is not None:
            row["min_lapse"] = _over(np.min, ev.metric.g[:, 0])
            row["particles_off_mesh"] = int(np.count_nonzero(ev.metric.level < 0))
        return row

    # --- output -------------------------------------------------------------------------
    def snapshot_arrays(self, ev):
        s = self.state
        arrays = {"position": s.x, "velocity": ev.v, "baryon_number": s.nu, "density": ev.n,
                "specific_internal_energy": ev.u, "pressure": ev.p, "smoothing_length": ev.h,
                "lorentz_factor": ev.gamma, "id": s.ids, "N_star": ev.N, "S": s.S, "e_hat": s.e,
                "dissipation": s.K}
        if ev.metric is not None:  # Eulerian W above; the lapse gives Theta = W / alpha
            arrays |= {"lapse": ev.metric.g[:, 0].copy(), "mesh_level": ev.metric.level}
        return arrays

    def write_snapshot(self):
        ev = self.system.primitives(self.state)
        arrays = self.snapshot_arrays(ev)
        if self.spacetime is not None and ev.ctx is not None:  # METHOD.md 8's surface detector
            ext, src, h, off, idx, nu = ev.ctx
            div_r = quality_indicators(ext, nu / ev.N[src], h, off, idx, self.system.kid)[3]
            arrays |= {"div_r": div_r, "surface": surface_flags(div_r)}
        path = self.out / f"snap_{self.state.step:06d}.h5"
        write_particles(path, "snapshot", arrays, self.eos.to_attrs(), self.box,
                        self.state.t, self.state.step, {"scene": dump_scene(self.scene), **self.problem})
        return path

    def write_checkpoint(self, state=None):
        s = state or self.state
        arrays = {"position": s.x, "velocity": np.zeros_like(s.x), "baryon_number": s.nu,
                  "density": np.zeros(len(s.nu)), "specific_internal_energy": np.zeros(len(s.nu)),
                  "pressure": s.p, "smoothing_length": s.h, "id": s.ids, "S": s.S, "e_hat": s.e,
                  "dissipation": s.K}
        if s.s_prev is not None:
            arrays["s_prev"] = s.s_prev
        write_particles(self.out / "checkpoint.h5", "checkpoint", arrays, self.eos.to_attrs(),
                        self.box, s.t, s.step,
                        {"dt_prev": s.dt_prev, "scene": dump_scene(self.scene), **self.problem})
        self.write_checkpoint_mesh(s)  # before the rows: the pair restarts whatever they do
        if self.rows:
            write_timeseries(self.out / "diagnostics.nc", self.rows,
                             {"scene": self.scene["scene"]["name"]}, self.timeseries_groups())

    def write_checkpoint_mesh(self, state):
        """The evolved mesh that belongs to the particle checkpoint of `state` (none here)."""

    def timeseries_groups(self):
        """netCDF groups that go into diagnostics.nc beside the rows (none for particles alone)."""
        return None

    def run(self, t_end=None):
        """Evolve to t_end, writing snapshots and checkpoints on their schedules."""
        t_end = self.scene["scene"]["t_end"] if t_end is None else t_end
        out = self.scene["output"]
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "scene.toml").write_text(dump_scene(self.scene))
        if self.state.step == 0:
            if self.spacetime is not None:  # what a restart and the analysis need
                identity = write_background(self.out, self.star)
                sp = self.spacetime
                write_grid(self.out / "spacetime.nc", sp.layout, ADM_FIELDS, sp.data, identity)
            self.write_snapshot()
        next_snap = next_multiple(self.state.t, out["snapshot_every"])
        next_ckpt = next_multiple(self.state.t, out["checkpoint_every"])
        t0 = time.perf_counter()
        eps = 1e-12 * max(1.0, t_end)
        with stop_on_signal() as caught:
            try:
                while self.state.t < t_end - eps:
                    good = self.state
                    try:
                        self.step(min(t_end, next_snap, next_ckpt))
                    except SimulationError:
                        self.write_checkpoint(good)
                        raise
                    if self.ended:  # nothing left to evolve: the state as it stands is the last
                        self.write_snapshot()
                        self.write_checkpoint()
                        break
                    if self.progress:
                        self.progress(self.state.t, t_end, self.state.step,
                                      time.perf_counter() - t0)
                    if self.state.t >= next_snap - eps:
                        self.write_snapshot()
                        next_snap += out["snapshot_every"]
                    if self.state.t >= next_ckpt - eps or self.state.t >= t_end - eps:
                        self.write_checkpoint()
                        next_ckpt += out["checkpoint_every"]
                        if caught and self.state.t < t_end - eps:  # the checkpoint holds the state
                            stop_if_signalled(caught, lambda: None, self.state.t, self.out)
                    elif caught:
                        stop_if_signalled(caught, self.write_checkpoint, self.state.t, self.out)
            finally:
                self.wall += time.perf_counter() - t0
        return self.state


def background_mass(star):
    """The mass whose monopole moves the particles beyond the mesh: the star's ADM mass, or
    LORENE's for a binary (stages.evolve.binary_start)."""
    return float(star["binary"]["M_adm"] if "binary" in star else star["tov"]["M"])


def write_background(out, star):
    """star.h5 (a star) or binary.h5 (a binary) in the run directory; returns the attributes
    that tie the run's spacetime.nc to it."""
    if "binary" in star:
        write_binary(out / "binary.h5", star)
        return {f"binary_{k}": v for k, v in star["binary"].items()}
    write_star(out / "star.h5", star)
    return star_identity(star)


def read_background(out):
    """The record write_background wrote."""
    path = out / "binary.h5"
    return read_binary(path) if path.exists() else read_star(out / "star.h5")


def _over(f, a):
    """f (np.min, np.max, np.mean) over the particles' values a; NaN, netCDF's missing value,
    where no particle is left (a collapse's tail, once the hole has taken them all)."""
    return float(f(a)) if len(a) else float("nan")


def central_density(x, nu, N, n, n_nb, kernel):
    """Rest-frame density at the origin: the Shepard-normalised kernel interpolate of n over the
    n_nb particles nearest the centre, with the kernel support set by the farthest of them."""
    r = np.linalg.norm(x, axis=1)
    near = np.argpartition(r, min(n_nb, len(r) - 1))[:n_nb]
    h = 0.5 * r[near].max() * (1.0 + 1e-12)
    wv = w_array(r[near], h, kernel) * nu[near] / N[near]
    return float(np.sum(wv * n[near]) / np.sum(wv))


def quadrupole_row(nu, x, v, a):
    """quadrupole_I_<ij>, quadrupole_Idot_<ij>, quadrupole_Iddot_<ij> (stages.physics.quadrupole:
    the Newtonian quadrupole formula with coordinate quantities and baryon masses nu) of one
    step's initial state. The acceleration is the forward difference a = (v(s + dt L(s)) - v(s))
    / dt of the coordinate velocities at the step's first two RK stages, accurate to O(dt): the
    right-hand side gives dS/dt, not dv/dt, and v(S, e_hat, metric) comes out of con2prim. It
    needs no velocities of earlier steps, so a restarted run records what an uninterrupted one
    does, from its first step on (a centred difference of consecutive steps would be O(dt^2)
    but lack the first step and differ across restarts; O(dt) is far below the error of the
    formula itself for compact sources)."""
    row = {}
    for name, values in (("I", quadrupole(nu, x)), ("Idot", quadrupole_rate(nu, x, v)),
                         ("Iddot", quadrupole_acceleration(nu, x, v, a))):
        row |= {f"quadrupole_{name}_{c}": float(q) for c, q in zip(COMPONENTS, values, strict=True)}
    return row


def _grid_for(path, layout, star):
    """The ADM data of a grid file, checked against the scene's mesh and the star."""
    glayout, fields, data, attrs = read_grid(path)
    if list(fields[: len(ADM_FIELDS)]) != list(ADM_FIELDS):
        raise UserInputError(f"{path} does not hold the ADM fields {', '.join(ADM_FIELDS)}")
    if layout.levels > glayout.levels:
        raise UserInputError(f"the scene asks for {layout.levels} mesh levels but {path} holds "
                             f"only {glayout.levels}")
    same = (glayout.points == layout.points and glayout.symmetry == layout.symmetry
            and math.isclose(glayout.outer, layout.outer, rel_tol=1e-12))
    if not same:
        raise UserInputError(f"{path} has {glayout.points}^3 points per level, outer boundary "
                             f"{glayout.outer:g}, symmetry {glayout.symmetry}; the scene's [grid] "
                             f"asks for {layout.points}, {layout.outer:g}, {layout.symmetry}")
    mine = star_identity(star)
    for key in ("star_M", "star_rho_c", "star_R_iso"):
        theirs = attrs.get(key)
        if theirs is None or not math.isclose(float(theirs), mine[key], rel_tol=1e-9):
            raise UserInputError(f"{path} belongs to a different star ({key} = {theirs}, the "
                                 f"initial data have {mine[key]:.10g})")
    if glayout.ghost != layout.ghost:
        raise UserInputError(f"{path} has {glayout.ghost} ghost points; this version uses "
                             f"{layout.ghost}")
    return np.ascontiguousarray(data[: layout.levels, : len(ADM_FIELDS)])


def _problem(attrs):
    return {k: v for k, v in attrs.items() if k.startswith("problem_")}


def _check_eos(scene, eos_attrs, path):
    eos = scene_eos(scene)
    if eos_attrs.get("kind") != eos.kind or eos_attrs.get("parameters") != eos.to_attrs()["parameters"]:
        raise UserInputError(f"{path} was made with the EOS {eos_attrs.get('kind')} "
                              f"{eos_attrs.get('parameters')}, but the scene asks for {eos.kind} "
                              f"{eos.to_attrs()['parameters']}")


def check_cold_eos(scene, eos_attrs, path):
    """A star may be evolved with a hot extension (ideal_gas, hybrid) of the cold EOS it was
    built with: the cold curves must agree."""
    star_eos = eos_from_attrs(eos_attrs)
    eos = scene_eos(scene)
    # to 1e-12: a LORENE binary's K comes out of a unit conversion, a scene's K is typed
    if not np.allclose(star_eos.table[2:], eos.table[2:], rtol=1e-12, atol=0.0):
        raise UserInputError(f"{path} was built with the EOS {star_eos.kind} "
                             f"{eos_attrs.get('parameters')}, whose cold curve differs from the "
                             f"scene's {eos.kind} {eos.to_attrs()['parameters']}")
