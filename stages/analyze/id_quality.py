"""How well particles reproduce their star (the `sphincs-analyze id` report).

The star is an APM target (stages.initial_data.apm module doc): a TOV star
(tov.StarTarget) or one star of a LORENE binary. Radii are scaled radii s = r / R_s, R_s the
surface radius in the particle's direction (R_iso for a TOV star). All errors are fractions,
not percent:
  * relative density error |N*_SPH / N*_target - 1|: median, 90th and 99th percentile,
    separately for the interior (s < 0.9) and the outer shell;
  * enclosed baryon number: max over s of |sum_{s_a < s} nu_a - M_b(<s)| / M_b;
  * surface: how far particles stand beyond R_s in units of their smoothing length.
"""

import numpy as np

INTERIOR = 0.9


def _percentiles(x):
    if x.size == 0:
        return {"median": None, "p90": None, "p99": None}
    med, p90, p99 = np.percentile(x, [50, 90, 99])
    return {"median": float(med), "p90": float(p90), "p99": float(p99)}


def particle_quality(target, particles):
    """The report as a dict (see the module docstring); particle positions star-centred."""
    pos = particles["position"]
    nu = particles["baryon_number"]
    h = particles["smoothing_length"]
    r = np.linalg.norm(pos, axis=1)
    s = target.scaled_radius(pos)
    tgt = target.density(pos)
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.abs(particles["N_star"] / tgt - 1.0)
        overshoot = np.where(s > 0, (r - r / s) / h, -np.inf)
    inner = s < INTERIOR
    shell = ~inner & np.isfinite(err)
    order = np.argsort(s)
    enclosed = np.cumsum(nu[order]) - target.M_b * target.scaled_fraction(s[order])
    report = {
        "n_particles": int(r.size),
        "interior": _percentiles(err[inner]),
        "shell": _percentiles(err[shell]),
        "enclosed_baryon_error": float(np.max(np.abs(enclosed)) / target.M_b),
        "total_baryon_error": float(abs(nu.sum() / target.M_b - 1.0)),
        "nu_ratio": float(nu.max() / nu.min()),
        "max_overshoot_in_h": float(overshoot.max()),
        "beyond_surface_by_more_than_h": int(np.count_nonzero(overshoot > 1.0)),
        "outermost_radius_over_surface": float(s.max()),
        "neighbour_median_h_over_R": float(np.median(h) / target.R),
    }
    if "surface" in particles:
        report["surface_particles"] = int(np.count_nonzero(particles["surface"]))
    ok = inner & (particles["surface"] == 0) if "surface" in particles else inner
    for q, ideal in (("Q1", 1.0), ("Q2", 0.0), ("Q3", 0.0), ("div_r", 3.0)):
        if q in particles:
            report.setdefault("indicators_interior", {})[q] = _percentiles(np.abs(particles[q][ok] - ideal))
    return report
