"""Benchmark of particle initial data: APM wall time and quality against particle number
(work-precision), and the throughput of the neighbour search and density summation in
particle-neighbour pairs per second, next to scipy's cKDTree doing the same k-nearest query
in the same run. Kernel timings are medians of 3 after compilation; each APM run is timed once."""

import argparse
import time

from machine import machine_info, median_time, write_json_atomic
from scipy.spatial import cKDTree

from stages.analyze.id_quality import particle_quality
from stages.initial_data import apm
from stages.initial_data.tov import StarTarget, solve_tov
from stages.particles.density import density_sum
from stages.particles.neighbours import build_tree, smoothing_lengths_and_neighbours
from stages.physics.eos import make_eos
from stages.physics.kernels import kernel_id

KID = kernel_id("wendland_c6")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", required=True)
    ap.add_argument("--sizes", default="5000,20000,100000")
    args = ap.parse_args()
    star = solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    result = {"machine": machine_info(), "star": "K=100 Gamma=2 rho_c=1.28e-3", "kernel": "wendland_c6",
              "neighbours": 300, "apm": [], "kernels": []}
    apm.build_particles(star, 2000, apm.APMSettings(neighbours=60, max_iterations=2))  # compile
    for n in (int(x) for x in args.sizes.split(",")):
        t0 = time.perf_counter()
        particles, history, attrs = apm.build_particles(star, n, apm.APMSettings())
        wall = time.perf_counter() - t0
        q = particle_quality(StarTarget(star), particles)
        row = {"n": n, "wall_seconds": wall, "iterations": attrs["iterations"],
               "kept_iteration": attrs["kept_iteration"], "interior": q["interior"],
               "enclosed_baryon_error": q["enclosed_baryon_error"],
               "equal_nu_start_p90": float(history["p90_error"][0]),
               "equal_nu_start_median": float(history["median_error"][0])}
        result["apm"].append(row)
        print(f"APM N={n}: {wall:.1f} s, {attrs['iterations']} iterations (kept {attrs['kept_iteration']}), "
              f"interior median {q['interior']['median']:.1e} p90 {q['interior']['p90']:.1e}, "
              f"enclosed {q['enclosed_baryon_error']:.1e}")
        pos = particles["position"]
        tree = build_tree(pos)
        t_tree = median_time(lambda pos=pos: build_tree(pos))
        t_nb = median_time(lambda pos=pos, tree=tree: smoothing_lengths_and_neighbours(pos, 300, tree))
        h, off, idx = smoothing_lengths_and_neighbours(pos, 300, tree)
        nu = particles["baryon_number"]
        t_den = median_time(lambda pos=pos, nu=nu, h=h, off=off, idx=idx:
                            density_sum(pos, nu, h, off, idx, KID))
        t_kd = median_time(lambda pos=pos: cKDTree(pos).query(pos, k=302, workers=-1))
        pairs = int(off[-1])
        krow = {"n": n, "pairs": pairs, "tree_build_s": t_tree, "neighbours_s": t_nb, "density_s": t_den,
                "ckdtree_s": t_kd, "neighbour_pairs_per_s": pairs / t_nb, "density_pairs_per_s": pairs / t_den,
                "ckdtree_pairs_per_s": pairs / t_kd}
        result["kernels"].append(krow)
        print(f"   neighbours {t_nb:.3f} s ({pairs / t_nb:.2e} pairs/s), density {t_den:.3f} s "
              f"({pairs / t_den:.2e} pairs/s), cKDTree k=302 {t_kd:.3f} s ({pairs / t_kd:.2e} pairs/s)")
    write_json_atomic(args.out, result)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
