"""Collect the LORENE reference binaries of `make bns-lorene-reference` into one JSON table.

usage: python scripts/bns_reference.py OUT_DIR RESULT_JSON
Each case NN_RR (separation km, radial points) has OUT_DIR/NN_RR.json (sphincs-id bns --json)
and OUT_DIR/NN_RR.lorene/ (LORENE's parameter files and calcul.d).
"""

import json
import subprocess
import sys
from pathlib import Path

PAR_FILES = ("par_eos1.d", "par_grid1.d", "par_init.d", "parcoal.d")


def lorene_version():
    try:
        return subprocess.run(["dpkg-query", "-W", "-f=${Version}", "liblorene-dev"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(out_dir, result):
    rows = []
    for js in sorted(Path(out_dir).glob("*_*.json")):
        sep, res = (int(v) for v in js.stem.split("_"))
        summary = json.loads(js.read_text())
        run = summary["lorene_run"]
        wd = js.with_suffix(".lorene")
        rows.append({"separation_km": sep, "resolution": res,
                     "omega_rad_s": run["omega_rad_s"], "M_ADM": 2.0 * run["half_adm_mass"],
                     "J": run["angular_momentum"], "virial_error": run["virial_M"],
                     "virial_error_GB": run.get("virial_GB"), "steps": run.get("steps"),
                     "wall_seconds": run["wall_seconds"],
                     "mesh_checks": {k: summary["checks"][k] for k in (
                         "adm_mass_rel_error", "J_rel_error", "baryon_mass_rel_error")}
                     | {"H_L2": summary["checks"]["constraints"]["lorene_matter"]["H_L2"],
                        "M_L2": summary["checks"]["constraints"]["lorene_matter"]["M_L2"]},
                     "parameter_files": {f: (wd / f).read_text() for f in PAR_FILES
                                         if (wd / f).exists()}})
    table = {"what": "LORENE Bin_star irrotational Gamma = 2 binaries, kappa = 0.03325 "
                     "(K = 123.719), M_b = 1.625 per star",
             "units": "Omega rad/s, M_ADM Msun, J G Msun^2/c", "lorene_version": lorene_version(),
             "cases": rows}
    Path(result).write_text(json.dumps(table, indent=1) + "\n")
    print(f"{'sep[km]':>8} {'res':>4} {'Omega':>10} {'M_ADM':>10} {'J':>10} {'virial':>10}")
    for r in rows:
        print(f"{r['separation_km']:8d} {r['resolution']:4d} {r['omega_rad_s']:10.3f} "
              f"{r['M_ADM']:10.6f} {r['J']:10.6f} {r['virial_error']:10.2e}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
