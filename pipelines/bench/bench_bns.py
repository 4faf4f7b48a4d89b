"""Benchmark of a coupled step on the binary's own shape (issue 17): two particle stars of the
K = 123.719, Gamma = 2, M_b = 1.625 polytrope (the LORENE reference binary's stars, 1e4 APM
particles each by default, 100 neighbours) centred at x = +-15.2 M (45 km apart), on 6 nested
levels of 64 points per direction in bitant symmetry with the finest level's half-width 26 M
(outer boundary 832 M), SSP-RK3 with the tov-dynamic scene's hydro and BSSN settings. The
metric is the two TOV stars superposed (alpha - 1 and psi - 1 added; timing only: the merger's
physics starts from LORENE data, not from this). Each row is the mean over `--steps` coupled
steps after one compiling step, split into the SPH passes, con2prim, the metric at the
particles (Hermite), LRE-MOOD, the BSSN right-hand side, ghosts (prolongation, mirror fills,
restriction, algebraic constraints) and the diagnostics ("output": constraint norms, SPH
diagnostics; a row every DIAGNOSTICS_EVERY, so every figure is the mean over the timed steps),
with the projected wall time for 10 ms of star time at the step's dt.

Rows are kept in the JSON by label; the first row is the baseline. `--baseline COMMIT`
re-measures that commit beside the current tree in the same run: its tree is checked out into
a temporary git worktree and this script is run against it (the particle file is made once,
by the current tree, and shared).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "pipelines" / "scenes" / "tov-dynamic.toml"
K_POLY, GAMMA, M_B = 123.71917795810697, 2.0, 1.625
SEPARATION_KM = 45.0
# A row of diagnostics (constraint norms among them) every 1 M, about every 5th step, as the
# merger scene samples them; parts and steps are therefore averaged over the timed steps.
DIAGNOSTICS_EVERY = 1.0
PARTS = ("neighbours", "density", "gradients", "forces", "con2prim", "metric", "lre_mood",
         "bssn_rhs", "ghosts", "output")


def _star(eos):
    """The TOV star of baryon mass M_B."""
    from scipy.optimize import brentq

    from stages.initial_data import tov

    m_max, rc_max, _ = tov.maximum_mass(eos)
    rc = brentq(lambda rc: tov.tov_figures(eos, rc)[1] - M_B, 1e-5, rc_max, xtol=1e-14)
    return tov.solve_tov(eos, rc)


def make_particles(path, n_star, neighbours):
    """One APM star, copied to +d and mirrored (x -> -x) to -d: the particle file of both."""
    from stages.initial_data import apm
    from stages.io.star_file import write_star
    from stages.physics import units
    from stages.physics.eos import make_eos

    star = _star(make_eos("polytrope", K=K_POLY, gamma=GAMMA))
    one, _, _ = apm.build_particles(star, n_star, apm.APMSettings(neighbours=neighbours))
    d = 0.5 * units.km_to_code(SEPARATION_KM)
    two = {}
    for key, a in one.items():
        if key == "position":
            mirrored = a * np.array([-1.0, 1.0, 1.0])
            two[key] = np.concatenate([a + [d, 0.0, 0.0], mirrored - [d, 0.0, 0.0]])
        elif key == "id":
            two[key] = np.concatenate([a, a + len(a)])
        else:
            two[key] = np.concatenate([a, a])
    record = star.record()
    record["particles"] = two
    write_star(path, record)
    return d


def _superposed_run(d):
    """CoupledRun whose initial metric is the star superposed at x = +-d."""
    from stages.evolve.coupled_driver import CoupledRun
    from stages.evolve.vacuum_driver import bssn_params
    from stages.spacetime import bssn_vars as bv
    from stages.spacetime.bssn_evolution import BSSNEvolution
    from stages.spacetime.evolving import EvolvingSpacetime
    from stages.spacetime.mesh import ADM_FIELDS

    class BinaryRun(CoupledRun):
        @classmethod
        def _spacetime_for(cls, scene, star, layout, record, grid):
            params = bssn_params(scene)
            u = layout.empty(bv.NVAR)
            kij = np.zeros((6, *layout.shape))
            for level in range(layout.levels):
                x, y, z = layout.coordinates(level)
                alpha = np.ones(np.broadcast_shapes(x.shape, y.shape, z.shape))
                psi = alpha.copy()
                for c in (d, -d):
                    rbar = np.sqrt((x - c) ** 2 + y * y + z * z).ravel()
                    alpha += star.at_isotropic_radius(rbar, "alpha").reshape(alpha.shape) - 1.0
                    psi += star.at_isotropic_radius(rbar, "psi").reshape(psi.shape) - 1.0
                adm = np.zeros((len(ADM_FIELDS), *layout.shape))
                adm[0] = alpha
                for name in ("gamma_xx", "gamma_yy", "gamma_zz"):
                    adm[ADM_FIELDS.index(name)] = psi**4
                bv.adm_to_bssn(adm, kij, layout.dx(level), params.fd_order, out=u[level])
            BSSNEvolution(layout, params).finish_substep(u)
            return EvolvingSpacetime(layout, u)

    return BinaryRun


class _Clock:
    """Seconds spent in wrapped callables, by category, outermost call only."""

    def __init__(self):
        self.t = {}
        self.depth = 0

    def wrap(self, name, fn):
        def timed(*a, **k):
            if self.depth:
                return fn(*a, **k)
            self.depth += 1
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[name] = self.t.get(name, 0.0) + time.perf_counter() - t0
                self.depth -= 1
        return timed


class _Timed:
    """A coupled run of the bench's binary with its callables wrapped to time the parts."""

    def __init__(self, particle_file, d, points, levels, half_width, neighbours, subcycling):
        from stages.evolve import coupled_driver
        from stages.io.scene import load_scene

        self.outer = half_width * 2.0 ** (levels - 1)
        scene = load_scene(SCENE, [f"eos.K={K_POLY!r}", f"hydro.neighbours={neighbours}",
                                   f"grid.levels={levels}", f"grid.points_per_level={points}",
                                   f"grid.outer_boundary={self.outer!r}", "grid.symmetry='bitant'",
                                   "output.diagnostics=['energy', 'baryon_number', 'con2prim', 'constraints']",
                                   f"output.diagnostics_every={DIAGNOSTICS_EVERY!r}",
                                   # eta falling as 1/r outside the finest level: what lets
                                   # level 0 subcycle (README, Schnetter 2010)
                                   *(["bssn.subcycling=true", f"bssn.eta_radius={half_width!r}"]
                                     if subcycling else [])])
        with tempfile.TemporaryDirectory() as tmp:
            run = _superposed_run(d).from_initial(scene, particle_file, Path(tmp) / "run")
        self.run = run
        clock = self.clock = _Clock()
        bssn = run.bssn
        bssn.finish_substep = clock.wrap("ghosts", bssn.finish_substep)
        bssn.fill_ghosts = clock.wrap("ghosts", bssn.fill_ghosts)
        coupled_driver.restrict = clock.wrap("ghosts", coupled_driver.restrict)
        run._diagnostics = clock.wrap("output", run._diagnostics)
        norms = coupled_driver.bd.constraint_norms
        coupled_driver.bd.constraint_norms = clock.wrap("output", norms)
        if hasattr(bssn, "level_rate"):  # trees with subcycling: per-level rates and ghosts
            from stages.spacetime import subcycling as sc

            bssn._interior_rate = clock.wrap("bssn_rhs", bssn._interior_rate)
            bssn.fill_level_ghosts = clock.wrap("ghosts", bssn.fill_level_ghosts)
            sc.restrict = clock.wrap("ghosts", sc.restrict)
            if hasattr(sc, "_combine_box"):  # the time interpolation of the shells
                sc._combine_box = clock.wrap("ghosts", sc._combine_box)
            if hasattr(run, "synchronised"):
                run.synchronised = clock.wrap("output", run.synchronised)
        else:
            rhs = bssn.rhs

            def rhs_timed(*a, **k):  # the RHS call without the ghost fill it ends with
                g0 = clock.t.get("ghosts", 0.0)
                t0 = time.perf_counter()
                out = rhs(*a, **k)
                clock.t["bssn_rhs"] = clock.t.get("bssn_rhs", 0.0) + (
                    time.perf_counter() - t0 - (clock.t.get("ghosts", 0.0) - g0))
                return out

            bssn.rhs = rhs_timed
        complete = run._complete
        self.evs = []

        def spy(*a, **k):
            out = complete(*a, **k)
            self.evs.append(out[0])
            return out

        run._complete = spy
        run.step(1e9)  # compile
        self.first = getattr(run, "first", 0)
        # subcycled: the particles' steps in one step of level 0
        self.cycle = round(run.bssn.params.courant * run.layout.dx(0) / run.state.dt_prev
                           ) if self.first else 1

    def block(self, steps, per):
        """`steps` timed steps, their figures appended to per[part]."""
        run, clock = self.run, self.clock
        for _ in range(steps):
            self.evs.clear()
            clock.t = {}
            t0 = time.perf_counter()
            run.step(1e9)
            per["step"].append(time.perf_counter() - t0)
            for k in PARTS[:6]:
                per[k].append(sum(ev.timing.get(k, 0.0) for ev in self.evs))
            per["lre_mood"].append(sum(ev.timing.get("lre_mood", 0.0) for ev in self.evs))
            for k in ("bssn_rhs", "ghosts", "output"):
                per[k].append(clock.t.get(k, 0.0))


def measure(particle_file, d, steps, points, levels, half_width, neighbours, subcycling=(False,),
            repeats=1):
    """Rows, one per entry of `subcycling`: seconds per coupled step and its parts. Each row is
    the median over `repeats` blocks of the mean over a block of `steps` steps; with several
    configurations their blocks alternate, so that a drifting machine loads them alike, and
    every block takes a whole number of the coarsest level's steps of the subcycled one."""
    import numba

    import stages
    from stages.physics import units

    timed = [_Timed(particle_file, d, points, levels, half_width, neighbours, sub)
             for sub in subcycling]
    cycle = max(t.cycle for t in timed)
    steps = -(-steps // cycle) * cycle
    blocks = [[] for _ in timed]
    for _ in range(repeats):
        for t, b in zip(timed, blocks, strict=True):
            per = {k: [] for k in (*PARTS, "step")}
            rows0 = len(t.run.rows)
            t.block(steps, per)
            b.append(({k: statistics.fmean(v) for k, v in per.items()},
                      len(t.run.rows) - rows0))
    out = []
    for t, b in zip(timed, blocks, strict=True):
        med = {k: statistics.median(m[k] for m, _ in b) for k in (*PARTS, "step")}
        parts = {k: med[k] for k in PARTS}
        parts["other"] = med["step"] - sum(parts.values())
        dt = t.run.state.dt_prev
        steps_10ms = units.ms_to_code(10.0) / dt
        out.append({
            "seconds_per_step": med["step"], "tree": str(Path(stages.__file__).parents[1]),
            "projected_hours_10ms": steps_10ms * med["step"] / 3600,
            "parts": parts, "dt": dt, "steps_10ms": steps_10ms,
            # 0 where the tree makes a row every step anyway (commits before the cadence)
            "diagnostics_every": DIAGNOSTICS_EVERY if b[0][1] < steps else 0.0,
            "statistic": "mean" if repeats == 1 else f"median of {repeats} block means",
            "timed_steps": steps, "blocks": [m["step"] for m, _ in b],
            "levels_subcycled": t.first,
            "n_particles": len(t.run.state.x), "threads": numba.config.NUMBA_NUM_THREADS,
            "mesh": {"levels": levels, "points_per_level": points, "outer_boundary": t.outer,
                     "symmetry": "bitant", "finest_half_width": half_width}})
    return out


def _commit(tree):
    r = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                       capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    return (r.stdout.strip() or "unknown") + ("+dirty" if dirty else "")


def measure_commit(commit, args, particle_file, d):
    """The row of another commit: its tree in a temporary worktree, this script run on it."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "tree"
        r = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree),
                            commit], capture_output=True, text=True)
        if r.returncode:
            sys.exit(f"--baseline {commit}: git cannot check out that commit "
                     f"({r.stderr.strip().splitlines()[-1] if r.stderr.strip() else 'unknown'})")
        try:
            env = {**os.environ, "PYTHONPATH": str(tree)}
            cmd = [sys.executable, __file__, "--row-only", "--particle-file", str(particle_file),
                   "--half-separation", repr(d), *_size_args(args)]
            r = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True)
            if r.returncode:
                sys.exit(f"measuring {commit} failed:\n{r.stderr[-2000:]}")
            row = json.loads(r.stdout.strip().splitlines()[-1])
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                           capture_output=True)
    row["commit"] = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", commit],
                                   capture_output=True, text=True).stdout.strip()
    return row


def _size_args(a):
    return ["--steps", str(a.steps), "--points", str(a.points), "--levels", str(a.levels),
            "--half-width", repr(a.half_width), "--neighbours", str(a.neighbours)]


def _print(row):
    p = row["parts"]
    print(f"{row['label']} ({row['commit']}): {row['seconds_per_step']:.2f} s/step, "
          f"{row['projected_hours_10ms']:.1f} h for 10 ms; "
          + ", ".join(f"{k} {v:.3f}" for k, v in p.items()), file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", help="JSON results file (rows kept by label; first = baseline)")
    ap.add_argument("--label", default="current", help="this tree's row label")
    ap.add_argument("--baseline", metavar="COMMIT",
                    help="re-measure COMMIT beside this tree, as the first row 'baseline'")
    ap.add_argument("--particles", type=int, default=10000, help="particles per star")
    ap.add_argument("--neighbours", type=int, default=100)
    ap.add_argument("--steps", type=int, default=20, help="timed steps (after one compiling)")
    ap.add_argument("--points", type=int, default=64, help="points per direction per level")
    ap.add_argument("--levels", type=int, default=6)
    ap.add_argument("--half-width", type=float, default=26.0, help="finest level's half-width [M]")
    ap.add_argument("--subcycling", action="store_true",
                    help="also this tree's row with bssn.subcycling = true, labelled "
                         "'<label> subcycled', in the same run")
    ap.add_argument("--repeats", type=int, default=1,
                    help="timed blocks per row (alternating between the rows of this tree)")
    ap.add_argument("--particle-file", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--half-separation", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--row-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.row_only:
        row, = measure(args.particle_file, args.half_separation, args.steps, args.points,
                       args.levels, args.half_width, args.neighbours)
        print(json.dumps(row))
        return
    if not args.out:
        ap.error("--out is required")
    from machine import machine_info, write_json_atomic

    cache = ROOT / "pipelines" / "out" / "bench-bns"
    cache.mkdir(parents=True, exist_ok=True)
    pfile = cache / f"binary_{args.particles}_{args.neighbours}.h5"
    if pfile.exists():
        from stages.physics import units
        d = 0.5 * units.km_to_code(SEPARATION_KM)
    else:
        d = make_particles(pfile, args.particles, args.neighbours)
    old = json.loads(Path(args.out).read_text()) if Path(args.out).exists() else {"rows": []}
    rows = old["rows"]
    run_id = time.strftime("%Y-%m-%dT%H:%M:%S")  # rows of one run share it (speed-ups)
    if args.baseline:
        base = measure_commit(args.baseline, args, pfile, d) | {"label": "baseline", "run": run_id}
        _print(base)
        rows = [base] + [r for r in rows if r["label"] != "baseline"]
    subs = (False, True) if args.subcycling else (False,)
    new = measure(pfile, d, args.steps, args.points, args.levels, args.half_width,
                  args.neighbours, subs, args.repeats)
    for sub, row in zip(subs, new, strict=True):
        row |= {"label": args.label + (" subcycled" if sub else ""), "commit": _commit(ROOT),
                "run": run_id}
        _print(row)
        if rows and rows[0]["label"] == "baseline":
            row["speedup_vs_baseline"] = rows[0]["seconds_per_step"] / row["seconds_per_step"]
            print(f"speed-up against the baseline row: {row['speedup_vs_baseline']:.2f}x",
                  file=sys.stderr)
        if sub:
            row["speedup_vs_unsubcycled"] = new[0]["seconds_per_step"] / row["seconds_per_step"]
            print(f"subcycled against unsubcycled, same tree, blocks interleaved: "
                  f"{row['speedup_vs_unsubcycled']:.2f}x", file=sys.stderr)
    if not rows:  # the first row measured is the baseline
        new[0]["label"] = "baseline"
    labels = {r["label"] for r in new}
    rows = [r for r in rows if r["label"] not in labels] + new
    write_json_atomic(args.out, {"machine": machine_info(), "rows": rows})


if __name__ == "__main__":
    main()
