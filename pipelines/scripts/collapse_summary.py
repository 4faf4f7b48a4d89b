"""Collect the collapse reports of tov-collapse at several resolutions: the black hole's mass
and spin against the star's ADM mass, the first horizon's time, the baryons swallowed and left
outside, against wall time. Writes RESULT (results/tov-collapse.json), prints a table and,
last, one JSON object of the highest resolution's figures.

    python scripts/collapse_summary.py RESULT N:COLLAPSE_JSON:WALL...
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from machine import machine_info, wall_pieces, write_json_atomic  # noqa: E402

KEEP = ("t_end_ms", "t_horizon_ms", "M_AH", "M_AH_error", "chi_AH", "chi_flat_AH",
        "M_christodoulou", "M_ADM", "horizon_radius", "baryon_initial", "swallowed",
        "swallowed_particles", "baryon_outside", "baryon_outside_fraction",
        "baryon_account_error", "min_lapse_final", "H_L2_final", "H_L2_max", "t_tail_ms",
        "M_AH_change_10M", "run_commit")


def main(out_json, *runs):
    rows = []
    for spec in runs:
        n, report, wall = spec.split(":")
        rep = json.loads(Path(report).read_text())
        pieces = wall_pieces(wall)
        psi4 = rep.get("psi4_l2", {})
        rows.append({"n_particles": int(n), "wall_s": sum(pieces), "pieces": len(pieces),
                     **{k: rep.get(k) for k in KEEP},
                     "psi4_l2_max_r_psi4": max(psi4.get("max_r_psi4", [float("nan")]))})
    write_json_atomic(out_json, {"machine": machine_info(), "problem":
                                 "K = 100, Gamma = 2, rho_c = 7.993e-3 unstable TOV star, "
                                 "v_r = -0.02 c: collapse to a black hole", "rows": rows})
    print(f"{'N':>6} {'t_AH [ms]':>9} {'M_AH':>8} {'err':>7} {'chi':>7} {'outside':>9} "
          f"{'swallowed':>9} {'r|psi4_2|':>9} {'wall [s]':>8}")

    def num(x, fmt):
        return format(x, fmt) if x is not None else "-"

    for r in rows:
        err = None if r["M_AH_error"] is None else 100 * r["M_AH_error"]
        print(f"{r['n_particles']:6d} {num(r['t_horizon_ms'], '9.4f')} {num(r['M_AH'], '8.5f')} "
              f"{num(err, '6.2f')}% {num(r['chi_AH'], '7.1e')} "
              f"{r['baryon_outside_fraction']:9.1e} {r['swallowed']:9.4f} "
              f"{r['psi4_l2_max_r_psi4']:9.1e} {r['wall_s']:8.0f}")
    top = rows[-1]
    print(json.dumps({k: top[k] for k in ("n_particles", "t_horizon_ms", "M_AH", "M_AH_error",
                                          "chi_AH", "M_ADM", "baryon_outside", "swallowed",
                                          "wall_s")}))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
