"""The gravitational-wave validation on analytic data (`make -C pipelines gw-teukolsky`): one
JSON object of errors on stdout and in results/gw-teukolsky.json.

    python scripts/gw_teukolsky.py RESULT RUN_DIR... (coarse to fine; RUN_DIR.wall holds the
                                                     wall time in seconds, GNU time -f %e)

1. extraction: psi4^{20} of the analytic Teukolsky wave set on meshes of three spacings (no
   evolution) against the linearised psi4 (stages.spacetime.teukolsky.psi4_reference):
   relative error, convergence order, leakage into the other modes;
2. evolution: the runs' recorded psi4^{20} at each radius against the same solution: largest
   error relative to the peak, amplitude error (peak ratio - 1), time shift (phase), orders;
3. strain: `sphincs-analyze gw` (fixed-frequency integration, Nakano extrapolation) of the
   finest run against r h^{20} -> sqrt(6 pi/5) F''''(t - r) (GW.md C.5), away from the ends;
4. the analytic chirp (FFI) and the rigidly rotating binary (quadrupole formula).
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from machine import machine_info, write_json_atomic  # noqa: E402

from stages.analyze import waveform as wf  # noqa: E402
from stages.analyze.gw_signals import binary_strain, chirp  # noqa: E402
from stages.io.scene import load_scene  # noqa: E402
from stages.physics.harmonics import modes_list, sylm  # noqa: E402
from stages.spacetime import teukolsky  # noqa: E402
from stages.spacetime.mesh import MeshLayout  # noqa: E402
from stages.spacetime.psi4 import Extraction  # noqa: E402
from stages.spacetime.vacuum_data import bssn_at  # noqa: E402

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "gw-teukolsky.toml"
I20 = modes_list(4).index((2, 0))
Y20 = float(sylm(-2, 2, 0, np.pi / 2, 0.0).real)


def reference_20(t, r, a, w):
    """psi4^{20}(t, r) of the linearised wave: psi4 is a pure -2Y_20 field, so one point on
    the equator gives the mode."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    x = np.full(t.shape, float(r))
    return teukolsky.psi4_reference(t, x, 0 * x, 0 * x, a, w) / Y20


def _order(e, dx):
    return [float(np.log(e[i] / e[i + 1]) / np.log(dx[i] / dx[i + 1])) for i in range(len(e) - 1)]


def extraction(a, w, r=6.0, points=(32, 64, 128)):
    t = r + 0.3 * w
    ref = reference_20(t, r, a, w)[0]
    errors, leakage, dxs = [], [], []
    for n in points:
        lay = MeshLayout(levels=1, points=n, outer=8.0, symmetry="octant")
        u = bssn_at("teukolsky", {"amplitude": a, "width": w}, lay, 4, t)
        modes = Extraction(lay, [r])(u)[0]
        errors.append(float(abs(modes[I20] - ref) / abs(ref)))
        leakage.append(float(np.abs(np.delete(modes, I20)).max() / abs(ref)))
        dxs.append(lay.dx(0))
    # the sphere's resolution on the finest mesh: Gauss-Legendre nodes integrate band-limited
    # fields exactly, so the change with n_theta is the interpolant's high-l content
    sphere = {n_t: complex(Extraction(lay, [r], n_theta=n_t, n_phi=2 * n_t)(u)[0][I20])
              for n_t in (8, 12, 16, 24)}
    best = sphere[24]
    return {"radius": r, "t": t, "dx": dxs, "relative_error": errors, "order": _order(errors, dxs),
            "other_modes": leakage,
            "sphere_n_theta": list(sphere)[:-1],
            "sphere_change": [float(abs(v - best) / abs(best)) for v in list(sphere.values())[:-1]]}


def _shift(t, num, ref_spline):
    """Time shift dt that best aligns num(t) with ref(t + dt) (least squares)."""
    res = minimize_scalar(lambda d: np.sum((num - ref_spline(t + d)) ** 2), bounds=(-0.5, 0.5),
                          method="bounded", options={"xatol": 1e-7})
    return float(res.x)


def evolution(runs):
    out = []
    for run in runs:
        scene = load_scene(Path(run) / "scene.toml")
        a, w = scene["vacuum"]["amplitude"], scene["vacuum"]["width"]
        with xr.open_dataset(Path(run) / "diagnostics.nc", group="psi4") as ds:
            ds = ds.load()
        t = ds["time"].values
        per_radius = []
        for k, r in enumerate(ds["radius"].values):
            num = ds["psi4_re"].values[:, k, I20]
            fine = np.linspace(t[0], t[-1] + 0.5, 4 * len(t))
            ref_fine = reference_20(fine, r, a, w).real
            spline = CubicSpline(fine, ref_fine)
            ref = spline(t)
            peak = np.abs(ref).max()
            per_radius.append({
                "radius": float(r), "relative_error": float(np.abs(num - ref).max() / peak),
                "amplitude_error": float(np.abs(num).max() / peak - 1.0),
                "time_shift": _shift(t, num, spline),
                "imaginary_part": float(np.abs(ds["psi4_im"].values[:, k, I20]).max() / peak)})
        wall = float(Path(f"{run}.wall").read_text().split()[-1])
        dx = 2.0 * scene["grid"]["outer_boundary"] / scene["grid"]["points_per_level"]
        out.append({"run": str(run), "dx": dx, "wall_s": wall, "radii": per_radius})
    worst = [max(p["relative_error"] for p in r["radii"]) for r in out]
    return {"runs": out, "relative_error": worst, "order": _order(worst, [r["dx"] for r in out])}


def strain(run):
    """`sphincs-analyze gw` of a run (Nakano, default cut-off) against the strain at infinity
    r h^{20} = sqrt(6 pi/5) d^4F/du^4 outside the window's tapers, relative to its peak."""
    scene = load_scene(Path(run) / "scene.toml")
    a, w = scene["vacuum"]["amplitude"], scene["vacuum"]["width"]
    out = Path(run) / "strain.nc"
    rep = json.loads(subprocess.run(["sphincs-analyze", "gw", str(run), "--json", "--modes", "2,0",
                                     "--out", str(out)], check=True, capture_output=True,
                                    text=True).stdout)
    with xr.open_dataset(out) as ds:
        u, h = ds["time"].values, ds["strain_re"].values[:, 0]
    exact = np.sqrt(6 * np.pi / 5) * teukolsky._f1(4, u, a, w)
    inner = wf.interior(u)
    mode = rep["modes"][0]
    return {"relative_error": float(np.abs(h - exact)[inner].max() / np.abs(exact).max()),
            "omega0": mode["omega0"], "omega0_error": mode["omega0_error"],
            "extrapolation_error": mode["extrapolation_error"],
            "window": [float(u[inner][0]), float(u[inner][-1])]}


def analytic_signals():
    """FFI of the analytic chirp (omega0 = 0.05) and the quadrupole formula of a binary."""
    duration = 2000.0
    t = np.arange(0.0, duration + 0.05, 0.1)
    h, psi4 = chirp(t, duration)
    got = wf.Mode(2, 2, t, psi4, "psi4").integrated(0.05).values
    central = np.abs(t - duration / 2) < duration / 4
    m1, m2, sep = 1.4, 1.0, 30.0
    omega = np.sqrt((m1 + m2) / sep**3)
    tb = np.linspace(0.0, 4 * np.pi / omega, 801)
    rh, exact = binary_strain(m1, m2, sep, omega, tb)
    mode = wf.Mode(2, 2, tb, rh[:, modes_list(2).index((2, 2))])
    return {"chirp_ffi_error": float(np.abs(got - h)[central].max()),
            "binary_amplitude_error": float(np.abs(mode.values - exact).max() / np.abs(exact).max()),
            "binary_frequency_error": float(np.abs(mode.frequency / (2 * omega) - 1).max())}


def main(result, *runs):
    scene = load_scene(SCENE)
    a, w = scene["vacuum"]["amplitude"], scene["vacuum"]["width"]
    report = {"extraction": extraction(a, w), "evolution": evolution(runs),
              "strain": strain(runs[-1]), "analytic": analytic_signals()}
    finest = report["evolution"]["runs"][-1]
    summary = {
        "extraction_order": report["extraction"]["order"][-1],
        "extraction_error": report["extraction"]["relative_error"][-1],
        "evolution_error": report["evolution"]["relative_error"][-1],
        "evolution_order": (report["evolution"]["order"] or [None])[-1],
        "amplitude_error": max(abs(p["amplitude_error"]) for p in finest["radii"]),
        "time_shift": max(abs(p["time_shift"]) for p in finest["radii"]),
        "strain_error": report["strain"]["relative_error"], **report["analytic"],
    }
    write_json_atomic(result, {"machine": machine_info(), **report, **summary})
    print(json.dumps(summary))


if __name__ == "__main__":
    main(*sys.argv[1:])
