"""Benchmark of particle initial data: APM wall time and quality against particle number
(work-precision), from the stretched, lattice and random starts, for the TOV star and (with
--lorene) for a LORENE binary at production numbers, and the throughput of the neighbour search
and density summation in particle-neighbour pairs per second, next to scipy's cKDTree doing
the same k-nearest query in the same run. Kernel timings are medians of 3 after compilation;
each APM run is timed once. The binary rows run `sphincs-id bns --lorene RESU --particles N`
as a user would, with its constraint checks on the mesh of --points points per level."""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
    ap.add_argument("--starts-n", type=int, default=20000, help="N of the lattice/random start rows")
    ap.add_argument("--lorene", default=None, help="LORENE resu.d of the binary rows (none: skipped)")
    ap.add_argument("--bns-sizes", default="40000,100000,200000")
    ap.add_argument("--points", type=int, default=64, help="mesh points per level of the binary checks")
    args = ap.parse_args()
    star = solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    result = {"machine": machine_info(), "star": "K=100 Gamma=2 rho_c=1.28e-3", "kernel": "wendland_c6",
              "neighbours": 300, "apm": [], "kernels": []}
    apm.build_particles(star, 2000, apm.APMSettings(neighbours=60, max_iterations=2))  # compile
    runs = [(n, "stretched") for n in (int(x) for x in args.sizes.split(","))]
    runs += [(args.starts_n, start) for start in apm.STARTS if start != "stretched"]
    for n, start in runs:
        particles = _tov_row(result, star, n, start)
        if start != "stretched":
            continue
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
    if args.lorene:
        result["bns"] = {"lorene": args.lorene, "points": args.points, "rows": [
            _bns_row(args.lorene, int(n), args.points) for n in args.bns_sizes.split(",")]}
    write_json_atomic(args.out, result)
    print(f"wrote {args.out}")


def _summary(q, attrs, history=None):
    """The quality figures of one star (id_quality report plus the APM's own)."""
    row = {"iterations": attrs["iterations"], "kept_iteration": attrs["kept_iteration"],
           "interior": q["interior"], "shell_median": q["shell"]["median"],
           "enclosed_baryon_error": q["enclosed_baryon_error"]}
    if history is not None:  # equal-nu error against the smoothed target: start and kept
        k = attrs["kept_iteration"]
        row |= {"equal_nu_start_median": float(history["median_error"][0]),
                "equal_nu_start_p90": float(history["p90_error"][0]),
                "equal_nu_kept_median": float(history["median_error"][k]),
                "equal_nu_kept_p90": float(history["p90_error"][k])}
    return row


def _tov_row(result, star, n, start):
    t0 = time.perf_counter()
    particles, history, attrs = apm.build_particles(star, n, apm.APMSettings(start=start))
    wall = time.perf_counter() - t0
    row = {"n": n, "start": start, "wall_seconds": wall}
    row |= _summary(particle_quality(StarTarget(star), particles), attrs, history)
    result["apm"].append(row)
    i = row["interior"]
    print(f"APM N={n} from {start}: {wall:.1f} s, {row['iterations']} iterations (kept "
          f"{row['kept_iteration']}), equal nu {row['equal_nu_start_median']:.1e}/"
          f"{row['equal_nu_start_p90']:.1e} -> {row['equal_nu_kept_median']:.1e}/"
          f"{row['equal_nu_kept_p90']:.1e}, final interior median {i['median']:.1e} p90 "
          f"{i['p90']:.1e}, enclosed {row['enclosed_baryon_error']:.1e}", flush=True)
    return particles


def _bns_row(resu, n, points):
    """sphincs-id bns on an existing LORENE solution, timed; quality of each star and the
    constraints with the particles' matter and with LORENE's on the same mesh."""
    from stages.io.particle_file import read_particles
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bns.h5"
        cmd = [str(Path(sys.executable).with_name("sphincs-id")), "bns", "--lorene", resu,
               "--particles", str(n), "--points", str(points), "--json", "-o", str(out)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        summary = json.loads(proc.stdout)
        _, _, _, attrs = read_particles(out)
    c = summary["checks"]["constraints"]
    row = {"n": n, "wall_seconds": wall, "finest_dx": summary["finest_dx"],
           "constraints": {k: {m: c[k][m] for m in ("H_L2", "M_L2")}
                           for k in ("particle_matter", "lorene_matter")}}
    for k in (1, 2):
        q = json.loads(attrs[f"apm_star{k}"])
        row[f"star{k}"] = _summary(q, q) | {"total_baryon_error": q["total_baryon_error"],
                                            "mirrored": q["mirrored"]}
    s1 = row["star1"]
    print(f"BNS N={n}: {wall:.0f} s, star 1 {s1['iterations']} iterations (kept "
          f"{s1['kept_iteration']}), interior median {s1['interior']['median']:.1e} p90 "
          f"{s1['interior']['p90']:.1e}, shell median {s1['shell_median']:.1e}, enclosed "
          f"{s1['enclosed_baryon_error']:.1e}; H_L2 particles {c['particle_matter']['H_L2']:.2e} "
          f"LORENE {c['lorene_matter']['H_L2']:.2e}, M_L2 {c['particle_matter']['M_L2']:.2e} / "
          f"{c['lorene_matter']['M_L2']:.2e}", flush=True)
    return row


if __name__ == "__main__":
    main()
