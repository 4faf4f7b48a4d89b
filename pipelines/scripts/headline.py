"""Print the demo's headline figures against their references (REFERENCES.md) and targets."""

import json
import sys
from pathlib import Path

# (file, key path, reference, tolerance as a fraction, source)
REFERENCES = [
    ("star.json", "M", 1.40016, 1e-5, "Font et al. 2002 star, REFERENCES.md"),
    ("star.json", "M_b", 1.50618, 1e-5, "Font et al. 2002 star, REFERENCES.md"),
    ("star.json", "R", 9.5856, 1e-5, "Font et al. 2002 star, REFERENCES.md"),
    ("star.json", "R_iso", 8.1251, 1e-5, "Font et al. 2002 star, REFERENCES.md"),
    ("star.json", "compactness", 0.14607, 1e-4, "Font et al. 2002 star, REFERENCES.md"),
    ("sly_sequence.json", "M_max", 2.048, 1e-3, "SLy + 4-piece crust, Read et al. 2009"),
    ("tube.json", "exact.p_star", 1.4479, 1e-4, "Marti & Mueller problem 1 exact p*, REFERENCES.md"),
    ("tube.json", "exact.v_star", 0.7140, 1e-4, "Marti & Mueller problem 1 exact v*, REFERENCES.md"),
    ("tube.json", "exact.rho_star_right", 5.0708, 1e-4, "Marti & Mueller problem 1 shell density"),
    ("tube.json", "exact.speed_right_shock", 0.8284, 1e-4, "Marti & Mueller problem 1 shock speed"),
    ("cowling.json", "F_ref_kHz", 2.6861, 1e-4, "linear Cowling F of the star, METHOD.md 11.2"),
    ("cowling.json", "F_kHz", 2.6861, 0.02, "Cowling F from 4000 particles over 2 ms (pipeline: 16000)"),
    ("cowling.json", "H1_kHz", 4.5494, 0.03, "Cowling H1 from 4000 particles over 2 ms"),
    ("bssn_gw.json", "convergence_order", 4.0, 0.05, "BSSN gauge wave: H converges at the FD order 4"),
    ("bssn_bh.json", "runs.0.adm_mass_final", 1.0, 0.01, "BSSN puncture M = 1: ADM mass at r = 40 after 20 M"),
    ("bh_horizon.json", "M_irr", 1.0, 0.01,
     "puncture M = 1: apparent horizon's M_irr at 20 M (dx = M/4; 0.9987 at t = 0)"),
    ("kerr_horizon.json", "area", 45.2389, 1e-3, "Kerr-Schild chi = 0.6: horizon area 8 pi M r+"),
    ("kerr_horizon.json", "chi", 0.6, 2e-3, "Kerr-Schild chi = 0.6: spin from the circumferences"),
    ("kerr_horizon.json", "chi_flat", 0.6, 2e-3, "Kerr-Schild chi = 0.6: spin from J_flat / M_C^2"),
    ("gw.json", "modes.0.amplitude_max", 9.4101e-6, 0.05,
     "Teukolsky wave: peak r h^20 at infinity, sqrt(6 pi/5) max|F^(4)| (dx = w/3.75)"),
]
# (file, key path, upper bound, what)
TARGETS = [
    ("particles.json", "interior.median", 5e-3, "APM star: interior |N*_SPH/N*_TOV - 1|, median"),
    ("particles.json", "interior.p90", 1.5e-2, "APM star: interior |N*_SPH/N*_TOV - 1|, 90th pct"),
    ("particles.json", "enclosed_baryon_error", 5e-3, "APM star: enclosed baryon number / M_b"),
    ("particles.json", "max_overshoot_in_h", 1.0, "APM star: (r - R_iso)/h of the outermost particle"),
    ("tube.json", "L1_rho_rel", 0.1, "shock tube nx=80: L1(rho) / <rho> at t = 0.4 (measured 0.046)"),
    ("tube.json", "conservation.energy_drift", 1e-12, "shock tube: total energy drift over the run"),
    ("tube.json", "conservation.momentum_drift", 1e-12, "shock tube: momentum drift / total energy"),
    ("cowling_health.json", "energy_drift", 1e-12, "Cowling: drift of sum nu e_hat (static metric)"),
    ("cowling_health.json", "baryon_number_drift", 0.0, "Cowling: baryon number drift (exact)"),
    ("cowling_health.json", "con2prim_failed", 0, "Cowling: con2prim failures"),
    ("cowling_health.json", "outside_1p1R_final", 0, "Cowling: particles beyond 1.1 R_iso at 2 ms"),
    ("bssn_bh.json", "runs.0.late_growth", 2.0, "BSSN puncture: H_L2(20 M) / H_L2(10 M)"),
    ("bssn_bh.json", "runs.0.min_lapse_final", 0.5, "BSSN puncture: the lapse has collapsed"),
]


def lookup(outdir, fname, path):
    obj = json.loads((outdir / fname).read_text())
    for part in path.split("."):
        obj = obj[int(part)] if isinstance(obj, list) else obj[part]
    return obj


def main(outdir):
    outdir = Path(outdir)
    failed = 0
    print(f"\n{'quantity':28} {'measured':>12} {'reference':>12} {'rel. diff':>10}  ok   source")
    for fname, key, ref, tol, src in REFERENCES:
        value = lookup(outdir, fname, key)
        rel = abs(value / ref - 1.0)
        failed += rel > tol
        print(f"{key:28} {value:12.6g} {ref:12.6g} {rel:10.2e}  {'yes' if rel <= tol else 'NO '}  {src}")
    if TARGETS:
        print(f"\n{'quantity':28} {'measured':>12} {'target <=':>12}  ok   what")
        for fname, key, bound, what in TARGETS:
            value = lookup(outdir, fname, key)
            failed += value > bound
            print(f"{key:28} {value:12.3e} {bound:12.3e}  {'yes' if value <= bound else 'NO '}  {what}")
    print(f"\nplots: {', '.join(str(p) for p in sorted(outdir.glob('*.png')))}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
