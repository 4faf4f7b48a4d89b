"""Summaries of the BSSN pipelines: one JSON object on stdout and results/<name>.json.

  wave     RESULT CONSTRAINTS_JSON QUANTITY WALL...  {"convergence_order": ..} of QUANTITY
  robust   RESULT CONSTRAINTS_JSON...                {"hamiltonian_growth": ..} (largest over the
                                                      production-gauge runs; the others listed)
  puncture RESULT CONSTRAINTS_JSON WALL [LABEL]      {"t_final_M", "stable", "min_lapse"}, and
                                                      the horizon's M_irr from the run's record

CONSTRAINTS_JSON are outputs of `sphincs-analyze constraints --json`; WALL files hold the wall
time in seconds of each run (GNU time -f %e), in the order of the runs.
"""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from machine import machine_info, write_json_atomic  # noqa: E402


def _load(path):
    return json.loads(Path(path).read_text())


def _wall(path):
    return float(Path(path).read_text().split()[-1])


def wave(result, constraints, quantity, *walls):
    rep = _load(constraints)
    runs = [{"dx": r["dx_finest"], "points": round(1.0 / r["dx_finest"]),
             "H_L2_final": r["H_L2_final"], "solution_error_final": r.get("solution_error_final"),
             "t_final": r["t_final"], "wall_s": _wall(w), "stable": r["stable"]}
            for r, w in zip(rep["runs"], walls, strict=True)]
    orders = {q: c["convergence_order"] for q, c in rep["convergence"].items()}
    out = {"convergence_order": orders[quantity]}
    write_json_atomic(result, {"machine": machine_info(), "quantity": quantity, "orders": orders,
                               "pairs": rep["convergence"][quantity]["pairs"], "runs": runs,
                               **out})
    return out


def robust(result, *constraints):
    rows = []
    for path in constraints:
        for r in _load(path)["runs"]:
            rows.append({"run": Path(r["run"]).name, "dx": r["dx_finest"],
                         "t_final": r["t_final"], "hamiltonian_growth": r["hamiltonian_growth"],
                         "late_growth": r["late_growth"], "stable": r["stable"]})
    production = [r for r in rows if not r["run"].startswith("awa")]
    out = {"hamiltonian_growth": max(r["hamiltonian_growth"] for r in production)}
    write_json_atomic(result, {"machine": machine_info(), "runs": rows, **out})
    return out


def puncture(result, constraints, wall, label="unsubcycled"):
    """One row per label (bssn.subcycling off and on), the other labels' rows kept with their
    own machine stamps (a result of one object is the unsubcycled row of an older run)."""
    r = _load(constraints)["runs"][0]
    out = {"t_final_M": r["t_final"], "stable": r["stable"], "min_lapse": r["min_lapse_final"]}
    rows = []
    if Path(result).exists():
        old = _load(result)
        rows = old.get("rows", [{"label": "unsubcycled", **old}])
    row = {"label": label, "machine": machine_info(), "wall_s": _wall(wall), **r, **out,
           **_horizon_mass(r["run"])}
    rows = [x for x in rows if x["label"] != label] + [row]
    write_json_atomic(result, {"rows": sorted(rows, key=lambda x: x["label"] != "unsubcycled")})
    return out


SETTLED = 20.0  # M: the gauge pulse has left the horizon (the puncture scene's first 20 M)


def _horizon_mass(run):
    """M_irr of the run's horizon record: at t = 0, at the last find, and its largest
    deviation from the puncture's mass (M = 1) once the gauge has settled; {} without one."""
    from stages.analyze.horizons import horizons_report
    from stages.errors import UserInputError

    try:
        s = horizons_report(run)["series"]
    except UserInputError:
        return {}
    t, m = np.array(s["time"]), np.array(s["M_irr"])
    ok = np.array(s["found"]) > 0.5
    late = ok & (t >= SETTLED)
    return {"M_irr_initial": float(m[ok][0]), "M_irr_final": float(m[ok][-1]),
            "M_irr_max_deviation_settled": float(np.max(np.abs(m[late] - 1.0))),
            "horizon_finds": int(ok.sum()), "horizon_failures": int((~ok).sum())}


if __name__ == "__main__":
    mode, *args = sys.argv[1:]
    print(json.dumps({"wave": wave, "robust": robust, "puncture": puncture}[mode](*args)))
