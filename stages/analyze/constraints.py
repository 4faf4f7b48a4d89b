"""Constraint histories of metric runs, their stability and their convergence with resolution.

One run: the norms of the Hamiltonian (H), momentum (M) and Gamma (G = Gt - Gd) constraints
against time from diagnostics.nc, with
  hamiltonian_growth = H_L2(t_final) / H_L2(0),
  late_growth        = H_L2(t_final) / H_L2(t_final / 2)   (a settled run keeps this near 1),
  stable             = the run reached the scene's t_end, every recorded value is finite, the
                       lapse stayed positive and late_growth < 3: growth linear in time gives
                       exactly 2 (a weakly hyperbolic gauge driven by noise), an exponentially
                       growing mode far more by the end of a run; a settling gauge gives ~1.
Several runs of one scene at resolutions dx_a > dx_b: at every diagnostic time of the coarser
run (the finer run interpolated to it) the order p = ln(q_a / q_b) / ln(dx_a / dx_b) of a
quantity that vanishes in the continuum (H_L2, M_L2, the error against an exact solution);
each pair reports the median of p over t > 0, and `convergence_order` is that of the finest
pair.
"""

import math
import tomllib
from pathlib import Path

import numpy as np

from stages.errors import UserInputError
from stages.io.timeseries import read_timeseries
from stages.spacetime.mesh import MeshLayout

QUANTITIES = ("H_L2", "M_L2", "G_L2", "solution_error")


def load_run(run_dir):
    """(scene dict, diagnostics dataset) of a metric run, or one sentence why not."""
    run = Path(run_dir)
    diag, scene_file = run / "diagnostics.nc", run / "scene.toml"
    if not diag.exists() or not scene_file.exists():
        raise UserInputError(f"{run_dir} holds no diagnostics.nc and scene.toml; is it a "
                             f"sphincs-evolve run directory?")
    try:
        scene = tomllib.loads(scene_file.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        raise UserInputError(f"{run_dir}/scene.toml is damaged") from None
    ds = read_timeseries(diag)
    if "H_L2" not in ds:
        raise UserInputError(f"{run_dir} recorded no constraints; it is not a bssn run")
    return scene, ds


def finest_dx(scene):
    return MeshLayout.from_scene(scene["grid"]).dx(scene["grid"]["levels"] - 1)


def run_report(run_dir):
    scene, ds = load_run(run_dir)
    t = ds["time"].values
    H = ds["H_L2"].values
    t_end = float(scene["scene"]["t_end"])
    half = int(np.searchsorted(t, 0.5 * t[-1]))
    # a particle run's row holds the state at the start of its step of length dt; a vacuum
    # run closes the series with the final state's row (dt = 0)
    t_reached = t[-1] + (float(ds["dt"].values[-1]) if "dt" in ds else 0.0)
    values = np.concatenate([ds[k].values for k in ds.data_vars])
    rep = {"run": str(run_dir), "scene": scene["scene"]["name"],
           "data": scene.get("vacuum", {}).get("data"), "dx_finest": finest_dx(scene),
           "t_final": float(t[-1]), "t_end": t_end, "steps": int(ds["step"].values[-1]),
           "reached_end": bool(t_reached >= t_end * (1 - 1e-9)),
           "finite": bool(np.all(np.isfinite(values))),
           "H_L2_initial": float(H[0]), "H_L2_final": float(H[-1]), "H_L2_max": float(H.max()),
           "hamiltonian_growth": float(H[-1] / H[0]) if H[0] > 0 else math.inf,
           "late_growth": float(H[-1] / H[half]) if H[half] > 0 else math.inf,
           "M_L2_final": float(ds["M_L2"].values[-1]), "G_L2_final": float(ds["G_L2"].values[-1]),
           "min_lapse_final": float(ds["min_lapse"].values[-1]),
           "min_lapse_min": float(ds["min_lapse"].values.min())}
    for key in ("adm_mass", "solution_error"):
        if key in ds:
            rep[f"{key}_initial"] = float(ds[key].values[0])
            rep[f"{key}_final"] = float(ds[key].values[-1])
    rep["stable"] = bool(rep["reached_end"] and rep["finite"] and rep["min_lapse_min"] > 0
                         and rep["late_growth"] < 3.0)
    return rep, ds


def convergence(runs, quantity):
    """Orders of `quantity` between consecutive resolutions: runs is [(report, dataset)]."""
    runs = sorted(runs, key=lambda r: -r[0]["dx_finest"])
    if len({r[0]["scene"] for r in runs}) > 1:
        raise UserInputError("convergence needs runs of one scene at several resolutions, not "
                             + ", ".join(sorted({r[0]["scene"] for r in runs})))
    if any(quantity not in ds for _, ds in runs):
        raise UserInputError(f"not every run recorded {quantity}")
    pairs = []
    for (ra, da), (rb, db) in zip(runs, runs[1:], strict=False):
        ratio = ra["dx_finest"] / rb["dx_finest"]
        if not ratio > 1.0 + 1e-9:
            raise UserInputError(f"{ra['run']} and {rb['run']} have the same resolution")
        t = da["time"].values
        keep = (t > 0) & (t <= db["time"].values[-1])
        qa = da[quantity].values[keep]
        qb = np.interp(t[keep], db["time"].values, db[quantity].values)
        ok = (qa > 0) & (qb > 0)
        if not ok.any():
            raise UserInputError(f"{ra['run']} and {rb['run']} share no time with {quantity} > 0")
        p = np.log(qa[ok] / qb[ok]) / math.log(ratio)
        pairs.append({"dx": [ra["dx_finest"], rb["dx_finest"]], "order": float(np.median(p)),
                      "order_final": float(p[-1]), "order_min": float(p.min()),
                      "order_max": float(p.max())})
    return {"quantity": quantity, "pairs": pairs, "convergence_order": pairs[-1]["order"]}


def constraints_report(run_dirs, quantity="H_L2"):
    runs = [run_report(d) for d in run_dirs]
    out = {"runs": [r for r, _ in runs]}
    if len(runs) > 1:
        out["convergence"] = {q: convergence(runs, q) for q in QUANTITIES
                              if all(q in ds for _, ds in runs)}
        if quantity not in out["convergence"]:
            raise UserInputError(f"not every run recorded {quantity}")
        out["convergence_order"] = out["convergence"][quantity]["convergence_order"]
    return out, [ds for _, ds in runs]


def plot_constraints(report, datasets, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stages.io.figures import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for rep, ds in zip(report["runs"], datasets, strict=True):
        label = f"dx = {rep['dx_finest']:.4g}"
        t = ds["time"].values
        axes[0].semilogy(t, ds["H_L2"].values, label=f"H, {label}")
        axes[0].semilogy(t, ds["M_L2"].values, "--", label=f"M, {label}")
        second = "solution_error" if "solution_error" in ds else "min_lapse"
        axes[1].plot(t, ds[second].values, label=label)
        axes[1].set_ylabel("error of alpha, gamma_ij" if second == "solution_error" else
                           "minimum lapse")
    if "solution_error" in datasets[0]:
        axes[1].set_yscale("log")
    axes[0].set_ylabel("L2 norm")
    for ax in axes:
        ax.set_xlabel("t [M_sun]")
        ax.legend(fontsize=7)
    fig.suptitle(report["runs"][0]["scene"])
    save_figure(fig, path)
    plt.close(fig)
