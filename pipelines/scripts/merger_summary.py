"""Collect the merger reports of bns-merger at its resolutions: the figures of
`sphincs-analyze merger` (merger time, f_GW against LORENE's Omega/pi, f2, radiated energy and
angular momentum, black hole, ejecta, baryon drift, checks) with the wall time of every piece,
the star time reached, the cost per ms, and the projected cost of the next resolution (twice
the particle number per star's radius cubed and half the step: 16x per doubling of 1/h).
Writes RESULT (results/bns-merger.json) and prints a table.

    python scripts/merger_summary.py RESULT PARTICLES:POINTS:MERGER_JSON:WALL...
"""

import itertools
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from machine import machine_info, wall_pieces, write_json_atomic  # noqa: E402

KEEP = ("t_end_ms", "t_merger_ms", "f_gw_initial_Hz", "f_gw_lorene_Hz", "f_gw_merger_Hz",
        "f2_Hz", "E_gw", "J_gw", "M_adm_initial", "J_adm_initial", "bh", "M_disk", "M_ej",
        "v_ej_mean", "baryon_drift", "constraints", "checks", "run_commit")


def compare(rows):
    """Each resolution against the next coarser (finest dx ratio = points ratio, the same
    half-width): the medians of the constraint norms, their ratio and the order it implies,
    and the difference of the merger times."""
    out = []
    by_points = sorted(rows, key=lambda r: r["points_per_level"])
    for coarse, fine in itertools.pairwise(by_points):
        ratio = fine["points_per_level"] / coarse["points_per_level"]
        item = {"coarse": f"{coarse['n_particles']}:{coarse['points_per_level']}",
                "fine": f"{fine['n_particles']}:{fine['points_per_level']}", "dx_ratio": ratio}
        for name in ("H_L2", "M_L2"):
            a, b = ((r.get("constraints") or {}).get(name) for r in (coarse, fine))
            if a and b and b["median"] > 0.0:
                q = a["median"] / b["median"]
                item[name] = {"median_coarse": a["median"], "median_fine": b["median"],
                              "ratio": q, "order": math.log(q) / math.log(ratio)}
        if coarse.get("t_merger_ms") is not None and fine.get("t_merger_ms") is not None:
            item["t_merger_difference_ms"] = fine["t_merger_ms"] - coarse["t_merger_ms"]
        out.append(item)
    return out


def main(out_json, *runs):
    rows = []
    for spec in runs:
        n, points, report, wall = spec.split(":")
        rep = json.loads(Path(report).read_text())
        pieces = wall_pieces(wall)
        hours_per_ms = sum(pieces) / 3600.0 / rep["t_end_ms"]
        rows.append({"n_particles": int(n), "points_per_level": int(points), "wall_s": sum(pieces), "pieces": len(pieces),
                     "hours_per_ms": hours_per_ms,
                     "projected_hours_10ms_next_resolution": 16.0 * 10.0 * hours_per_ms,
                     **{k: rep.get(k) for k in KEEP}})
    write_json_atomic(out_json, {"machine": machine_info(), "comparison": compare(rows), "problem":
                                 "LORENE irrotational binary, K = 123.719, Gamma = 2, "
                                 "M_b = 1.625 + 1.625, 45 km; ideal gas Gamma_th = 2", "rows": rows})

    def num(x, fmt):
        return format(x, fmt) if x is not None else "-"

    print(f"{'N':>7} {'pts':>4} {'t [ms]':>7} {'t_mrg':>6} {'f_GW0':>6} {'LORENE':>6} {'f_mrg':>6} "
          f"{'f2':>6} {'E_gw':>8} {'drift':>7} {'wall [h]':>8} {'h/ms':>6}")
    for r in rows:
        print(f"{r['n_particles']:7d} {r['points_per_level']:4d} {r['t_end_ms']:7.3f} {num(r['t_merger_ms'], '6.2f')} "
              f"{num(r['f_gw_initial_Hz'], '6.0f')} {r['f_gw_lorene_Hz']:6.0f} "
              f"{num(r['f_gw_merger_Hz'], '6.0f')} {num(r['f2_Hz'], '6.0f')} "
              f"{num(r['E_gw'], '8.1e')} {r['baryon_drift']:7.0e} {r['wall_s'] / 3600:8.2f} "
              f"{r['hours_per_ms']:6.2f}")
    for c in compare(rows):
        text = [f"{c['coarse']} -> {c['fine']} (dx ratio {c['dx_ratio']:.3g}):"]
        text += [f"{k} median {c[k]['ratio']:.3g}x smaller (order {c[k]['order']:.2f})"
                 for k in ("H_L2", "M_L2") if k in c]
        if "t_merger_difference_ms" in c:
            text.append(f"t_merger {c['t_merger_difference_ms']:+.3f} ms")
        print(" ".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
