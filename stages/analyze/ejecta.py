"""Ejecta of a run: unbound baryon mass, terminal velocities, directions, tracers and origin.

From the particle snapshots alone (DESIGN.md "Files"). Every particle carries a fixed baryon
number nu (baryons of unit rest mass, so sum nu is the baryon mass in Msun: M_b = 1.50618 for
the standard K = 100, Gamma = 2 star, stages.initial_data.apm and tests/initial_data), so
masses here are baryon (rest) masses in Msun and velocities are in units of c.

Binding energy. METHOD.md 2.1 defines the canonical energy per baryon
    e_hat = -E U_0 - sqrt(-g) P / N,    E = 1 + u + P/n  (the enthalpy per baryon, h),
with N = sqrt(-g) Theta n and Theta = U^0 = W / alpha (W: the Eulerian Lorentz factor, stored as
`lorentz_factor`). Hence sqrt(-g) P / N = P / (n Theta) = alpha P / (n W), and exactly -- shift
included, with the metric at the particle and no assumption of a flat far field --
    -h u_t = e_hat + alpha P / (n W),      -u_t = (e_hat + alpha P / (n W)) / E.
Only the lapse enters, which metric runs store per particle (`lapse`); a snapshot without it is
special relativity (alpha = 1), where -u_t = W. (In special relativity this is Rosswog 2010's
e_hat = W E - P/N read backwards; tests/analyze/test_ejecta.py checks both forms against
stages.evolve.con2prim.prim_to_cons and prim_to_cons_metric.)

Criteria (Kastaun & Galeazzi 2015, PRD 91, 064027; Foucart et al. 2021, ApJ 920, 82):
  * geodesic: unbound if -u_t > 1. A free particle on a geodesic of a stationary spacetime
    keeps u_t, and at infinity -u_t = W_inf, so v_inf = sqrt(1 - 1/u_t^2). Pressure is ignored:
    a cold ballistic outflow.
  * Bernoulli: unbound if -h u_t > 1, v_inf = sqrt(1 - 1/(h u_t)^2). For a stationary adiabatic
    flow h u_t is constant along streamlines (relativistic Bernoulli theorem), and h -> h_min as
    the gas expands and cools; with the EOSs of this code (u >= 0, P >= 0) h_min = 1 at zero
    density. The criterion therefore also counts hot gas that is bound as a geodesic but whose
    enthalpy, converted into kinetic energy by the expansion, would unbind it; it is the upper
    estimate, the geodesic one the lower (Foucart et al. 2021 use -h u_t > h_min with the
    table's h_min < 1 for nuclear EOSs; here h_min = 1).
A particle counts as unbound when its v_inf exceeds a floor v_min, i.e. -u_t (or -h u_t) >
1/sqrt(1 - v_min^2). The default V_MIN = 1e-6 c lies far above the round-off of -u_t computed
from e_hat (a few 1e-16, i.e. v_inf ~ 5e-8 for gas at rest) and far below any ejecta speed;
v_min = 0 is the plain criterion, which may count gas at rest whose -u_t exceeds 1 by
round-off. The floor is no cure for resolution: SPH spreads a shock or a rarefaction head over
a few smoothing lengths, and the gas ahead of it moves slowly where the exact flow is at rest
(up to 0.02 c in the Marti & Mueller blast wave, tests/analyze/test_ejecta.py); that precursor
counts as unbound unless v_min lies above it, while the momentum-like sum(nu v_inf) hardly
depends on it.

Directions: the polar angle theta = arccos(z/r) of the unbound particles' positions about the z
axis (the orbital or rotation axis), from the coordinate origin, in degrees over [0, 180],
not folded. A bitant or octant mesh symmetry concerns the mesh only: the particle sets of this
code hold both hemispheres (the APM mirrors them for equatorial symmetry), so both are counted
and nothing is doubled.

Origin: particle ids are stable (DESIGN.md), so the ejecta of the last analysed snapshot are
found by id in the first one -- snap_000000.h5, which the evolution writes at step 0 (a run's
star.h5 holds the background star without particles) -- and their initial positions give the
mass-weighted mean initial radius and the cylindrical-radius/z origin plot.
"""

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from stages.errors import UserInputError  # noqa: E402
from stages.io.common import UNITS, atomic_output, provenance  # noqa: E402
from stages.io.particle_file import read_particles  # noqa: E402
from stages.physics import units  # noqa: E402

CRITERIA = ("geodesic", "bernoulli")
V_MIN = 1e-6  # c; see the module docstring
V_EDGES = np.linspace(0.0, 1.0, 21)  # v_inf histogram [c]
THETA_EDGES = np.linspace(0.0, 180.0, 19)  # polar angle histogram [deg], 10 degree bins
TRACER_BINS = 20
R_BINS = 20
ORIGIN_POINTS = 100_000  # at most this many background particles in the origin plot
AUTO_TRACERS = ("Ye", "electron_fraction")  # histogrammed whenever a snapshot has them
SERIES_UNITS = {"time": "code time (G = c = Msun = 1; 4.925491e-3 ms)", "time_ms": "ms",
                "step": "1", "M_total": "Msun (baryon mass)",
                "M_ej_geodesic": "Msun (baryon mass)", "M_ej_bernoulli": "Msun (baryon mass)",
                "n_unbound_geodesic": "1", "n_unbound_bernoulli": "1", "v_ej_mean": "c"}


def snapshot_paths(path, every=1):
    """The snapshots to analyse: RUN_DIR/snap_*.h5 in order, every `every`-th one with the last
    always included, or the one file `path`."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise UserInputError(f"{path} is neither a run directory nor a snapshot file")
    snaps = sorted(path.glob("snap_*.h5"))
    if not snaps:
        raise UserInputError(f"{path} holds no snapshot (snap_NNNNNN.h5); is it a run directory?")
    chosen = snaps[::every]
    return chosen if chosen[-1] == snaps[-1] else [*chosen, snaps[-1]]


def binding_factors(arrays):
    """(-u_t, -h u_t) per particle from e_hat, P, n, u, W and the lapse (1 if absent), by
    -h u_t = e_hat + alpha P/(n W) and h = 1 + u + P/n (module docstring)."""
    n, p = arrays["density"], arrays["pressure"]
    alpha = arrays.get("lapse", np.ones_like(n))
    h = 1.0 + arrays["specific_internal_energy"] + p / n
    minus_hut = arrays["e_hat"] + alpha * p / (n * arrays["lorentz_factor"])
    return minus_hut / h, minus_hut


def terminal_speed(minus_ut):
    """v_inf = sqrt(1 - 1/u_t^2) where -u_t > 1 (the same form for -h u_t), else 0."""
    g = np.maximum(np.asarray(minus_ut, dtype=float), 1.0)
    return np.sqrt(1.0 - 1.0 / g**2)


def unbound_mask(minus_ut, v_min=V_MIN):
    """v_inf > v_min, compared on -u_t itself (-u_t > 1/sqrt(1 - v_min^2)): v_inf near zero is
    sqrt of a difference of O(1) numbers and would amplify their round-off."""
    return minus_ut > 1.0 / np.sqrt(1.0 - v_min**2)


def polar_angle_deg(pos):
    """arccos(z/r) in degrees; 90 at the origin itself."""
    r = np.linalg.norm(pos, axis=1)
    cos = np.divide(pos[:, 2], r, out=np.zeros(len(r)), where=r > 0.0)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def mass_mean(q, nu):
    """sum(nu q)/sum(nu); NaN when there is no mass (JSON null)."""
    total = float(np.sum(nu))
    return float(np.sum(nu * q) / total) if total > 0.0 else float("nan")


def histogram(values, nu, edges):
    """Baryon mass per bin (Msun), with its edges."""
    mass, edges = np.histogram(values, bins=edges, weights=nu)
    return {"edges": edges.tolist(), "mass": mass.tolist()}


@dataclass(frozen=True)
class Classified:
    """One snapshot, classified: per-particle -u_t, -h u_t and the unbound masks."""

    arrays: dict
    time: float
    step: int
    minus_ut: np.ndarray
    minus_hut: np.ndarray
    geodesic: np.ndarray
    bernoulli: np.ndarray

    def factor(self, criterion):
        return self.minus_ut if criterion == "geodesic" else self.minus_hut

    def mask(self, criterion):
        return self.geodesic if criterion == "geodesic" else self.bernoulli

    def row(self, criterion):
        """The time-series entry: both ejecta masses and counts, mean v_inf of `criterion`."""
        nu = self.arrays["baryon_number"]
        m = self.mask(criterion)
        return {"time": self.time, "time_ms": units.code_to_ms(self.time), "step": self.step,
                "M_total": float(nu.sum()),
                "M_ej_geodesic": float(nu[self.geodesic].sum()),
                "M_ej_bernoulli": float(nu[self.bernoulli].sum()),
                "n_unbound_geodesic": int(self.geodesic.sum()),
                "n_unbound_bernoulli": int(self.bernoulli.sum()),
                "v_ej_mean": mass_mean(terminal_speed(self.factor(criterion)[m]), nu[m])}


def classify(arrays, attrs, v_min=V_MIN, path="snapshot"):
    """Classify the particles of one snapshot by both criteria."""
    missing = [k for k in ("e_hat", "lorentz_factor") if k not in arrays]
    if missing:
        raise UserInputError(f"{path} lacks {' and '.join(missing)}, which the binding energy "
                             f"-u_t needs; is it a sphincs-evolve snapshot?")
    minus_ut, minus_hut = binding_factors(arrays)
    return Classified(arrays, float(attrs["time"]), int(attrs["step"]), minus_ut, minus_hut,
                      unbound_mask(minus_ut, v_min), unbound_mask(minus_hut, v_min))


def _load(path, v_min):
    arrays, _, _, attrs = read_particles(path, kinds=("snapshot",))
    return classify(arrays, attrs, v_min, path)


def tracer_names(arrays, requested, path):
    """The tracers to histogram: those requested plus AUTO_TRACERS present, each a 1-D float
    dataset of the snapshot; one sentence for a name it does not hold."""
    usable = sorted(k for k, v in arrays.items() if v.ndim == 1 and v.dtype.kind == "f")
    for name in requested:
        if name not in usable:
            raise UserInputError(f"{path} has no per-particle float dataset '{name}' to use as "
                                 f"a tracer; it has: {', '.join(usable)}")
    return list(dict.fromkeys([*requested, *(k for k in AUTO_TRACERS if k in usable)]))


def tracer_histogram(values, nu, mask):
    """Mass histogram of a tracer over the unbound particles, bins spanning all particles."""
    lo, hi = float(values.min()), float(values.max())
    if hi <= lo:
        lo, hi = lo - 0.5 * max(abs(lo), 1.0), hi + 0.5 * max(abs(hi), 1.0)
    out = histogram(values[mask], nu[mask], np.linspace(lo, hi, TRACER_BINS + 1))
    return out | {"mean": mass_mean(values[mask], nu[mask])}


def origin(first, last, mask, path):
    """Where the ejecta of `last` (mask) were in `first`, matched by particle id."""
    ids = last.arrays["id"][mask]
    order = np.argsort(first.arrays["id"])
    sorted_ids = first.arrays["id"][order]
    at = np.minimum(np.searchsorted(sorted_ids, ids), len(sorted_ids) - 1)
    found = sorted_ids[at] == ids
    rows = order[at[found]]
    pos0 = first.arrays["position"]
    r0 = np.linalg.norm(pos0, axis=1)
    nu0 = first.arrays["baryon_number"]
    edges = np.linspace(0.0, float(r0.max()) or 1.0, R_BINS + 1)
    return {"snapshot": str(path), "time": first.time, "n_ejecta": int(mask.sum()),
            "n_found": int(found.sum()), "r_mean": mass_mean(r0[rows], nu0[rows]),
            "r_mean_km": units.code_to_km(mass_mean(r0[rows], nu0[rows])),
            "r_mean_all": mass_mean(r0, nu0),
            "histogram_r": histogram(r0[rows], nu0[rows], edges)}, rows


@dataclass(frozen=True)
class EjectaResult:
    """The report (JSON-ready), the time series rows, and what the figure draws."""

    report: dict
    rows: list
    final: Classified
    first: Classified
    origin_rows: np.ndarray
    criterion: str


def analyse(path, criterion="geodesic", v_min=V_MIN, tracers=(), every=1):
    """Ejecta of a run directory (or one snapshot file): per-snapshot masses by both criteria,
    and for the last snapshot the v_inf, theta and tracer histograms of `criterion` and the
    ejecta's origin in the first snapshot."""
    if criterion not in CRITERIA:
        raise UserInputError(f"unknown criterion '{criterion}'; choose one of: {', '.join(CRITERIA)}")
    if not 0.0 <= v_min < 1.0:
        raise UserInputError(f"the velocity floor v_min must lie in [0, 1) (got {v_min})")
    paths = snapshot_paths(path, every)
    final = _load(paths[-1], v_min)
    names = tracer_names(final.arrays, tracers, paths[-1])
    first = _load(paths[0], v_min) if len(paths) > 1 else final
    rows = [first.row(criterion)]
    rows += [_load(p, v_min).row(criterion) for p in paths[1:-1]]  # one snapshot in memory at a time
    rows += [final.row(criterion)] if len(paths) > 1 else []
    mask = final.mask(criterion)
    nu = final.arrays["baryon_number"]
    speed = terminal_speed(final.factor(criterion))
    hist = {"v_inf": histogram(speed[mask], nu[mask], V_EDGES) | {"unit": "c"},
            "theta": histogram(polar_angle_deg(final.arrays["position"][mask]), nu[mask],
                               THETA_EDGES) | {"unit": "deg"}}
    hist |= {k: tracer_histogram(final.arrays[k], nu, mask) for k in names}
    orig, origin_rows = origin(first, final, mask, paths[0])
    last = rows[-1]
    report = {"run": str(path), "snapshot": str(paths[-1]), "n_snapshots": len(paths),
              "time": final.time, "time_ms": last["time_ms"], "step": final.step,
              "n_particles": int(len(nu)), "criterion": criterion, "v_min": v_min,
              "lapse": "from the snapshot" if "lapse" in final.arrays else "none (flat, alpha = 1)",
              "M_total": last["M_total"], "M_ej_geodesic": last["M_ej_geodesic"],
              "M_ej_bernoulli": last["M_ej_bernoulli"], "n_unbound": int(mask.sum()),
              "n_unbound_geodesic": last["n_unbound_geodesic"],
              "n_unbound_bernoulli": last["n_unbound_bernoulli"], "v_ej_mean": last["v_ej_mean"],
              "units": {"mass": "Msun (baryon rest mass, sum of baryon_number)", "velocity": "c",
                        "time": SERIES_UNITS["time"], "angle": "deg", "length": "code (1.476625 km)",
                        "histograms": "baryon mass per bin [Msun]"},
              "series": {k: [r[k] for r in rows] for k in rows[0]},
              "histograms": hist, "origin": orig}
    return EjectaResult(report, rows, final, first, origin_rows, criterion)


def write_series(path, result):
    """The per-snapshot time series as NetCDF (coordinate time, a units attribute per
    variable), written atomically."""
    rows = result.rows
    data = {k: ("time", np.array([r[k] for r in rows]), {"units": SERIES_UNITS[k]})
            for k in rows[0] if k != "time"}
    ds = xr.Dataset(data, coords={"time": ("time", np.array([r["time"] for r in rows]),
                                           {"units": SERIES_UNITS["time"]})})
    ds.attrs.update({"format": "sphincs-ejecta", "format_version": 1, "units": UNITS,
                     "criterion_of_v_ej_mean": result.criterion,
                     "v_min": result.report["v_min"], "run": result.report["run"],
                     **provenance()})
    with atomic_output(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")


def figure(result):
    """Ejecta mass against time (both criteria), v_inf and theta histograms, the origin of the
    ejecta (cylindrical radius vs z of their first-snapshot positions) and one panel per
    tracer. The caller saves the figure."""
    rep = result.report
    tracers = [k for k in rep["histograms"] if k not in ("v_inf", "theta")]
    npanel = 4 + len(tracers)
    ncol = min(npanel, 4)
    nrow = -(-npanel // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.7 * nrow), squeeze=False)
    axes = axes.ravel()
    s = rep["series"]
    ax = axes[0]
    ax.plot(s["time_ms"], s["M_ej_geodesic"], "o-", ms=3, label="geodesic $-u_t > 1$")
    ax.plot(s["time_ms"], s["M_ej_bernoulli"], "s--", ms=3, label="Bernoulli $-hu_t > 1$")
    ax.set_xlabel("t [ms]")
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
    ax.set_ylabel(r"unbound baryon mass [M$_\odot$]")
    ax.legend(fontsize=8)
    _hist_panel(axes[1], rep["histograms"]["v_inf"], r"$v_\infty$ [c]")
    _hist_panel(axes[2], rep["histograms"]["theta"], r"polar angle $\theta$ [deg]")
    _origin_panel(axes[3], result)
    for ax, k in zip(axes[4:], tracers, strict=False):
        _hist_panel(ax, rep["histograms"][k], k)
    for ax in axes[npanel:]:
        ax.set_visible(False)
    for ax in axes[:npanel]:
        ax.grid(alpha=0.3)
    fig.suptitle(f"ejecta ({rep['criterion']}, v_min = {rep['v_min']:g} c) at t = "
                 f"{rep['time']:.4g} ({rep['time_ms']:.4g} ms): M_ej = {rep['M_ej_geodesic']:.4g} "
                 f"(geodesic), {rep['M_ej_bernoulli']:.4g} (Bernoulli) Msun")
    fig.tight_layout()
    return fig


def _hist_panel(ax, hist, label):
    ax.stairs(hist["mass"], hist["edges"], fill=True, alpha=0.6)
    ax.set_xlabel(label)
    ax.set_ylabel(r"mass per bin [M$_\odot$]")


def _origin_panel(ax, result):
    pos = result.first.arrays["position"]
    cyl = np.hypot(pos[:, 0], pos[:, 1])
    every = max(1, len(cyl) // ORIGIN_POINTS)
    ax.plot(cyl[::every], pos[::every, 2], ".", ms=1, color="0.7", label="all particles")
    rows = result.origin_rows
    ax.plot(cyl[rows], pos[rows, 2], ".", ms=2, color="C3", label="ejecta")
    ax.set_xlabel(r"initial cylindrical radius $\varpi$ [code]")
    ax.set_ylabel("initial z [code]")
    ax.set_title(f"origin (t = {result.first.time:.4g})", fontsize=9)
    ax.legend(fontsize=8, markerscale=5)
