"""The coupled star's first transient against where its particles came from (issue 21, item 3):
for each run, the swing of the central density over the first T_SWING of star time,
max |rho_c(t) / rho_c(0) - 1| and its extremes, with the particles' quality at t = 0. Writes
RESULT (results/apm-transient.json), prints one line per run.

    python scripts/apm_transient.py RESULT LABEL:STAR_FILE:RUN_DIR:WALL ...
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from machine import machine_info, wall_pieces, write_json_atomic  # noqa: E402

from stages.io.star_file import read_star  # noqa: E402
from stages.io.timeseries import read_timeseries  # noqa: E402
from stages.physics.units import code_to_ms  # noqa: E402

T_SWING = 0.5  # ms


def row(label, star_file, run_dir, wall):
    ds = read_timeseries(Path(run_dir) / "diagnostics.nc")
    t = code_to_ms(ds["time"].values)
    rho = ds["central_density"].values
    early = t <= T_SWING + 1e-9
    change = rho[early] / rho[0] - 1.0
    apm = read_star(star_file)["groups"]["apm"]
    kept = int(apm["attrs"]["kept_iteration"])
    return {"label": label, "t_end_ms": float(t[-1]), "samples": int(early.sum()),
            "swing": float(np.abs(change).max()), "min_change": float(change.min()),
            "max_change": float(change.max()), "apm_start": str(apm["attrs"]["start"]),
            "apm_iterations": int(apm["attrs"]["iterations"]), "kept_iteration": kept,
            "equal_nu_kept_median": float(apm["datasets"]["median_error"][kept]),
            "equal_nu_kept_p90": float(apm["datasets"]["p90_error"][kept]),
            "wall_s": sum(wall_pieces(wall)), "run_commit": ds.attrs.get("git_commit", "unknown")}


def main(out_json, *runs):
    rows = [row(*spec.split(":")) for spec in runs]
    write_json_atomic(out_json, {"machine": machine_info(), "t_swing_ms": T_SWING, "problem":
                                 "K = 100, Gamma = 2, rho_c = 1.28e-3 TOV star, 4000 particles, "
                                 "tov-dynamic scene: central-density swing over the first "
                                 f"{T_SWING} ms against the APM start", "rows": rows})
    for r in rows:
        print(f"{r['label']:>10}: swing {100 * r['swing']:.2f} % ({100 * r['min_change']:+.2f} .. "
              f"{100 * r['max_change']:+.2f} %), APM {r['apm_start']} kept {r['kept_iteration']} of "
              f"{r['apm_iterations']} (equal nu {r['equal_nu_kept_median']:.1e} / "
              f"{r['equal_nu_kept_p90']:.1e}), {r['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
