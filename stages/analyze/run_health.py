"""How well a run kept what the physics conserves and bounds, from its diagnostics time series.

Drifts are maxima over the run of |q(t)/q(0) - 1|; counters are totals. Quantities a scene did
not record are left out. An oscillating star's central density also gets its secular part: the
mean of rho_c(t)/rho_c(0) - 1 over the run and the change over the run of a straight line
fitted to it (an oscillation over many periods barely tilts the line; a drift does).
"""

import numpy as np

from stages.particles.indicators import quality_indicators, surface_flags
from stages.particles.neighbours import neighbour_lists
from stages.particles.tree import build_tree
from stages.physics.kernels import kernel_id


def _drift(x):
    return float(np.max(np.abs(x / x[0] - 1.0))) if x[0] != 0 else float(np.max(np.abs(x - x[0])))


def run_health(ds):
    """dict of figures from a diagnostics dataset (xarray, coordinate time)."""
    t = ds["time"].values
    out = {"steps": int(ds.sizes["time"]), "t_end": float(t[-1]) if len(t) else 0.0}
    if "total_energy" in ds:
        out["energy_drift"] = _drift(ds["total_energy"].values)
    if "baryon_number" in ds:
        out["baryon_number_drift"] = _drift(ds["baryon_number"].values)
    for k in ("con2prim_failed", "con2prim_floored"):
        if k in ds:
            out[k] = int(np.sum(ds[k].values))
    if "central_density" in ds:
        rc = ds["central_density"].values
        out["max_central_density_change"] = _drift(rc)
        out["final_central_density_change"] = float(rc[-1] / rc[0] - 1.0)
        out["mean_central_density_change"] = float(np.mean(rc / rc[0] - 1.0))
        if len(t) > 2 and t[-1] > t[0]:
            slope = np.polyfit(t - t[0], rc / rc[0], 1)[0]
            out["central_density_trend"] = float(slope * (t[-1] - t[0]))
    if "max_radius" in ds:
        r = ds["max_radius"].values
        out["max_radius_growth"] = float(r.max() / r[0] - 1.0)
        out["radius_999_growth"] = float(ds["radius_999"].values.max() / ds["radius_999"].values[0] - 1.0)
    for k, f in (("min_lapse", np.min), ("max_lorentz_factor", np.max), ("min_density", np.min),
                 ("min_pressure", np.min)):
        if k in ds:
            out[k] = float(f(ds[k].values))
    finite = all(np.all(np.isfinite(ds[k].values)) for k in ds.data_vars)
    out["finite"] = bool(finite)
    return out


def surface_health(first, last, radius, kernel="wendland_c6"):
    """How the surface layer (particles flagged by the div r detector, METHOD.md 8) fared between
    two snapshots (dicts of arrays): counts, their radii, and the particles beyond 1.1 radius."""
    out = {}
    for name, snap in (("initial", first), ("final", last)):
        r = np.linalg.norm(snap["position"], axis=1)
        flag = (snap["surface"] if "surface" in snap else _surface(snap, kernel)).astype(bool)
        out[f"surface_particles_{name}"] = int(flag.sum())
        out[f"surface_median_radius_{name}"] = float(np.median(r[flag])) if flag.any() else 0.0
        out[f"outside_1p1R_{name}"] = int(np.count_nonzero(r > 1.1 * radius))
        out[f"min_density_{name}"] = float(snap["density"].min())
    return out


def _surface(snap, kernel="wendland_c6"):
    """Surface flags from a snapshot's positions, smoothing lengths and densities."""
    x, h = snap["position"], snap["smoothing_length"]
    tree = build_tree(x)
    off, idx = neighbour_lists(x, h, tree, mode="gather")
    vol = snap["baryon_number"] / snap["N_star"]
    return surface_flags(quality_indicators(x, vol, h, off, idx, kernel_id(kernel))[3])
