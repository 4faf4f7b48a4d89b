"""Artificial Pressure Method: equal-baryon-number SPH particles for a TOV star.

Particles of equal baryon number are moved down the gradient of an "artificial pressure" made
from their own density error, until the SPH estimate N*_a = sum_b nu_b W_ab(h_a) reproduces the
target computing-frame density N*(r) = sqrt(gamma) Theta n = psi^6 n of the static star in
isotropic coordinates (Rosswog 2020, MNRAS 498, 4230, sec. 2.4 and eq. 40; the SPHINCS_ID
version of Diener, Rosswog & Torsello 2022 is summarised in METHOD.md 9.2). Per iteration:

    dN_a  = N*_SPH,a / <N*>_a - 1, clipped to [-0.9, 1]
    Pi_a  = 1 + dN_a       (>= 0.1 as in METHOD.md 9.2 step d)
    dr_a  = -xi h_a^2 sum_b V_b (Pi_a + Pi_b) grad_a W_ab(h_a),   V_b = nu_b / N*_SPH,b

with every step capped at max_step h_a and moves out of the star rejected. <N*>_a is the
kernel-smoothed target int N*(x) W(|x_a - x|, h_a) d^3x (smoothed_density): what the SPH sum of
a perfect equal-nu placement gives. Against N*(r_a) itself no placement can do better than the
smoothing of the profile (measured: -4.8 % at the centre, +12 % at s = 0.85 for 2000 particles
and 300 neighbours), and the iteration chases that bias instead of the particle noise.
Three departures from SPHINCS_ID, measured on the K=100, Gamma=2 star (see the README):
  * xi = 0.15 at every neighbour number. It converges at 100 and at 300 neighbours; 0.2 stalls
    at 100 neighbours and 0.25 diverges at 300 (from a random start), so the coefficient scaled
    up with the neighbour number that this code had (0.36 at 300) made the error grow;
  * the ghost particles outside the surface are a neutral wall (Pi = 1, no density), not a
    pressure 3 i max(Pi): a strong ghost pressure compresses the star and spoils the interior;
  * after every step the particles are re-stretched radially so that the enclosed baryon
    number is exact; without it the iteration drains mass from the centre wherever the
    target density falls to zero at the surface.
The iteration starts from the FCC lattice stretched radially to the star (start "stretched"),
from the uniform lattice cut to the star ("lattice") or from that lattice jittered by 0.3 of
its spacing ("random"). After the iteration the ghosts are dropped and the baryon numbers are
corrected (correct_baryon_numbers); place keeps the stretched start instead when its corrected
error is the smaller (place). Baryon numbers count baryons of unit rest mass, so sum nu = M_b.

relax and correct_baryon_numbers work on a star-centred *target*, so that the same iteration
places the particles of a TOV star (tov.StarTarget) and of each star of a binary
(bns_particles.LoreneStarTarget, METHOD.md 9.3). A target has
  M_b, R          baryon mass, largest surface radius;
  centroid        (3,) centre of baryon mass (0 for a spherical star);
  density(pos)    N* at star-centred points (N, 3), 0 outside;
  scaled_radius(pos)   r / R_surface(direction): 1 on the surface;
  scaled_fraction(s)   M_b(< s) / M_b inside the scaled radius s;
  stretch(points) the radial stretch that makes the enclosed baryon number exact.
"""

import math
import time
from dataclasses import asdict, dataclass, replace

import numba
import numpy as np
from numba import prange

from stages.errors import UserInputError
from stages.initial_data.lattice import fcc_ball
from stages.initial_data.tov import StarTarget
from stages.particles.density import density_sum
from stages.particles.indicators import quality_indicators, surface_flags
from stages.particles.neighbours import build_tree, smoothing_lengths_and_neighbours
from stages.physics.kernels import DEFAULT_NEIGHBOURS, KERNEL_IDS, dw_dr, kernel_id, w_array

INTERIOR = 0.9  # r < 0.9 R_iso is "interior" in the quality report (issue 3)
STARTS = ("stretched", "lattice", "random")
JITTER = 0.3  # the random start's Gaussian displacement, in lattice spacings
SMOOTHING_EVERY = 10  # iterations between evaluations of the smoothed target's ratio to N*
KERNEL_NAMES = {v: k for k, v in KERNEL_IDS.items()}


@dataclass(frozen=True)
class APMSettings:
    kernel: str = "wendland_c6"
    neighbours: int | None = None  # None: the kernel's default (300 for Wendland C6)
    max_iterations: int = 100
    xi: float = 0.15  # step coefficient of R20b eq. 40 (module doc)
    max_step: float = 0.1  # largest move per iteration, in units of h_a
    pressure_floor: float = 0.1  # METHOD.md 9.2 step d
    nu_ratio_max: float = 2.0  # METHOD.md 9.2 step 6 (nuratio_thres)
    nu_iterations: int = 50  # METHOD.md 9.2 step 6 (mass_it, at most 50)
    stall_window: int = 20  # stop when the interior error has stalled for this many steps (relax)
    equatorial: bool = False
    seed: int = 0
    start: str = "stretched"  # STARTS

    @property
    def n_nb(self):
        return self.neighbours if self.neighbours is not None else DEFAULT_NEIGHBOURS[self.kernel]


def check_request(n, settings):
    """Refuse a particle request that cannot work, with one sentence."""
    if settings.kernel not in KERNEL_IDS:
        raise UserInputError(f"unknown kernel '{settings.kernel}'; choose one of {', '.join(KERNEL_IDS)}")
    if settings.n_nb < 8:
        raise UserInputError(f"the neighbour number must be at least 8 (got {settings.n_nb})")
    if n < 4 * (settings.n_nb + 1):
        raise UserInputError(
            f"{n} particles are too few for {settings.n_nb} neighbours each: use at least "
            f"{4 * (settings.n_nb + 1)} particles or fewer neighbours")
    if settings.equatorial and n % 2:
        raise UserInputError(f"equatorial symmetry needs an even particle number (got {n})")
    if settings.start not in STARTS:
        raise UserInputError(f"unknown APM start '{settings.start}'; choose one of {', '.join(STARTS)}")
    if settings.max_iterations < 0:
        raise UserInputError("the number of APM iterations cannot be negative")


@numba.njit(parallel=True, cache=True)
def _displacement(pos, vol, pi, h, offsets, indices, kid, xi, max_step, n_move):
    """dr_a = -xi h_a^2 sum_b V_b (Pi_a + Pi_b) grad_a W_ab(h_a), |dr_a| <= max_step h_a."""
    out = np.zeros((n_move, 3))
    for a in prange(n_move):
        ha = h[a]
        sx = sy = sz = 0.0
        for m in range(offsets[a], offsets[a + 1]):
            b = indices[m]
            dx, dy, dz = pos[a, 0] - pos[b, 0], pos[a, 1] - pos[b, 1], pos[a, 2] - pos[b, 2]
            r = np.sqrt(dx * dx + dy * dy + dz * dz)
            c = vol[b] * (pi[a] + pi[b]) * dw_dr(r, ha, kid) / r
            sx += c * dx
            sy += c * dy
            sz += c * dz
        f = -xi * ha * ha
        dx, dy, dz = f * sx, f * sy, f * sz
        d = np.sqrt(dx * dx + dy * dy + dz * dz)
        cap = max_step * ha
        s = cap / d if d > cap else 1.0
        out[a, 0], out[a, 1], out[a, 2] = s * dx, s * dy, s * dz
    return out


def _ghost_shell(target, nu, outer_density, thickness, equatorial, rng):
    """Fixed FCC ghosts in R_s <= r < R_s + thickness (R_s: the surface radius in the point's
    direction), spaced like the outermost particles.

    They are a wall: they carry no density, and the neutral artificial pressure Pi = 1, so a
    surface particle sees neighbours on every side and is not pushed out by its own pressure."""
    cell = (4.0 * nu / outer_density) ** (1.0 / 3.0)  # 4 FCC points per cubic cell
    r_out = target.R + thickness
    n_est = int(4.0 * (4.0 / 3.0) * math.pi * (r_out / cell) ** 3) + 8
    pts = fcc_ball(n_est + (n_est % 2), equatorial=equatorial, rng=rng) * cell
    r = np.linalg.norm(pts, axis=1)
    s = target.scaled_radius(pts)
    surface = np.divide(r, s, out=np.full_like(r, np.inf), where=s > 0)
    return pts[(s >= 1.0) & (r < surface + thickness)]


def _neighbours(pos, n_nb, h_guess=None):
    """Exact-neighbour h and gather lists; h_guess (the last iteration's h) seeds a ball query
    that gives the same result as the k-NN heap at about half the cost."""
    tree = build_tree(pos)
    return smoothing_lengths_and_neighbours(pos, n_nb, tree, h_guess=h_guess)


def _ball_quadrature(n_radial=8):
    """Nodes (q, 3) in the unit ball and weights (q,) for int f d^3x: Gauss-Legendre in r
    (weight r^2) times the 14-point degree-5 sphere rule (6 axes with weight 1/15, 8 cube
    diagonals with 3/40 of 4 pi), rotated from shell to shell so that no ray is sampled twice."""
    x, w = np.polynomial.legendre.leggauss(n_radial)
    r = 0.5 * (x + 1.0)
    w_r = 4.0 * np.pi * r**2 * 0.5 * w
    diagonals = np.array([[a, b, c] for a in (1, -1) for b in (1, -1) for c in (1, -1)]) / math.sqrt(3)
    dirs = np.vstack([np.eye(3), -np.eye(3), diagonals])
    w_dir = np.concatenate([np.full(6, 1.0 / 15.0), np.full(8, 3.0 / 40.0)])
    nodes, weights = [], []
    for k in range(n_radial):
        c, s = math.cos(0.7 * k), math.sin(0.7 * k)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
            [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        nodes.append(r[k] * dirs @ rot.T)
        weights.append(w_r[k] * w_dir)
    return np.vstack(nodes), np.concatenate(weights)


_BALL = _ball_quadrature()


def smoothed_density(target, pos, h, kid, chunk=20000):
    """<N*>_a = int N*(x) W(|x_a - x|, h_a) d^3x / int W (module doc) at star-centred points, by
    the 112-point ball rule over the kernel's support 2 h_a; dividing by the rule's own int W
    makes a constant exact. Converged to 1e-5 against 16 radial nodes on the TOV star."""
    nodes, weights = _BALL
    u = np.linalg.norm(nodes, axis=1)
    out = np.empty(len(pos))
    for i in range(0, len(pos), chunk):
        p, hh = pos[i:i + chunk], h[i:i + chunk]
        pts = p[:, None, :] + (2.0 * hh)[:, None, None] * nodes[None]
        wk = weights[None, :] * w_array(2.0 * hh[:, None] * u[None, :], hh[:, None], KERNEL_NAMES[kid])
        dens = target.density(pts.reshape(-1, 3)).reshape(pts.shape[:2])
        out[i:i + chunk] = np.sum(wk * dens, axis=1) / np.sum(wk, axis=1)
    return out


def _uniform_start(target, lattice, settings, rng):
    """The "lattice" and "random" starts (module doc), pulled inside the surface."""
    pos = lattice * (0.98 * target.R / np.max(np.linalg.norm(lattice, axis=1)))
    if settings.start == "random":
        spacing = (4.0 / 3.0 * math.pi * target.R**3 / len(pos)) ** (1.0 / 3.0)
        pos = pos + JITTER * spacing * rng.normal(size=pos.shape)
        if settings.equatorial:
            half = len(pos) // 2
            pos[:half, 2] = np.abs(pos[:half, 2])
            pos[half:] = pos[:half] * np.array([1.0, 1.0, -1.0])
    s = target.scaled_radius(pos)
    return pos * np.minimum(1.0, 0.98 / np.maximum(s, 1e-300))[:, None]


def _error_stats(dN, s):
    inner = np.abs(dN[s < INTERIOR])
    return float(np.median(inner)), float(np.percentile(inner, 90))


def relax(target, n, settings=APMSettings(), progress=None):
    """Place n equal-baryon-number particles on `target` (see the module doc) by the APM.

    The iteration keeps the configuration with the smallest 90th-percentile interior density
    error against the smoothed target it has seen (the start included) and stops when the error
    has stalled (see the loop). Returns (positions (n,3), history dict of per-iteration arrays,
    ghost count, index of the kept configuration). progress(iteration, total, median_err,
    p90_err) is called once per iteration.
    """
    check_request(n, settings)
    rng = np.random.default_rng(settings.seed)
    kid = kernel_id(settings.kernel)
    lattice = fcc_ball(n, settings.equatorial, rng)
    pos = target.stretch(lattice)
    nu = target.M_b / n
    # Ghost wall: FCC spaced like the outermost 2 % of the stretched lattice's particles (mean
    # target density there), one full kernel support of those particles thick, whatever the start.
    s = target.scaled_radius(pos)
    outer = s >= np.quantile(s, 0.98)
    outer_density = float(np.mean(target.density(pos[outer])))
    h0, _, _ = _neighbours(pos, settings.n_nb)
    ghosts = _ghost_shell(target, nu, outer_density, 2.2 * float(np.max(h0[outer])),
                          settings.equatorial, rng)
    n_all = n + len(ghosts)
    nu_real = np.where(np.arange(n_all) < n, nu, 0.0)  # ghosts add no density ...
    ghost_vol = nu / outer_density  # ... but have a volume for the pressure sum
    if settings.start != "stretched":
        pos = _uniform_start(target, lattice, settings, rng)
    history = {k: [] for k in ("median_error", "p90_error", "max_step")}
    best, stalled, best_pos, best_it = np.inf, 0, pos, 0
    h_prev = None
    for it in range(settings.max_iterations):
        all_pos = np.concatenate([pos, ghosts])
        h, off, idx = _neighbours(all_pos, settings.n_nb, h_prev)
        h_prev = h
        dens = density_sum(all_pos, nu_real, h, off, idx, kid)
        tgt = target.density(pos)
        if it % SMOOTHING_EVERY == 0:  # the ratio moves slowly with the particles
            smoothing = smoothed_density(target, pos, h[:n], kid) / np.where(tgt > 0.0, tgt, 1.0)
        tgt = tgt * smoothing
        dN = np.where(tgt > 0.0, dens[:n] / np.where(tgt > 0.0, tgt, 1.0) - 1.0, 0.0)
        pi = np.ones(n_all)  # ghosts: the neutral pressure of a correct density
        pi[:n] = 1.0 + np.clip(dN, settings.pressure_floor - 1.0, 1.0)
        vol = np.full(n_all, ghost_vol)
        vol[:n] = nu / dens[:n]
        step = _displacement(all_pos, vol, pi, h, off, idx, kid, settings.xi, settings.max_step, n)
        new = pos + step
        outside = target.scaled_radius(new) >= 1.0
        new[outside] = pos[outside]  # a move into vacuum is rejected (METHOD.md 9.2 step f)
        if settings.equatorial:
            half = n // 2
            new[:half, 2] = np.abs(new[:half, 2])
            new[half:] = new[:half] * np.array([1.0, 1.0, -1.0])
        else:
            new -= new.mean(axis=0) - target.centroid  # equal nu: the centre of mass stays
        # Enclosed-mass constraint: re-stretch radially so that the particle of rank k in
        # radius encloses (k + 1/2)/n of M_b. The APM then only rearranges particles locally
        # and cannot drain mass from the centre or pile it up under the surface, which the
        # unconstrained iteration does wherever the target falls to zero.
        pos = target.stretch(new)
        med, p90 = _error_stats(dN, target.scaled_radius(all_pos[:n]))
        if p90 < best:  # the error just measured belongs to the positions before this step
            best_pos, best_it = all_pos[:n], it
        history["median_error"].append(med)
        history["p90_error"].append(p90)
        history["max_step"].append(float(np.max(np.linalg.norm(step, axis=1) / h[:n])))
        if progress is not None:
            progress(it + 1, settings.max_iterations, med, p90)
        # A stall: for stall_window steps running, no gain of 0.1 % on the error stall_window
        # steps before. The first steps from an ordered start raise the error (the lattice's
        # order is lost) for up to ~10 steps before they lower it, so the window is longer.
        w = settings.stall_window
        p90s = history["p90_error"]
        stalled = stalled + 1 if it >= w and p90 >= (1.0 - 1e-3) * p90s[it - w] else 0
        best = min(best, p90)
        if stalled >= w:
            break
    return best_pos, {k: np.asarray(v) for k, v in history.items()}, len(ghosts), best_it


def correct_baryon_numbers(target, pos, settings):
    """Final baryon numbers (METHOD.md 9.2 steps 6-7) and the SPH quantities that go with them.

    Particles whose kernel lies inside the star (no surface flag from div r) get
    nu_a = N*(r_a)/sum_b W_ab, then up to nu_iterations sweeps nu_a <- nu_a (1 - dN_a) with dN
    clipped to 5 % (SPHINCS_ID's mass_it). Surface particles, whose truncated kernels cannot
    measure the density, share equally what the others leave of M_b: raising them to make up
    for the truncation would move mass outwards and spoil the enclosed baryon number. Always
    max(nu)/min(nu) <= nu_ratio_max and sum nu = M_b."""
    kid = kernel_id(settings.kernel)
    n = len(pos)
    h, off, idx = _neighbours(pos, settings.n_nb)
    count_density = density_sum(pos, np.ones(n), h, off, idx, kid)
    tgt = target.density(pos)
    _, _, _, divr = quality_indicators(pos, 1.0 / count_density, h, off, idx, kid)
    fix = surface_flags(divr) == 0
    nu_mean = target.M_b / n
    lo, hi = nu_mean / math.sqrt(settings.nu_ratio_max), nu_mean * math.sqrt(settings.nu_ratio_max)

    def close(nu):
        """Surface particles share what the others leave of M_b; then clip and normalise."""
        if np.any(~fix):
            nu[~fix] = (target.M_b - nu[fix].sum()) / np.count_nonzero(~fix)
        nu = np.clip(nu, lo, hi)
        return nu * (target.M_b / nu.sum())

    nu = close(np.where(fix, tgt / count_density, nu_mean))
    n_star = density_sum(pos, nu, h, off, idx, kid)
    for _ in range(settings.nu_iterations):
        dN = np.clip(n_star / tgt - 1.0, -0.05, 0.05)
        if np.mean(np.abs(dN[fix])) < 1e-5:
            break
        nu = close(np.where(fix, nu * (1.0 - dN), nu))
        n_star = density_sum(pos, nu, h, off, idx, kid)
    q1, q2, q3, divr = quality_indicators(pos, nu / n_star, h, off, idx, kid)
    return {"baryon_number": nu, "smoothing_length": h, "N_star": n_star, "N_star_target": tgt,
            "Q1": q1, "Q2": q2, "Q3": q3, "div_r": divr}


def place(target, n, settings=APMSettings(), progress=None):
    """relax, then correct_baryon_numbers: what a star file gets. From the stretched start, the
    start itself is corrected too and kept if its interior p90 error against N* is the smaller
    one: a stretched lattice with fitted baryon numbers can beat the relaxed particles (the
    TOV star at 300 neighbours: 6.8e-4 against 9e-4 at N = 20000), and never does on a binary.
    Returns (positions, correct_baryon_numbers's dict, history, attributes)."""
    pos, history, n_ghost, best_it = relax(target, n, settings, progress)
    sph = correct_baryon_numbers(target, pos, settings)
    p90 = _final_p90(target, pos, sph)
    attrs = {"iterations": len(history["median_error"]), "ghost_particles": n_ghost,
             "relaxed_iteration": best_it, "relaxed_final_p90": p90}
    if settings.start == "stretched" and best_it > 0:
        start = relax(target, n, replace(settings, max_iterations=1))[0]
        start_sph = correct_baryon_numbers(target, start, settings)
        attrs["start_final_p90"] = _final_p90(target, start, start_sph)
        if attrs["start_final_p90"] < p90:
            pos, sph, best_it = start, start_sph, 0
    return pos, sph, history, attrs | {"kept_iteration": best_it}


def _final_p90(target, pos, sph):
    inner = target.scaled_radius(pos) < INTERIOR
    return float(np.percentile(np.abs(sph["N_star"][inner] / sph["N_star_target"][inner] - 1.0), 90))


def build_particles(star, n, settings=APMSettings(), progress=None):
    """APM placement plus baryon-number correction: the particle datasets of a star file.

    Returns (datasets, apm group datasets, apm group attributes)."""
    t0 = time.perf_counter()
    pos, sph, history, placed = place(StarTarget(star), n, settings, progress)
    r = np.linalg.norm(pos, axis=1)
    psi = star.at_isotropic_radius(r, "psi")
    n_rest = sph["N_star"] / psi**6  # rest-frame density from the SPH estimate (METHOD.md 9.2 step 8)
    eos = star.eos
    eps = eos.eps_cold(n_rest)
    particles = {
        "position": pos,
        "velocity": np.zeros_like(pos),
        "baryon_number": sph["baryon_number"],
        "smoothing_length": sph["smoothing_length"],
        "N_star": sph["N_star"],
        "density": n_rest,
        "specific_internal_energy": eps,
        "pressure": eos.pressure(n_rest, eps),
        "lorentz_factor": np.ones(n),  # static star: Eulerian W = 1 (Theta = W / alpha)
        "id": np.arange(n, dtype=np.int64),
        "surface": surface_flags(sph["div_r"]),
        "div_r": sph["div_r"],
        "Q1": sph["Q1"], "Q2": sph["Q2"], "Q3": sph["Q3"],
    }
    attrs = {k: v for k, v in asdict(settings).items() if v is not None}
    attrs |= placed | {"neighbours": settings.n_nb, "wall_seconds": time.perf_counter() - t0}
    return particles, history, attrs
