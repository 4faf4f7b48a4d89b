"""What a collapse run ends with (issue 18): the black hole against the star it came from.

From a coupled run's directory: the star's ADM mass (star.h5), the horizon record (group
"horizons"), the swallowed account (group "swallowed" and the rows), the mesh's minimum lapse
against time, the l = 2 content of psi4 (group "psi4"; spherical collapse radiates nothing, so
what is there is numerical), the Hamiltonian constraint, and the baryon number still outside
the last horizon in the final state, when the tail of test particles began
(stages.evolve.geodesic_particles) and how much M_AH still changed over the last 10 M.
Physics fixes the end: M_AH -> M_ADM, chi -> 0, nothing left outside (REFERENCES.md,
"Collapse and black holes"). Slices of the particles in
|z| < 0.1 R_iso coloured by density, with the horizon's mean radius where one was found near
that time, make the figure.
"""

from pathlib import Path

import numpy as np

from stages.analyze.horizons import horizon_near, horizons_report, read_horizon_record
from stages.errors import UserInputError
from stages.io.particle_file import read_particles
from stages.io.star_file import read_star
from stages.io.timeseries import has_group, read_timeseries
from stages.physics import units


def collapse_report(run_dir):
    run = Path(run_dir)
    diag = run / "diagnostics.nc"
    if not (diag.exists() and (run / "star.h5").exists()):
        raise UserInputError(f"{run_dir} is not the directory of a coupled run (it needs "
                             f"diagnostics.nc and star.h5)")
    tov = read_star(run / "star.h5")["tov"]
    ds = read_timeseries(diag)
    t = ds["time"].values
    x, nu, t_end = _final_particles(run)
    rep = {"run": str(run), "M_ADM": float(tov["M"]), "M_b": float(tov["M_b"]),
           "t_end": t_end, "t_end_ms": float(units.code_to_ms(t_end)),
           "run_commit": ds.attrs.get("git_commit", "unknown")}  # of the last piece
    lapse = ds["min_lapse_mesh"].values
    rep["lapse"] = {"time": t.tolist(), "min_lapse_mesh": lapse.tolist()}
    rep["min_lapse_final"] = float(lapse[-1])
    nu0 = float(ds["baryon_number"].values[0] + _swallowed(ds, 0))
    rep["baryon_initial"] = nu0
    # the account itself, not its last row: particles also leave between rows
    gone = read_timeseries(diag, "swallowed") if has_group(diag, "swallowed") else None
    rep["swallowed"] = float(gone["baryon_number"].values.sum()) if gone is not None else 0.0
    rep["swallowed_particles"] = gone.sizes["particle"] if gone is not None else 0
    if "H_L2" in ds:
        rep["H_L2_final"] = float(ds["H_L2"].values[-1])
        rep["H_L2_max"] = float(np.nanmax(ds["H_L2"].values))
    horizon = horizons_report(run) if has_group(diag, "horizons") else None
    if horizon is not None and horizon["found"]:
        rep |= {"t_horizon": horizon["first_found_time"],
                "t_horizon_ms": float(units.code_to_ms(horizon["first_found_time"])),
                "M_AH": horizon["M_irr"], "chi_AH": horizon["chi"],
                "chi_flat_AH": horizon["chi_flat"],
                "M_christodoulou": horizon["M_christodoulou"],
                "horizon_time": horizon["time"], "horizon_radius": horizon["radius_mean"],
                "M_AH_error": horizon["M_irr"] / tov["M"] - 1.0}
        s = horizon["series"]
        rep["horizons"] = {k: s[k] for k in ("time", "found", "M_irr", "chi", "radius_mean")}
        rep["M_AH_change_10M"] = _settling(s, 10.0)
    else:
        rep |= {"t_horizon": None, "t_horizon_ms": None, "M_AH": None, "chi_AH": None}
    tail = ds["geodesic_particles"].values > 0 if "geodesic_particles" in ds else np.zeros(0)
    rep["t_tail"] = float(t[tail][0]) if tail.any() else None  # test particles from here on
    rep["t_tail_ms"] = float(units.code_to_ms(rep["t_tail"])) if tail.any() else None
    rep["particles_live"] = len(nu)
    rep["baryon_live"] = float(nu.sum())
    rep["baryon_account_error"] = (rep["baryon_live"] + rep["swallowed"]) / nu0 - 1.0
    if rep.get("horizon_radius") is not None:
        centre = np.array(horizon["centre"])
        outside = np.linalg.norm(x - centre, axis=1) > horizon["radius_max"]
        rep["baryon_outside"] = float(nu[outside].sum())
        rep["baryon_outside_fraction"] = rep["baryon_outside"] / nu0
    else:
        rep["baryon_outside"] = rep["baryon_live"]
        rep["baryon_outside_fraction"] = rep["baryon_live"] / nu0
    if has_group(diag, "psi4"):
        rep["psi4_l2"] = _psi4_l2(read_timeseries(diag, "psi4"))
    return rep


def _settling(series, span):
    """M_irr of the last find less that of the last find at least `span` earlier (None when
    the horizon is younger): how far the hole still is from its end state."""
    t = np.array(series["time"], dtype=float)
    found = np.array(series["found"], dtype=float) > 0.5
    m = np.array([np.nan if v is None else v for v in series["M_irr"]], dtype=float)
    t, m = t[found], m[found]
    earlier = t <= t[-1] - span
    return float(m[-1] - m[earlier][-1]) if earlier.any() else None


def _swallowed(ds, i):
    return ds["swallowed_baryon_number"].values[i] if "swallowed_baryon_number" in ds else 0.0


def _final_particles(run):
    """(positions, baryon numbers, time) of the run's last state, its checkpoint."""
    arrays, _, _, attrs = read_particles(run / "checkpoint.h5", kinds=("checkpoint",))
    return arrays["position"], arrays["baryon_number"], float(attrs["time"])


def _psi4_l2(ds):
    """max_t |r psi4^{2m}| over m at each radius: what the collapse radiated in l = 2."""
    l = ds["l"].values
    amp = np.hypot(ds["psi4_re"].values, ds["psi4_im"].values)[:, :, l == 2]
    radii = ds["radius"].values
    peak = (amp.max(axis=(0, 2)) * radii).tolist()
    return {"radius": radii.tolist(), "max_r_psi4": peak}


def _panels(snaps, hz, n_panels):
    """The snapshots to show: evenly spaced, or, once a horizon was found, the first, the one
    nearest the first find, the last that still holds particles and the last."""
    even = [snaps[i] for i in np.unique(np.linspace(0, len(snaps) - 1, n_panels).astype(int))]
    if hz is None or not (hz["found"].values > 0.5).any() or n_panels != 4:
        return even
    t_first = float(hz["time"].values[hz["found"].values > 0.5][0])
    times, counts = [], []
    for snap in snaps:
        arrays, _, _, attrs = read_particles(snap, kinds=("snapshot",))
        times.append(float(attrs["time"]))
        counts.append(len(arrays["position"]))
    held = [i for i, c in enumerate(counts) if c > 0]
    near = int(np.argmin(np.abs(np.array(times) - t_first)))
    picks = sorted({0, near, held[-1] if held else 0, len(snaps) - 1})
    return [snaps[i] for i in picks]


def plot_collapse(run_dir, path, n_panels=4):
    """Particles in |z| < 0.1 R_iso at n_panels snapshot times (_panels), coloured by log10
    density, with the horizon's mean coordinate radius drawn where one was found within 2 M."""
    from stages.analyze.plots import plt
    from stages.io.figures import save_figure

    run = Path(run_dir)
    snaps = sorted(run.glob("snap_*.h5"))
    if not snaps:
        raise UserInputError(f"{run_dir} holds no snapshots")
    R = read_star(run / "star.h5")["tov"]["R_iso"]
    hz = read_horizon_record(run)
    picks = _panels(snaps, hz, n_panels)
    fig, axes = plt.subplots(1, len(picks), figsize=(3.6 * len(picks), 3.6), squeeze=False)
    for ax, snap in zip(axes[0], picks, strict=True):
        arrays, _, _, attrs = read_particles(snap, kinds=("snapshot",))
        x, rho = arrays["position"], arrays["density"]
        cut = np.abs(x[:, 2]) < 0.1 * R
        fluid = cut & (rho > 0.0)  # the tail's test particles carry no density: black
        sc = ax.scatter(x[fluid, 0], x[fluid, 1], c=np.log10(rho[fluid]), s=4, cmap="viridis")
        ax.scatter(x[cut & ~fluid, 0], x[cut & ~fluid, 1], s=4, color="black")
        t = float(attrs["time"])
        found = horizon_near(hz, t)
        if found is not None:
            ax.add_patch(plt.Circle((0, 0), found[1], fill=False, color="red", lw=1.5))
        ax.set_aspect("equal")
        ax.set_xlim(-1.2 * R, 1.2 * R)
        ax.set_ylim(-1.2 * R, 1.2 * R)
        ax.set_title(f"t = {t:.1f} M = {units.code_to_ms(t):.3f} ms, {len(x)} particles", fontsize=8)
        ax.set_xlabel("x [M_sun]")
        if fluid.any():
            fig.colorbar(sc, ax=ax, label="log10 rho", shrink=0.8)
    axes[0][0].set_ylabel("y [M_sun]")
    fig.suptitle(f"{run.name}: |z| < 0.1 R_iso, horizon (red) where found, test particles of "
                 f"the tail black")
    fig.tight_layout()
    save_figure(fig, path)
