"""SPH particles for a LORENE binary by the APM, star by star (METHOD.md 9.2-9.3).

As SPHINCS_ID does (apm_iterate(1:2)), each star is placed on its own by the APM of
stages.initial_data.apm against the LORENE computing-frame baryon density

    N* = sqrt(-g) Theta n = sqrt(gamma) W rho,    Theta = U^0 = W / alpha,

(unit baryon rest mass; W = (1 - gamma_ij U^i U^j)^-1/2 the Eulerian Lorentz factor), with
equal baryon numbers nu = (M_b1 + M_b2) / N in both stars until the final correction, which
makes each star's sum of nu equal to its LORENE baryon mass. When the stars' baryon masses
differ by less than 0.5 % (SPHINCS_ID's reflect_particles_x) only star 1 (x < 0) is placed and
star 2 is its mirror image x -> -x: LORENE's equal-mass binary is symmetric under that mirror
(its velocity field maps as (U^x, U^y, U^z) -> (U^x, -U^y, -U^z), which the LORENE fluid at the
mirrored particles gives by itself).

The target of each star (LoreneStarTarget) is tabulated once on a spherical grid centred at
the star's density maximum: the surface radius R_s(theta, phi) found along rays, and N* at the
scaled radii s = r / R_s in [0, 1]. Tidally deformed stars (R_s varies by 7 % at 45 km) are
thereby placed with the enclosed baryon number exact in s, the APM's radial constraint.
LORENE's solution is symmetric in z, so only theta <= pi/2 is tabulated and |z| is used.

After the APM the particle fluid is taken from LORENE at the particles (METHOD.md 9.2 step 8):
the rest-frame density from the SPH estimate, n = N*_SPH / (sqrt(gamma) W), the cold polytrope's
eps and P from n, and the coordinate velocity v^i = dx^i/dt = alpha U^i - beta^i.
"""

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.interpolate import RegularGridInterpolator

from stages.initial_data import apm
from stages.initial_data.lattice import stretch_to_profile
from stages.particles.indicators import surface_flags
from stages.physics import units
from stages.spacetime.mesh import ADM_FIELDS

MIRROR_TOLERANCE = 5e-3  # METHOD.md 9.2 step 2: star 2 mirrors star 1 if the M_b differ less
N_S, N_THETA, N_PHI = 65, 17, 48  # target table: scaled radius, theta in [0, pi/2], phi
RAY_SAMPLES, REFINE_SAMPLES, REFINE_ROUNDS = 129, 33, 2  # surface search along each ray


def _sym(g6):
    return np.array([[g6[0], g6[1], g6[2]], [g6[1], g6[3], g6[4]], [g6[2], g6[4], g6[5]]])


def fluid_at(fields):
    """sqrt(gamma), W and N* = sqrt(gamma) W rho from LORENE fields at points."""
    g = _sym([fields[f"gamma_{c}"] for c in ("xx", "xy", "xz", "yy", "yz", "zz")])
    U = np.array([fields[f"U_{d}"] for d in "xyz"])
    w = 1.0 / np.sqrt(1.0 - np.einsum("ij...,i...,j...->...", g, U, U))
    sg = np.sqrt(np.linalg.det(np.moveaxis(g, (0, 1), (-2, -1))))
    return sg, w, sg * w * fields["rho"]


def _angles(pos):
    r = np.linalg.norm(pos, axis=1)
    cos_t = np.divide(np.abs(pos[:, 2]), r, out=np.ones_like(r), where=r > 0)
    return r, np.arccos(np.clip(cos_t, 0.0, 1.0)), np.mod(np.arctan2(pos[:, 1], pos[:, 0]), 2 * np.pi)


class LoreneStarTarget:
    """One star of a LORENE binary as an APM target (stages.initial_data.apm module doc).

    evaluate(points (N, 3), code units) -> LORENE fields (lorene.evaluate's); centre: the
    star's density maximum; r_max: a radius beyond its surface; M_b: LORENE's baryon mass."""

    def __init__(self, evaluate, centre, r_max, M_b):
        self.centre = np.asarray(centre, dtype=np.float64)
        self.M_b = float(M_b)
        theta = np.linspace(0.0, 0.5 * np.pi, N_THETA)
        phi = np.linspace(0.0, 2 * np.pi, N_PHI + 1)[:-1]
        tt, pp = np.meshgrid(theta, phi, indexing="ij")
        dirs = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], axis=-1)
        dirs = dirs.reshape(-1, 3)
        surface = self._surface_radii(evaluate, self.centre, dirs, r_max)
        self.R = float(surface.max())
        s = np.linspace(0.0, 1.0, N_S)
        pts = s[:, None, None] * (surface[:, None] * dirs)[None]  # (N_S, rays, 3)
        _, _, nstar = fluid_at(evaluate(self.centre + pts.reshape(-1, 3)))
        table = nstar.reshape(N_S, N_THETA, N_PHI)
        rs = surface.reshape(N_THETA, N_PHI)
        wrap = np.append(phi, 2 * np.pi)
        self._rs = RegularGridInterpolator((theta, wrap), np.concatenate([rs, rs[:, :1]], axis=1))
        self._n = RegularGridInterpolator((s, theta, wrap), np.concatenate([table, table[..., :1]], axis=2),
                                          bounds_error=False, fill_value=0.0)
        self._init_profile(s, theta, rs, table, dirs.reshape(N_THETA, N_PHI, 3))

    @staticmethod
    def _surface_radii(evaluate, centre, dirs, r_max):
        """Radius of the last point with rho > 0 along each ray, bracketed to
        r_max / (RAY_SAMPLES - 1) / (REFINE_SAMPLES - 1)^REFINE_ROUNDS."""
        lo, hi = np.zeros(len(dirs)), np.full(len(dirs), r_max)
        for samples in (RAY_SAMPLES,) + (REFINE_SAMPLES,) * REFINE_ROUNDS:
            t = np.linspace(0.0, 1.0, samples)
            r = lo[:, None] + t[None] * (hi - lo)[:, None]
            rho = evaluate(centre + (r[..., None] * dirs[:, None]).reshape(-1, 3))["rho"].reshape(r.shape)
            k = np.minimum(samples - 2, (rho > 0.0).sum(axis=1) - 1)  # rho > 0 from the centre out
            rows = np.arange(len(dirs))
            lo, hi = r[rows, k], r[rows, k + 1]
        return lo

    def _init_profile(self, s, theta, rs, table, dirs):
        """Enclosed fraction M_b(<s)/M_b and the centre of mass: dV = s^2 R_s^3 ds dOmega,
        trapezoid rules in s and theta (two hemispheres), uniform in phi."""
        w_t = np.sin(theta) * np.gradient(theta)
        w_t[[0, -1]] *= 0.5
        w_ang = 2.0 * w_t[:, None] * (2 * np.pi / N_PHI)  # (theta, phi), both hemispheres
        shell = np.einsum("tp,stp->s", w_ang * rs**3, table) * s**2
        mass = np.concatenate([[0.0], cumulative_trapezoid(shell, s)])
        self.table_mass = float(mass[-1])
        self._s, self._frac = s, np.maximum.accumulate(mass / mass[-1])
        first = np.einsum("tp,stp,tpi->si", w_ang * rs**4, table, dirs) * (s**3)[:, None]
        self.centroid = np.trapezoid(first, s, axis=0) / self.table_mass
        self.centroid[2] = 0.0  # the hemispheres' z moments cancel

    def surface_radius(self, pos):
        _, theta, phi = _angles(pos)
        return self._rs(np.stack([theta, phi], axis=1))

    def scaled_radius(self, pos):
        return np.linalg.norm(pos, axis=1) / self.surface_radius(pos)

    def density(self, pos):
        r, theta, phi = _angles(pos)
        s = r / self._rs(np.stack([theta, phi], axis=1))
        return self._n(np.stack([s, theta, phi], axis=1))

    def scaled_fraction(self, s):
        return np.interp(s, self._s, self._frac)

    def stretch(self, points):
        rs = self.surface_radius(points)[:, None]
        return stretch_to_profile(points / rs, lambda f: np.interp(f, self._frac, self._s)) * rs


def star_centres(evaluate, fig):
    """The density maxima of the two stars on the x axis (star 1 at x < 0), on a grid of
    separation / 1000."""
    dist = units.lorene_km_to_code(fig["dist"])
    x = np.linspace(-dist, dist, 2001)
    rho = evaluate(np.stack([x, 0 * x, 0 * x], axis=1))["rho"]
    neg = x < 0
    return [np.array([x[neg][np.argmax(rho[neg])], 0.0, 0.0]),
            np.array([x[~neg][np.argmax(rho[~neg])], 0.0, 0.0])]


def star_target(evaluate, fig, k, centres=None):
    """The APM target of star k (0: x < 0, 1: x > 0); centres: star_centres's, if known."""
    r_max = 1.25 * units.lorene_km_to_code(max(fig[f"rad{j}_{a}"] for j in (1, 2)
                                               for a in ("x_comp", "x_opp", "y", "z")))
    centres = star_centres(evaluate, fig) if centres is None else centres
    return LoreneStarTarget(evaluate, centres[k], r_max, float(fig[f"mass{k + 1}_b"]))


def particle_counts(n, masses, even):
    """Particles per star for equal baryon numbers (n_k proportional to M_b,k), even if asked."""
    n1 = int(round(n * masses[0] / sum(masses)))
    n1 -= n1 % 2 if even else 0
    return n1, n - n1


def place_stars(evaluate, fig, n, settings, progress=None):
    """APM particles of both stars, star-centred per star: a list of two dicts (target,
    centre, positions, apm.correct_baryon_numbers's arrays, APM history and attributes).
    progress(star, iteration, total, median_err, p90_err)."""
    masses = (float(fig["mass1_b"]), float(fig["mass2_b"]))
    mirror = abs(masses[0] - masses[1]) <= MIRROR_TOLERANCE * max(masses)
    counts = particle_counts(n, masses, settings.equatorial)
    if mirror:
        counts = (n // 2, n // 2)
    for c in counts:
        apm.check_request(c, settings)
    centres = star_centres(evaluate, fig)
    stars = []
    for k in (0,) if mirror else (0, 1):
        target = star_target(evaluate, fig, k, centres)
        pos, sph, history, attrs = apm.place(
            target, counts[k], settings,
            None if progress is None else lambda *a, k=k: progress(k + 1, *a))
        stars.append({"target": target, "centre": target.centre, "position": pos, "sph": sph,
                      "history": history, "attrs": attrs | {"table_baryon_mass": target.table_mass,
                                                            "mirrored": False}})
    if mirror:
        flip = np.array([-1.0, 1.0, 1.0])
        target = star_target(evaluate, fig, 1, [None, centres[0] * flip])
        one = stars[0]
        scale = masses[1] / masses[0]
        sph = {k: v * scale if k in ("baryon_number", "N_star") else v for k, v in one["sph"].items()}
        stars.append(one | {"target": target, "centre": target.centre,
                            "position": one["position"] * flip, "sph": sph,
                            "attrs": one["attrs"] | {"table_baryon_mass": target.table_mass,
                                                     "mirrored": True}})
    return stars


def particle_arrays(stars, evaluate, eos):
    """The datasets of the binary's particle file (stages.io.particle_file) from place_stars:
    positions in the binary's frame, the LORENE fluid and metric at the particles, the SPH
    density and the rest-frame density from it (module doc). Extra datasets: star (1, 2),
    N_star_target (LORENE's N*), adm_metric (N, 10; mesh.ADM_FIELDS order)."""
    pos = np.concatenate([s["centre"] + s["position"] for s in stars])
    f = evaluate(pos)
    sg, w, nstar_id = fluid_at(f)
    cat = {k: np.concatenate([s["sph"][k] for s in stars]) for k in stars[0]["sph"]}
    n_rest = cat["N_star"] / (sg * w)
    eps = eos.eps_cold(n_rest)
    alpha = f["alpha"]
    v = np.stack([alpha * f[f"U_{d}"] - f[f"beta_{d}"] for d in "xyz"], axis=1)
    return {
        "position": pos, "velocity": v,
        "baryon_number": cat["baryon_number"], "smoothing_length": cat["smoothing_length"],
        "N_star": cat["N_star"], "N_star_target": nstar_id,
        "density": n_rest, "specific_internal_energy": eps, "pressure": eos.pressure(n_rest, eps),
        "lorentz_factor": w, "id": np.arange(len(pos), dtype=np.int64),
        "star": np.concatenate([np.full(len(s["position"]), k + 1, dtype=np.int8)
                                for k, s in enumerate(stars)]),
        "surface": surface_flags(cat["div_r"]), "div_r": cat["div_r"],
        "Q1": cat["Q1"], "Q2": cat["Q2"], "Q3": cat["Q3"],
        "adm_metric": np.stack([f[name] for name in ADM_FIELDS], axis=1),
    }


def binary_particles(evaluate, fig, eos, n, settings, progress=None):
    """(datasets, attributes) of the particle file of a LORENE binary (place_stars, then
    particle_arrays); the attributes hold each star's APM quality against its LORENE target
    (stages.analyze.id_quality, positions star-centred) and LORENE's baryon masses."""
    import json
    from dataclasses import asdict

    from stages.analyze.id_quality import particle_quality

    stars = place_stars(evaluate, fig, n, settings, progress)
    arrays = particle_arrays(stars, evaluate, eos)
    attrs = {"initial_data": "lorene_bin_ns_particles",
             "lorene_baryon_mass": np.array([fig["mass1_b"], fig["mass2_b"]]),
             "apm_settings": json.dumps({k: v for k, v in asdict(settings).items() if v is not None}
                                        | {"neighbours": settings.n_nb})}
    for k, s in enumerate(stars):
        quality = particle_quality(s["target"], {"position": s["position"], **s["sph"]})
        attrs[f"apm_star{k + 1}"] = json.dumps(quality | s["attrs"])
    return arrays, attrs
