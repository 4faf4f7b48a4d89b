"""Regenerate the README's benchmark tables from pipelines/results/*.json.

Each table sits between '<!-- BEGIN name -->' and '<!-- END name -->' markers."""

import functools
import json
import re
import sys
from pathlib import Path


def stamp(m):
    return (f"Machine: {m['cpu']}, {m['cores']} cores, {m['numba_threads']} numba threads; "
            f"Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}; measured {m['date']}"
            + (f" at commit {m['commit']}." if m.get("commit") else "."))


def table_bench_tov(r):
    lines = [stamp(r["machine"]), "",
             "| EOS | 200-star M-R sequence [s] | stars per second |", "|---|---|---|"]
    for name, s in r["sequence"].items():
        lines.append(f"| {name} | {s['seconds']:.3f} | {s['stars_per_second']:.0f} |")
    lines += ["", "Work-precision (error against a 64000-step solution, time per star):", "",
              "| EOS | RK4 steps | rel. error M | rel. error R | ms per star |", "|---|---|---|---|---|"]
    for name, wp in r["work_precision"].items():
        for row in wp["rows"]:
            lines.append(f"| {name} | {row['steps']} | {row['err_M']:.1e} | {row['err_R']:.1e} | "
                         f"{row['ms_per_star']:.3f} |")
    return "\n".join(lines)


def table_bench_apm(r):
    lines = [stamp(r["machine"]), "",
             f"Star {r['star']}, kernel {r['kernel']}, {r['neighbours']} neighbours. Equal-nu errors are "
             "against the kernel-smoothed target (what the APM minimises); the final ones, after the "
             "baryon-number correction, against N* itself.", "",
             "| N | start | APM wall [s] | iterations (kept) | equal-nu start: median / p90 | equal-nu kept: median / p90 | final interior median / p90 / p99 | shell median | enclosed baryon error |",
             "|---|---|---|---|---|---|---|---|---|"]
    for a in r["apm"]:
        i = a["interior"]
        lines.append(f"| {a['n']} | {a.get('start', 'stretched')} | {a['wall_seconds']:.1f} | "
                     f"{a['iterations']} ({a['kept_iteration']}) | "
                     f"{a['equal_nu_start_median']:.1e} / {a['equal_nu_start_p90']:.1e} | "
                     f"{a['equal_nu_kept_median']:.1e} / {a['equal_nu_kept_p90']:.1e} | "
                     f"{i['median']:.1e} / {i['p90']:.1e} / {i['p99']:.1e} | {a['shell_median']:.1e} | "
                     f"{a['enclosed_baryon_error']:.1e} |")
    if "bns" in r:
        b = r["bns"]
        lines += ["", f"LORENE binary ({Path(b['lorene']).parent.name}), `sphincs-id bns --lorene ... "
                      f"--particles N` with its checks on {b['points']} points per level; star 1 (star 2 "
                      "is its mirror image); constraints L2 over the mesh with the particles' mapped "
                      "matter and with LORENE's.", "",
                      "| N | wall [s] | iterations (kept) | interior median / p90 / p99 | shell median | enclosed baryon error | sum nu - M_b | H_L2 particles / LORENE | M_L2 particles / LORENE |",
                      "|---|---|---|---|---|---|---|---|---|"]
        for row in b["rows"]:
            s1, c = row["star1"], row["constraints"]
            i = s1["interior"]
            lines.append(f"| {row['n']} | {row['wall_seconds']:.0f} | {s1['iterations']} ({s1['kept_iteration']}) | "
                         f"{i['median']:.1e} / {i['p90']:.1e} / {i['p99']:.1e} | {s1['shell_median']:.1e} | "
                         f"{s1['enclosed_baryon_error']:.1e} | {s1['total_baryon_error']:.0e} | "
                         f"{c['particle_matter']['H_L2']:.2e} / {c['lorene_matter']['H_L2']:.2e} | "
                         f"{c['particle_matter']['M_L2']:.2e} / {c['lorene_matter']['M_L2']:.2e} |")
    lines += ["", "| N | pairs | neighbours [s] | pairs/s | density [s] | pairs/s | cKDTree k=302 [s] | pairs/s |",
              "|---|---|---|---|---|---|---|---|"]
    for k in r["kernels"]:
        lines.append(f"| {k['n']} | {k['pairs']:.2e} | {k['neighbours_s']:.3f} | {k['neighbour_pairs_per_s']:.2e} | "
                     f"{k['density_s']:.3f} | {k['density_pairs_per_s']:.2e} | {k['ckdtree_s']:.3f} | "
                     f"{k['ckdtree_pairs_per_s']:.2e} |")
    return "\n".join(lines)


def table_shocktube(r):
    lines = [stamp(r["machine"]), "", f"{r['problem']}; L1 errors over |x| < 0.5 (volume-weighted).", "",
             "| nx | particles in window | L1(rho) | L1(v) | L1(p) | L1(rho)/<rho> | steps | wall [s] | energy drift | momentum drift |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in r["rows"]:
        lines.append(f"| {row['nx']} | {row['n_particles']} | {row['L1_rho']:.3e} | {row['L1_v']:.3e} | "
                     f"{row['L1_p']:.3e} | {row['L1_rho_rel']:.3f} | {row['steps']} | {row['wall_seconds']:.0f} | "
                     f"{row['energy_drift']:.1e} | {row['momentum_drift']:.1e} |")
    o = r["order"]
    lines += ["", f"Observed convergence order: L1(rho) {o['L1_rho']:.2f}, L1(v) {o['L1_v']:.2f}, "
                  f"L1(p) {o['L1_p']:.2f}."]
    return "\n".join(lines)


def table_bench_sph(r, r1=None):
    lines = [stamp(r["machine"]), "",
             f"One right-hand-side evaluation, N = {r['n_particles']}, {r['pairs']:.3e} particle-neighbour "
             "pairs (symmetric lists), Wendland C6, 200 neighbours, matrix gradients, reconstruction.", "",
             "| part | seconds | share | seconds, 1 thread |", "|---|---|---|---|"]
    for k, v in r["seconds"].items():
        one = f"{r1['seconds'][k]:.3f}" if r1 else "-"
        lines.append(f"| {k} | {v:.3f} | {100 * v / r['total_seconds']:.0f} % | {one} |")
    one = f"{r1['total_seconds']:.3f}" if r1 else "-"
    lines.append(f"| total | {r['total_seconds']:.3f} | 100 % | {one} |")
    lines += ["", f"Interactions per second (whole evaluation): {r['pairs_per_second_total']:.2e} with "
                  f"{r['threads']} threads" + (f", {r1['pairs_per_second_total']:.2e} with 1 thread" if r1 else "")
              + f". Force pass: {r['force_ns_per_pair']:.1f} ns per pair (floor of this machine for "
                "~220 flops per pair: about 3.4 ns, REFERENCES.md)."]
    return "\n".join(lines)


def table_star_modes(r, reference):
    metric = "dx_finest" in r["rows"][0]  # a run with an evolved metric: its constraints too
    lines = [stamp(r["machine"]), "", f"{r['problem']}; frequencies from the central density by "
             f"FFT and a damped-sinusoid fit, errors against the linear {reference} values "
             f"(F {r['rows'][0]['F_ref_kHz']:.4f}, H1 {r['rows'][0]['H1_ref_kHz']:.4f} kHz).", ""]
    head = ("| N | F [kHz] | error F | H1 [kHz] | error H1 | run [ms] | steps | wall [s] | "
            "max drho_c/rho_c | energy drift |")
    if metric:
        head += " rho_c: mean change, trend | dx | H_L2 at t = 0, max, end | min lapse |"
    lines += [head, "|---" * head.count(" | ") + "|---|"]
    for row in r["rows"]:
        h1 = row["H1_kHz"]
        h1_text = f"{h1:.4f} | {100 * row['H1_error']:+.2f} %" if h1 is not None else "- | -"
        line = (f"| {row['n_particles']} | {row['F_kHz']:.4f} | {100 * row['F_error']:+.2f} % | "
                f"{h1_text} | {row['duration_ms']:.2f} | {row['steps']} | "
                f"{row['wall_seconds']:.0f}"
                + (f" ({row['pieces']} pieces)" if row.get("pieces", 1) > 1 else "")
                + f" | {row['max_central_density_change']:.3f} | "
                f"{row['energy_drift']:.1e} |")
        if metric:
            line += (f" {100 * row['mean_central_density_change']:+.2f} %, "
                     f"{100 * row['central_density_trend']:+.2f} % | {row['dx_finest']:.3f} | "
                     f"{row['H_L2_initial']:.2e}, {row['H_L2_max']:.2e}, "
                     f"{row['H_L2_final']:.2e} | {row['min_lapse_min']:.4f} |")
        lines.append(line)
    if r.get("convergence"):
        lines += ["", "Convergence order between consecutive resolutions (median over the run's "
                  "diagnostic times): " + "; ".join(
                      f"{q} " + ", ".join(f"{p:.2f}" for p in orders)
                      for q, orders in r["convergence"].items()) + "."]
    return "\n".join(lines)


def table_bench_cowling(r):
    lines = [stamp(r["machine"]), "",
             "Seconds per SSP-RK3 step (three right-hand sides), tov-cowling scene, Wendland C6 "
             f"with {r['rows'][0]['neighbours']} neighbours, 10 metric fields interpolated.", "",
             "| N | total | SPH (neighbours, density, gradients, forces) | Hermite | ns per particle and field | con2prim | gravity sources |",
             "|---|---|---|---|---|---|---|"]
    for row in r["rows"]:
        lines.append(f"| {row['n_particles']} | {row['total']:.3f} | {row['sph']:.3f} | "
                     f"{row['hermite']:.4f} | {row['hermite_ns_per_particle_field']:.0f} | "
                     f"{row['con2prim']:.4f} | {row['sources']:.4f} |")
    return "\n".join(lines)


def table_bssn_wave(r):
    what = {"H_L2": "Hamiltonian constraint", "solution_error": "error against the exact solution"}
    lines = [stamp(r["machine"]), "",
             f"Convergence order of the {what.get(r['quantity'], r['quantity'])} between "
             "consecutive resolutions (median over the run's diagnostic times): "
             + ", ".join(f"{p['order']:.2f}" for p in r["pairs"]) + ".", "",
             "| points on x | dx | t [crossings] | H_L2 | error of alpha, gamma_ij | wall [s] |",
             "|---|---|---|---|---|---|"]
    for row in r["runs"]:
        err = row["solution_error_final"]
        lines.append(f"| {row['points']} | {row['dx']:.4g} | {row['t_final']:.0f} | "
                     f"{row['H_L2_final']:.2e} | {err:.2e} | {row['wall_s']:.0f} |")
    return "\n".join(lines)


def table_bssn_robust(r):
    lines = [stamp(r["machine"]), "", "| run | dx | t [crossings] | H_L2(t) / H_L2(0) | "
             "H_L2(t) / H_L2(t/2) | stable |", "|---|---|---|---|---|---|"]
    for row in r["runs"]:
        lines.append(f"| {row['run']} | {row['dx']:.4g} | {row['t_final']:.0f} | "
                     f"{row['hamiltonian_growth']:.3g} | {row['late_growth']:.3g} | "
                     f"{'yes' if row['stable'] else 'no'} |")
    return "\n".join(lines)


def _irr(x):
    if "M_irr_final" not in x:
        return "–"
    return (f"{x['M_irr_initial']:.5f} / {x['M_irr_final']:.5f}, "
            f"{x['M_irr_max_deviation_settled']:.1e}")


def table_bssn_puncture(r):
    rows = r.get("rows", [{"label": "unsubcycled", **r}])
    lines = ["| run | machine, date | t [M] | stable | min lapse (final) | H_L2 (r > 2 M) at 0 / end | "
             "H_L2(t) / H_L2(t/2) | ADM mass at 0 / end | M_irr at 0 / end, max \\|M_irr − M\\| "
             "after 20 M | wall [s] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for x in rows:
        m = x["machine"]
        commit = f", {m['commit']}" if "commit" in m else ""
        lines.append(f"| {x['label']} | {m['cpu']}, {m['numba_threads']} threads, {m['date']}"
                     f"{commit} | "
                     f"{x['t_final_M']:.1f} | {'yes' if x['stable'] else 'no'} | "
                     f"{x['min_lapse']:.4f} | {x['H_L2_initial']:.2e} / {x['H_L2_final']:.2e} | "
                     f"{x['late_growth']:.3f} | {x['adm_mass_initial']:.4f} / "
                     f"{x['adm_mass_final']:.4f} | {_irr(x)} | {x['wall_s']:.0f} |")
    return "\n".join(["Rows measured on different machines compare in physics, not in wall time.",
                      "", *lines])


def table_bench_bssn(r):
    s, p = r["summary"], r["puncture_mesh"]
    lines = [stamp(r["machine"]), "",
             f"Nanoseconds per interior grid point, one 64^3 level, {s['fd_order']}th-order "
             "differences, 1+log and Gamma driver with advection, Kreiss-Oliger on.", "",
             "| threads | RHS | 1st derivatives + advection | 2nd derivatives | geometry (Ricci) | "
             "evolution | dissipation | RK4 step |", "|---|---|---|---|---|---|---|---|"]
    for t, row in r["threads"].items():
        q = row["ns_per_point_pass"]
        lines.append(f"| {t} | {row['ns_per_point_rhs']:.0f} | {q['first_derivatives']:.0f} | "
                     f"{q['second_derivatives']:.0f} | {q['geometry']:.0f} | "
                     f"{q['evolution']:.0f} | {q['dissipation']:.0f} | "
                     f"{row['ns_per_point_rk4']:.0f} |")
    lines += ["", f"Compile (fresh process to the first step): {s['compile_cold_s']:.1f} s with an "
              f"empty numba cache, {s['compile_cached_s']:.1f} s cached. Memory: "
              f"{s['bytes_per_point']:.0f} bytes per grid point (state, three RK buffers, "
              "scratch). A puncture mesh of 6 levels of 32^3, octant: "
              f"{p['seconds_per_step']:.3f} s per RK4 step."]
    return "\n".join(lines)


def table_gw_teukolsky(r):
    ex, ev, st, an = r["extraction"], r["evolution"], r["strain"], r["analytic"]
    lines = [stamp(r["machine"]), "",
             f"psi4^20 of the analytic wave (no evolution) at r = {ex['radius']:g}, t = {ex['t']:g}:",
             "", "| dx | relative error | order | largest other mode / psi4^20 |", "|---|---|---|---|"]
    orders = ["–", *(f"{o:.2f}" for o in ex["order"])]
    for dx, e, o, k in zip(ex["dx"], ex["relative_error"], orders, ex["other_modes"], strict=True):
        lines.append(f"| {dx:g} | {e:.2e} | {o} | {k:.1e} |")
    lines += ["", "Sphere resolution on the finest mesh (n_phi = 2 n_theta), change of psi4^20 "
              "against n_theta = 24: " + ", ".join(
                  f"{n}: {c:.1e}" for n, c in zip(ex["sphere_n_theta"], ex["sphere_change"],
                                                  strict=True))
              + " (Gauss-Legendre nodes are exact for the band-limited field; what is left is the "
              "interpolant's own high-l content, far below the mesh's error)."]
    lines += ["", "Evolved (BSSN, RK4, 1+log, zero shift), psi4^20 against the linearised solution "
              "over the whole record, per extraction radius:", "",
              "| dx | r | max error / peak | amplitude error | time shift [M] | wall [s] |",
              "|---|---|---|---|---|---|"]
    for run in ev["runs"]:
        for p in run["radii"]:
            lines.append(f"| {run['dx']:.3g} | {p['radius']:g} | {p['relative_error']:.2e} | "
                         f"{p['amplitude_error']:+.2e} | {p['time_shift']:+.1e} | "
                         f"{run['wall_s']:.0f} |")
    lines += ["", "Convergence order of the largest error between consecutive runs: "
              + ", ".join(f"{o:.2f}" for o in ev["order"]) + ".",
              f"Strain (`sphincs-analyze gw`, Nakano, omega0 = {st['omega0']:.3g}/M) of the finest "
              f"run against r h^20 = sqrt(6 pi/5) F^(4)(u): {st['relative_error']:.2e} of the peak "
              f"for u in [{st['window'][0]:.2f}, {st['window'][1]:.2f}] (omega0 +-30 %: "
              f"{st['omega0_error']:.1e}; spread between radii {st['extrapolation_error']:.1e}).",
              f"Fixed-frequency integration of the analytic chirp (omega 0.1 -> 0.15, omega0 = "
              f"0.05): {an['chirp_ffi_error']:.1e}; quadrupole formula of a circular binary: "
              f"amplitude {an['binary_amplitude_error']:.1e}, frequency 2 Omega to "
              f"{an['binary_frequency_error']:.1e}."]
    return "\n".join(lines)


def table_bns_lorene_reference(r):
    lines = [f"LORENE {r['lorene_version']}; {r['what']}; {r['units']}.", "",
             "| separation [km] | LORENE points | Ω [rad/s] | M_ADM [Msun] | J [G Msun²/c] | "
             "virial error | coal wall time [s] |", "|---|---|---|---|---|---|---|"]
    for c in sorted(r["cases"], key=lambda c: (c["separation_km"], c["resolution"])):
        nr, nt, nph = {9: (9, 7, 4), 17: (17, 13, 12)}.get(c["resolution"], (c["resolution"],) * 3)
        lines.append(f"| {c['separation_km']} | {nr}×{nt}×{nph} | {c['omega_rad_s']:.2f} | "
                     f"{c['M_ADM']:.6f} | {c['J']:.5f} | {c['virial_error']:.1e} | "
                     f"{c['wall_seconds']:.0f} |")
    return "\n".join(lines)


def table_bench_coupled(r):
    lines = [stamp(r["machine"]), "",
             "Seconds per SSP-RK3 step (three stages), tov-dynamic scene (2 levels, octant, "
             f"outer boundary 20), Wendland C6 with {r['rows'][0]['neighbours']} neighbours.", "",
             "| N | points per level | total | SPH | Hermite (metric, d_t metric) | con2prim | "
             "sources | LRE-MOOD | BSSN RHS | other (BSSN update, ghosts, constraints) | dt |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in r["rows"]:
        lines.append(f"| {row['n_particles']} | {row['mesh']['points_per_level']} | "
                     f"{row['seconds_per_step']:.3f} | {row['sph']:.3f} | "
                     f"{row['hermite']:.3f} | {row['con2prim']:.4f} | {row['sources']:.4f} | "
                     f"{row['lre_mood']:.3f} | {row['bssn_rhs']:.4f} | {row['other']:.3f} | "
                     f"{row['dt']:.3f} |")
    return "\n".join(lines)


def table_bench_bns(r):
    m = r["rows"][0]["mesh"]
    parts = list(r["rows"][0]["parts"])
    lines = [stamp(r["machine"]), "",
             f"Seconds per coupled SSP-RK3 step, two TOV particle stars (K = 123.719, Gamma = 2, "
             f"M_b = 1.625; {r['rows'][0]['n_particles']} particles in all, 100 neighbours) 45 km "
             f"apart, {m['levels']} levels of {m['points_per_level']}^3 in {m['symmetry']} "
             f"symmetry, finest half-width {m['finest_half_width']:g} M, outer boundary "
             f"{m['outer_boundary']:g} M; dt = {r['rows'][-1]['dt']:.4g} M, "
             f"{r['rows'][-1]['steps_10ms']:.0f} steps for 10 ms; the first row is the "
             f"baseline; speed-ups are given for the rows measured in the same run as it. Levels subcycled: "
             f"how many coarse levels step on their own (bssn.subcycling; their figures are means over "
             f"one whole step of the coarsest level). Diagnostics: how often the run makes a row "
             f"of them (constraint norms included), and whether the figures are means or medians "
             f"over the timed steps.", "",
             "| row | commit | diagnostics | levels subcycled | s/step | h for 10 ms | speed-up | "
             + " | ".join(parts) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(parts)]
    base = r["rows"][0]["seconds_per_step"]
    for row in r["rows"]:
        every = row.get("diagnostics_every")
        cadence = (f"every {every:g} M" if every else "every step") + ", " + row.get(
            "statistic", "median")
        lines.append(f"| {row['label']} | {row['commit']} | {cadence} | "
                     f"{row.get('levels_subcycled', 0)} | "
                     f"{row['seconds_per_step']:.2f} | {row['projected_hours_10ms']:.1f} | "
                     + (f"{base / row['seconds_per_step']:.2f}"
                        if row.get("run") and row.get("run") == r["rows"][0].get("run")
                        else "–") + " | "
                     + " | ".join(f"{row['parts'][k]:.2f}" for k in parts) + " |")
    return "\n".join(lines)


def _num(x, fmt):
    return "–" if x is None else format(x, fmt)


def table_tov_collapse(r):
    lines = [stamp(r["machine"]), "", f"{r['problem']}.", "",
             "| N | t_end [ms] | first horizon [ms] | test particles from [ms] | M_AH (error "
             "against M_ADM) | M_AH change, last 10 M | χ_AH | "
             "baryons swallowed / outside | r·max|ψ4_2m| | H_L2 max | wall [s] (pieces) | "
             "run's commit (last piece) |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for w in r["rows"]:
        err = None if w["M_AH_error"] is None else 100 * w["M_AH_error"]
        lines.append(f"| {w['n_particles']} | {w['t_end_ms']:.4f} | {_num(w['t_horizon_ms'], '.4f')} | "
                     f"{_num(w.get('t_tail_ms'), '.4f')} | "
                     f"{_num(w['M_AH'], '.4f')} ({_num(err, '+.2f')} %) | "
                     f"{_num(w.get('M_AH_change_10M'), '+.1e')} | {_num(w['chi_AH'], '.1e')} | "
                     f"{w['swallowed']:.4f} / {w['baryon_outside']:.4f} | "
                     f"{w['psi4_l2_max_r_psi4']:.1e} | {_num(w['H_L2_max'], '.1e')} | "
                     f"{w['wall_s']:.0f} ({w['pieces']}) | {(w.get('run_commit') or '–')[:7]} |")
    return "\n".join(lines)


def table_tov_migration(r):
    w = r["rows"][0]
    return "\n".join([stamp(r["machine"]), "", f"{r['problem']}.", "",
                      "| t_end [ms] | ρ_c: initial, lowest (at) | ρ_c over the last ms: mean / "
                      "stable star | max speed (talk 0.5 c) | off the mesh (most) | swallowed | "
                      "wall [s] (pieces) |", "|---|---|---|---|---|---|---|",
                      f"| {w['t_end_ms']:.3f} | {w['rho_c_initial']:.3e}, {w['rho_c_min']:.3e} "
                      f"({w['t_rho_c_min_ms']:.2f} ms) | {w['rho_c_late_mean']:.3e} / "
                      f"{w['rho_c_stable']:.3e} | {w['v_max']:.3f} c | "
                      f"{w['particles_off_mesh_max']} | {w['swallowed']:.3g} | "
                      f"{w['wall_s']:.0f} ({w['pieces']}) |"])


TABLES = {"bench_tov": table_bench_tov, "bench_apm": table_bench_apm, "shocktube": table_shocktube,
          "bench_sph": table_bench_sph,
          "tov-cowling": functools.partial(table_star_modes, reference="Cowling"),
          "tov-dynamic": functools.partial(table_star_modes, reference="full-GR"),
          "tov-dynamic-subcycled": functools.partial(table_star_modes, reference="full-GR"),
          "bench_cowling": table_bench_cowling, "bssn-gauge-wave": table_bssn_wave,
          "bssn-linear-wave": table_bssn_wave, "bssn-robust": table_bssn_robust,
          "bssn-puncture": table_bssn_puncture, "bench_bssn": table_bench_bssn,
          "gw-teukolsky": table_gw_teukolsky, "bns-lorene-reference": table_bns_lorene_reference,
          "bench_coupled": table_bench_coupled, "bench_bns": table_bench_bns,
          "tov-collapse": table_tov_collapse, "tov-migration": table_tov_migration}


def _render(name, render, results):
    path = Path(results) / f"{name}.json"
    if not path.exists():
        return None
    data = json.loads(path.read_text())
    if name == "bench_sph":
        one = Path(results) / "bench_sph_1thread.json"
        return render(data, json.loads(one.read_text()) if one.exists() else None)
    return render(data)


def main(readme, results):
    text = Path(readme).read_text()
    for name, render in TABLES.items():
        body = _render(name, render, results)
        if body is None:
            continue
        pattern = re.compile(rf"(<!-- BEGIN {name} -->\n).*?(\n<!-- END {name} -->)", re.S)
        if not pattern.search(text):
            sys.exit(f"{readme} has no '<!-- BEGIN {name} -->' marker")
        text = pattern.sub(lambda m, body=body: m.group(1) + body + m.group(2), text)
    Path(readme).write_text(text)
    print(f"updated {readme}")


if __name__ == "__main__":
    main(*sys.argv[1:])
