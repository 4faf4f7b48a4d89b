"""Benchmark of a coupled step (particles and BSSN metric, the tov-dynamic scene): time per
SSP-RK3 step split into SPH (neighbours, density, gradients, forces), quintic Hermite (metric
and its time derivative at the particles), con2prim, gravity sources, LRE-MOOD (T_munu to
every level), the BSSN right-hand side, and the rest (BSSN combination, ghosts, constraints),
for the K = 100, Gamma = 2 star at three sizes: particle number and mesh points per level refined
together (2000 on 16, 4000 on 24, 16000 on 40: the sizes of the tov-dynamic work-precision
table and one finer, whose particle spacing and dx both shrink by about 0.6).
Medians over 3 steps after compilation."""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numba
from machine import machine_info, write_json_atomic

from stages.evolve.coupled_driver import CoupledRun
from stages.initial_data import apm, tov
from stages.io.scene import load_scene
from stages.io.star_file import write_star
from stages.physics.eos import make_eos

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "tov-dynamic.toml"
PARTS = ("neighbours", "density", "gradients", "forces", "metric", "con2prim", "sources",
         "lre_mood", "bssn")
GROUPS = {"sph": ("neighbours", "density", "gradients", "forces"), "hermite": ("metric",),
          "con2prim": ("con2prim",), "sources": ("sources",), "lre_mood": ("lre_mood",),
          "bssn_rhs": ("bssn",)}


def one(n, points, neighbours, tmp, overrides):
    star = tov.solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    particles, _, _ = apm.build_particles(star, n, apm.APMSettings(neighbours=neighbours))
    record = star.record()
    record["particles"] = particles
    path = Path(tmp) / f"star_{n}.h5"
    write_star(path, record)
    scene = load_scene(SCENE, [f"hydro.neighbours={neighbours}",
                               f"grid.points_per_level={points}", *overrides])
    run = CoupledRun.from_initial(scene, path, Path(tmp) / f"run_{n}")
    run.step(1e9)  # compile
    per_step = {k: [] for k in (*PARTS, "step")}
    for _ in range(3):
        evs = []
        complete = run._complete

        def spy(ev, s, K, stage, complete=complete, evs=evs):
            out = complete(ev, s, K, stage)
            evs.append(out[0])
            return out

        run._complete = spy
        t0 = time.perf_counter()
        run.step(1e9)
        per_step["step"].append(time.perf_counter() - t0)
        del run._complete
        for k in PARTS:
            per_step[k].append(sum(ev.timing.get(k, 0.0) for ev in evs))
    med = {k: statistics.median(v) for k, v in per_step.items()}
    groups = {g: sum(med[k] for k in ks) for g, ks in GROUPS.items()}
    groups["other"] = med["step"] - sum(groups.values())
    return {"n_particles": n, "neighbours": neighbours, "mesh": scene["grid"],
            "seconds_per_step": med["step"], "parts": med, **groups,
            "dt": run.state.dt_prev, "mesh_points": int(run.layout.levels * run.u[0, 0].size)}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", required=True)
    ap.add_argument("--n", type=int, nargs="+", default=[2000, 4000, 16000])
    ap.add_argument("--points", type=int, nargs="+", default=[16, 24, 40],
                    help="mesh points per level, one per --n")
    ap.add_argument("--neighbours", type=int, default=100)
    args = ap.parse_args()
    if len(args.points) != len(args.n):
        ap.error("give one --points per --n")
    with tempfile.TemporaryDirectory() as tmp:
        rows = [one(n, pts, args.neighbours, tmp, []) for n, pts in
                zip(args.n, args.points, strict=True)]
    for r in rows:
        print(f"N = {r['n_particles']:6d}, {r['mesh']['points_per_level']} points: "
              f"{r['seconds_per_step']:.3f} s/step; SPH {r['sph']:.3f}, "
              f"Hermite {r['hermite']:.3f}, con2prim {r['con2prim']:.4f}, LRE-MOOD "
              f"{r['lre_mood']:.3f}, BSSN RHS {r['bssn_rhs']:.4f}, other {r['other']:.3f}")
    write_json_atomic(args.out, {"machine": machine_info(),
                                 "threads": numba.config.NUMBA_NUM_THREADS, "rows": rows})


if __name__ == "__main__":
    main()
