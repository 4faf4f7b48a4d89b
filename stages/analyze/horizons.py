"""The apparent-horizon record of a run (diagnostics.nc, group "horizons"): the last find and the
time series, with a figure of the irreducible mass, the spins and the radius against time."""

from pathlib import Path

import numpy as np

from stages.errors import UserInputError
from stages.io.timeseries import has_group, read_timeseries
from stages.spacetime.horizon import GROUP, RECORD_KEYS


def horizons_report(run_dir):
    """{"time", "found", "area", "M_irr", "chi", "chi_flat", "J", "M_christodoulou", "centre",
    "radius_mean", ..., "residual"} of the last find (the last successful one if any), the
    time of the first, the number of finds and failures, and "series": every row."""
    path = Path(run_dir) / "diagnostics.nc"
    if not path.exists():
        raise UserInputError(f"{run_dir} holds no diagnostics.nc; is it a run directory?")
    if not has_group(path, GROUP):
        raise UserInputError(f"{path} holds no horizon finds; give the scene a [horizons] table")
    ds = read_timeseries(path, GROUP)
    t = ds["time"].values
    found = ds["found"].values > 0.5
    pick = int(np.nonzero(found)[0][-1]) if found.any() else len(t) - 1
    last = {k: float(ds[k].values[pick]) for k in RECORD_KEYS
            if not k.startswith("centre")}
    last["found"] = bool(found[pick])
    last["centre"] = [float(ds[f"centre_{a}"].values[pick]) for a in "xyz"]
    series = {k: [float(v) for v in ds[k].values] for k in RECORD_KEYS}
    return {"run": str(run_dir), "time": float(t[pick]), **last,
            "first_found_time": float(t[found][0]) if found.any() else None,
            "finds": int(found.sum()), "failures": int((~found).sum()),
            "series": {"time": [float(v) for v in t], **series}}


def horizon_near(record, t, window=2.0):
    """(centre (3,), mean coordinate radius) of the last horizon found within `window` of time
    t in a run's horizon record (the group read by read_timeseries), or None."""
    if record is None:
        return None
    near = (np.abs(record["time"].values - t) <= window) & (record["found"].values > 0.5)
    if not near.any():
        return None
    i = int(np.flatnonzero(near)[-1])
    centre = np.array([float(record[f"centre_{a}"].values[i]) for a in "xyz"])
    return centre, float(record["radius_mean"].values[i])


def read_horizon_record(run_dir):
    """The run's horizon record (diagnostics.nc, group "horizons"), or None without one."""
    path = Path(run_dir) / "diagnostics.nc"
    return read_timeseries(path, GROUP) if path.exists() and has_group(path, GROUP) else None


def plot_horizons(report, path):
    from stages.analyze.plots import plt
    from stages.io.figures import save_figure

    s = report["series"]
    t = np.array(s["time"])
    ok = np.array(s["found"]) > 0.5
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    axes[0].plot(t[ok], np.array(s["M_irr"])[ok], "o-", ms=3, label="M_irr")
    axes[0].plot(t[ok], np.array(s["M_christodoulou"])[ok], "s--", ms=3, label="M_Christodoulou")
    axes[0].set_ylabel("mass [M_sun]")
    axes[1].plot(t[ok], np.array(s["chi"])[ok], "o-", ms=3, label="chi (circumferences)")
    axes[1].plot(t[ok], np.array(s["chi_flat"])[ok], "s--", ms=3, label="chi (flat vector)")
    axes[1].set_ylabel("dimensionless spin")
    for k, style in (("radius_mean", "-"), ("radius_min", ":"), ("radius_max", ":")):
        axes[2].plot(t[ok], np.array(s[k])[ok], style, label=k.replace("_", " "))
    axes[2].set_ylabel("coordinate radius [M_sun]")
    for ax in axes:
        ax.set_xlabel("t [M_sun]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(f"apparent horizons of {report['run']}: {report['finds']} found, "
                 f"{report['failures']} not")
    fig.tight_layout()
    save_figure(fig, path)
