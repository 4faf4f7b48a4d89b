"""LORENE binary neutron stars: parameter files, the Bin_star driver, and reading its output.

LORENE's Bin_star codes (`init_bin`, `coal`; Gourgoulhon et al. 2001, PRD 63, 064029;
Taniguchi & Gourgoulhon 2002, PRD 66, 104019; METHOD.md 9.3) compute quasi-equilibrium
irrotational or corotating binaries in the conformally flat (IWM) approximation. LORENE is
GPL-2 and optional: everything that links it lives in the separately licensed `lorene/`
directory (the driver plus `bns_export`, which evaluates a `resu.d` at given points); this
module only writes text parameter files, runs those programs as subprocesses and reads the
raw float64 files they write. Unit conversions are in `stages/physics/units.py` (LORENE
section) and nowhere else.

LORENE's frame: star 1 on the negative x axis, star 2 on the positive one, orbital angular
momentum along +z. The exported shift is LORENE's N^i, which has the opposite sign of the
standard 3+1 shift: beta^i = -N^i.
"""

import math
import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stages.errors import UserInputError
from stages.physics import units

# Collocation points (nr, nt, np) per domain for --resolution nr; 4 domains, 1 inside the star
# (LORENE's Bin_star parameter sets: 9x7x4 test, 17x13x12, 25x17x16, 33x25x24 production).
RESOLUTIONS = {9: (9, 7, 4), 17: (17, 13, 12), 25: (25, 17, 16), 33: (33, 25, 24)}
DOMAIN_BOUNDS = (0.0, 1.0, 1.5, 2.5)  # inner radii of the domains, in stellar radii

INSTALL_HINT = ("LORENE is not installed: on Debian/Ubuntu run 'apt-get install liblorene-dev "
                "lorene-codes-src liblorene-export-debian0 gfortran g++ make' and then "
                "'make -C lorene'")

# Fields written by bns_export, in its order.
EXPORT_FIELDS = ("nnn", "beta_x", "beta_y", "beta_z",
                 "g_xx", "g_xy", "g_xz", "g_yy", "g_yz", "g_zz",
                 "k_xx", "k_xy", "k_xz", "k_yy", "k_yz", "k_zz",
                 "nbar", "ener_spec", "u_euler_x", "u_euler_y", "u_euler_z")


@dataclass(frozen=True)
class BinaryRequest:
    """An equal- or unequal-mass binary for LORENE's Bin_star driver.

    The EOS: a polytrope P = K rho^gamma (K, gamma in code units), or with `pieces` =
    (log10 p1 [dyn/cm^2], Gamma1, Gamma2, Gamma3) a Read et al. (2009) piecewise polytrope,
    which LORENE takes as Eos_multi_poly (type 110) with one crust piece, the densest of the
    SLy crust (Gamma 1.35692, K 3.99874e-8 cgs; eos.SLY_CRUST), where our EOS has all four:
    the two differ below 2.6e12 g/cm^3 only. Baryon masses in Msun; separation: coordinate
    distance between the density maxima in km (LORENE's km)."""

    baryon_mass: tuple  # (star 1, star 2) [Msun]
    separation_km: float
    K: float | None = None
    gamma: float | None = None
    pieces: tuple | None = None
    irrotational: bool = True
    resolution: int = 17
    max_steps: int = 400
    threshold: float = 1e-7  # relative change of the enthalpy that ends coal's iteration

    def __post_init__(self):
        if self.resolution not in RESOLUTIONS:
            raise UserInputError(f"--resolution must be one of {', '.join(map(str, RESOLUTIONS))} "
                                 f"radial points per domain, not {self.resolution}")
        if self.pieces is None and not (self.K is not None and self.gamma is not None
                                        and self.K > 0 and 1.0 < self.gamma < 4.0):
            raise UserInputError(f"LORENE's polytrope needs K > 0 and 1 < gamma < 4 "
                                 f"(got K = {self.K}, gamma = {self.gamma})")
        if any(not (m > 0) for m in self.baryon_mass):
            raise UserInputError("the baryon masses must be positive numbers of Msun")
        if not (self.separation_km > 0):
            raise UserInputError("the separation must be a positive length")

    @property
    def kappa(self):
        """LORENE's kappa [rho_nuc c^2 / n_nuc^gamma] of the polytrope."""
        return units.K_to_lorene_kappa(self.K, self.gamma)

    def eos(self):
        """Our cold EOS of the request (stages.physics.eos)."""
        from stages.physics.eos import make_eos

        if self.pieces is None:
            return make_eos("polytrope", K=self.K, gamma=self.gamma)
        return make_eos("piecewise", log10_p1=self.pieces[0], gammas=self.pieces[1:])


def _eos_file(req):
    if req.pieces is not None:
        return _multi_poly_file(req)
    return (f"1\tType of the EOS (cf. documentation of Eos::eos_from_file)\n"
            f"Polytrope\n"
            f"{req.gamma!r}\tadiabatic index gamma\n"
            f"{req.kappa!r}\tpressure coefficient kappa [rho_nuc c^2 / n_nuc^gamma]\n"
            f"1.\tmean particle mass [m_b]\n")


def _multi_poly_file(req):
    """Eos_multi_poly's formatted file: npeos, the indices, kappa0 of the crust in
    (g/cm^3)^(1 - Gamma0), log10 of p1/c^2 in g/cm^3 at rho1, log10 of the core's dividing
    densities (the last is read, not used), the buffer widths (0: none)."""
    from stages.physics.eos import RHO1_CGS, RHO2_CGS, SLY_CRUST

    log10_p1, *core = req.pieces
    gamma0, kappa0 = SLY_CRUST[-1]
    gammas = [gamma0, *core]
    log_rho = [math.log10(RHO1_CGS), math.log10(RHO2_CGS), math.log10(RHO2_CGS)]
    lines = ["110\tType of the EOS (cf. documentation of Eos::eos_from_file)",
             "Multi-polytrope (Read et al. 2009, one crust piece)",
             f"{len(gammas)}\tnpeos: number of polytropes"]
    lines += [f"{g!r}\tgamma[{i}]" for i, g in enumerate(gammas)]
    lines += [f"{kappa0!r}\tkappa0 [(g/cm^3)^(1-gamma0)]",
              f"{log10_p1 - 2.0 * math.log10(units.C_CGS)!r}\tlogP1: log10(p1/c^2 [g/cm^3])"]
    lines += [f"{r!r}\tlogRho[{i}]" for i, r in enumerate(log_rho)]
    lines += [f"0.\tdecInc[{i}]" for i in range(len(gammas) - 1)]
    return "\n".join(lines) + "\n"


def _grid_file(req):
    nr, nt, nph = RESOLUTIONS[req.resolution]
    lines = ["# Multi-grid parameters", "#######################",
             f"{len(DOMAIN_BOUNDS)}\tnz: total number of domains",
             "1\tnzet: number of domains inside the star",
             f"{nt}\tnt: number of points in theta (the same in each domain)",
             f"{nph}\tnp: number of points in phi   (the same in each domain)",
             "# Number of points in r and (initial) inner boundary of each domain:"]
    lines += [f"{nr}\t{b!r}\t<- nr & min(r) in domain {i}" for i, b in enumerate(DOMAIN_BOUNDS)]
    return "\n".join(lines) + "\n"


def _init_file(req, enthalpy):
    rot = 1 if req.irrotational else 0
    return ("# Physical parameters for the binary initial conditions\n"
            "#######################################################\n"
            "1\t<- 1 for a relativistic computation, 0 for a Newtonian one\n"
            f"{req.separation_km!r}\t<- coordinate distance between the two stellar centers [km]\n"
            f"{enthalpy[0]!r}\t<- initial central enthalpy of star 1\n"
            f"{rot}\t<- rotational state of star 1 : 1 = irrotational, 0 = corotating\n"
            f"{enthalpy[1]!r}\t<- initial central enthalpy of star 2\n"
            f"{rot}\t<- rotational state of star 2 : 1 = irrotational, 0 = corotating\n")


# coal's parameters (the order is fixed by coal.C); the values are those of LORENE's
# Parameters/Akmal_irrot sets, with mer_masse = 20 so that the baryon masses converge.
_COAL = (("relax", "0.5", "Relaxation factor in the main iteration"),
         ("mermax_eqb", "1", "Maximum number of steps in Etoile_bin::equilibrium"),
         ("prompt", "1", "1 if no pause during the computation"),
         ("graph", "0", "1 if graphical outputs during the computation"),
         ("seuil", None, "Threshold on the enthalpy relative change for ending the computation"),
         ("fmer_stop", "2", "Step interval between pauses in the main iteration"),
         ("fmer_save", "5", "Step interval between safeguards of the whole configuration"),
         ("mermax_poisson", "4", "Maximum number of steps in Map_et::poisson"),
         ("relax_poisson", "1.5", "Relaxation factor in Map_et::poisson"),
         ("mermax_potvit", "4", "Maximum number of steps in Map_radial::poisson_compact"),
         ("relax_potvit", "0.5", "Relaxation factor in Map_radial::poisson_compact"),
         ("mer_masse", "20", "Step from which the baryon mass is forced to converge"),
         ("aexp_masse", "0.5", "Exponent for the increase factor of the central enthalpy"),
         ("fmer_udp_met", "8", "Step interval between metric updates"),
         ("ind_rel_met", "1", "1 if relaxation of the metric, 0 if not"),
         ("relax_met", "0.65", "Relaxation factor of the metric (used only if ind_rel_met=1)"),
         ("relax_omeg", "0.75", "Relaxation factor on Omega (orbital angular velocity)"),
         ("fact_omeg_min", "0.7", "fact_omeg_min * omega = low bound in the omega search"),
         ("fact_omeg_max", "1.3", "fact_omeg_max * omega = high bound in the omega search"),
         ("thres_adapt1", "0.", "threshold on dH/dr for the adaptation of the mapping in star 1"),
         ("thres_adapt2", "0.", "threshold on dH/dr for the adaptation of the mapping in star 2"),
         ("reduce_shift", "0.6", "factor by which the initial analytical shift is reduced"))


def _coal_file(req):
    lines = ["# Parameters for the binary equilibrium computation by coal",
             "###################################################################",
             "ini.d",
             "1.\tfact_separ : Factor by which the initial separation is multiplied",
             f"{req.baryon_mass[0]!r}\tmbar_voulue[0] : Baryon mass required for star 1 [M_sol]",
             f"{req.baryon_mass[1]!r}\tmbar_voulue[1] : Baryon mass required for star 2 [M_sol]",
             "###################################################################",
             f"{req.max_steps}\tmermax : Maximum number of steps in the main iteration"]
    for name, value, what in _COAL:
        value = repr(req.threshold) if name == "seuil" else value
        lines.append(f"{value}\t{name} : {what}")
    return "\n".join(lines) + "\n"


def initial_enthalpy(eos, baryon_mass):
    """Central log-enthalpy H_c = ln(1 + eps_c + P_c/rho_c) of the isolated TOV star of this
    baryon mass: init_bin's starting guess (coal then adjusts it)."""
    from scipy.optimize import brentq

    from stages.initial_data import tov

    m_max, rc_max, _ = tov.maximum_mass(eos)
    mb_max = tov.tov_figures(eos, rc_max)[1]
    if baryon_mass >= mb_max:
        raise UserInputError(f"no stable star of this EOS has a baryon mass of "
                             f"{baryon_mass:g} Msun (the most massive one has {mb_max:.4f})")
    rc = brentq(lambda r: tov.tov_figures(eos, r)[1] - baryon_mass, 1e-7, rc_max, xtol=1e-14)
    star = tov.solve_tov(eos, rc)
    h = 1.0 + eos.eps_cold(rc).item() + eos.p_cold(rc).item() / rc
    return math.log(h), star


def parameter_files(req):
    """{file name: text} of LORENE's Bin_star parameter files, and the isolated-star radii [km]
    (areal R of the TOV star of each baryon mass) used to refuse touching stars."""
    h, radii = [], []
    eos = req.eos()
    for mb in req.baryon_mass:
        hc, star = initial_enthalpy(eos, mb)
        h.append(hc)
        radii.append(units.code_to_lorene_km(star.R_iso))
    if req.separation_km <= 1.1 * (radii[0] + radii[1]):
        raise UserInputError(f"at a separation of {req.separation_km:g} km the stars (isotropic "
                             f"radii {radii[0]:.2f} and {radii[1]:.2f} km) touch or nearly "
                             f"touch: use more than {1.1 * (radii[0] + radii[1]):.1f} km")
    eos_text, grid = _eos_file(req), _grid_file(req)
    return {"par_eos1.d": eos_text, "par_eos2.d": eos_text, "par_grid1.d": grid, "par_grid2.d": grid,
            "par_init.d": _init_file(req, h), "parcoal.d": _coal_file(req)}, radii


# --- programs --------------------------------------------------------------------------------

def lorene_dir():
    """The GPL bridge directory (repository's lorene/, or $SPHINCS_LORENE_DIR)."""
    env = os.environ.get("SPHINCS_LORENE_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "lorene"


def lorene_installed():
    """None if LORENE's libraries and Bin_star sources are present, else the reason."""
    home = Path(os.environ.get("HOME_LORENE", "/usr/lib/x86_64-linux-gnu/lorene"))
    if not (home / "Lib").is_dir() or not Path("/usr/share/lorene/Codes/Bin_star/coal.C").exists():
        return INSTALL_HINT
    if shutil.which("make") is None or shutil.which("g++") is None:
        return INSTALL_HINT
    return None


def programs():
    """Paths of init_bin, coal and bns_export, building them (make -C lorene) on first use."""
    base = lorene_dir()
    paths = {name: base / "build" / name for name in ("init_bin", "coal", "bns_export")}
    if all(p.exists() for p in paths.values()):
        return paths
    reason = lorene_installed()
    if reason:
        raise UserInputError(reason)
    res = subprocess.run(["make", "-s", "-C", str(base)], capture_output=True, text=True)
    if res.returncode != 0 or not all(p.exists() for p in paths.values()):
        last = (res.stderr.strip().splitlines() or ["no output"])[-1]
        raise UserInputError(f"building the LORENE bridge (make -C {base}) failed: {last}")
    return paths


_STEP = re.compile(r"^step = (\d+)\s+diff_ent \(1\) \(2\) \(1\)<->\(2\) :\s*(\S+)")


def run_bin_star(req, workdir, progress=None):
    """Write the parameter files into `workdir`, run init_bin and coal there, and return the
    path of resu.d, the figures of calcul.d and the wall time. progress(step, max, diff_ent)."""
    workdir = Path(workdir)
    files, radii = parameter_files(req)
    exe = programs()
    workdir.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (workdir / name).write_text(text)
    t0 = time.perf_counter()
    with open(workdir / "init_bin.log", "w") as log:
        res = subprocess.run([str(exe["init_bin"])], cwd=workdir, stdout=log, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL)
    if res.returncode != 0 or not (workdir / "ini.d").exists():
        raise UserInputError(f"LORENE's init_bin failed (exit {res.returncode}); see "
                             f"{workdir / 'init_bin.log'}")
    with open(workdir / "coal.log", "w") as log:
        proc = subprocess.Popen([str(exe["coal"])], cwd=workdir, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True,
                                errors="replace")
        for line in proc.stdout:
            log.write(line)
            m = _STEP.match(line)
            if m and progress is not None:
                progress(int(m.group(1)), req.max_steps, float(m.group(2)))
        rc = proc.wait()
    if rc != 0 or not (workdir / "resu.d").exists():
        raise UserInputError(f"LORENE's coal failed (exit {rc}); see {workdir / 'coal.log'}")
    figures = read_calcul(workdir / "calcul.d")
    figures["wall_seconds"] = time.perf_counter() - t0
    figures["isolated_radius_km"] = radii
    return workdir / "resu.d", figures


def read_calcul(path):
    """Omega, the virial errors and the step count from coal's calcul.d."""
    text = Path(path).read_text(errors="replace")
    out = {}
    pats = {"omega_rad_s": r"Omega = (\S+) rad/s", "half_adm_mass": r"1/2 ADM mass :\s+(\S+)",
            "angular_momentum": r"Total angular momentum :\s+(\S+)",
            "steps": r"Number of steps : (\d+)", "virial_M": r"VE\(M\)=\s*(\S+)",
            "virial_GB": r"VE\(GB\)=\s*(\S+)", "virial_FUS": r"VE\(FUS\)=\s*(\S+)",
            "separation_km": r"Coordinate separation : (\S+) km"}
    for key, pat in pats.items():
        m = re.search(pat, text)
        if m:
            out[key] = float(m.group(1))
    return out


# --- reading a solution at points --------------------------------------------------------------

def check_resu(path):
    """Refuse a missing file or one that is not a LORENE Bin_star resu.d, by its header: the step
    count (native int), then Mg3d's number of domains (1..50) and radial points (1..257),
    which LORENE writes big-endian."""
    p = Path(path)
    if not p.is_file():
        raise UserInputError(f"{path} does not exist")
    head = p.read_bytes()[:12]
    if len(head) < 12:
        raise UserInputError(f"{path} is not a LORENE binary (resu.d) file: it is too short")
    mer = int(np.frombuffer(head[:4], dtype="<i4")[0])
    nz, nr0 = (int(v) for v in np.frombuffer(head[4:], dtype=">i4"))
    if not (0 <= mer < 10**7 and 1 <= nz <= 50 and 1 <= nr0 <= 257):
        raise UserInputError(f"{path} is not a LORENE Bin_star resu.d file (its header reads "
                             f"step {mer}, {nz} domains)")


def evaluate(resu, x_code, workdir):
    """Evaluate the LORENE solution `resu` at points x_code (N,3) in code units.

    Returns (fields, figures): fields in code units with the standard 3+1 signs
    (alpha, beta^i = -N^i, gamma_ij, K_ij, rho (baryon rest-mass density), eps, U^i the
    Eulerian velocity); figures: LORENE's global numbers in its units (km, rad/s, Msun)."""
    check_resu(resu)
    exe = programs()["bns_export"]
    workdir = Path(workdir)
    x_km = units.code_to_lorene_km(np.ascontiguousarray(x_code, dtype=np.float64))
    n = len(x_km)
    pts = workdir / "points.bin"
    with open(pts, "wb") as f:
        np.array([n], dtype="<i8").tofile(f)
        for d in range(3):
            np.ascontiguousarray(x_km[:, d]).astype("<f8").tofile(f)
    out = workdir / "fields"
    res = subprocess.run([str(exe), str(Path(resu).resolve()), str(pts), str(out)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        why = (res.stderr.strip().splitlines() or [f"exit status {res.returncode}"])[-1]
        raise UserInputError(f"LORENE could not read {resu} as a Bin_NS solution ({why})")
    raw = np.fromfile(f"{out}.bin", dtype="<f8").reshape(len(EXPORT_FIELDS), n)
    figures = {}
    for line in Path(f"{out}.txt").read_text().splitlines():
        key, value = line.split(" ", 1)
        figures[key] = value.strip('"') if value.startswith('"') else float(value)
    return convert_fields(dict(zip(EXPORT_FIELDS, raw, strict=True))), figures


def convert_fields(raw):
    """bns_export's fields (LORENE units and signs) -> code units, standard signs."""
    f = {"alpha": raw["nnn"]}
    for d in "xyz":
        f[f"beta_{d}"] = -raw[f"beta_{d}"]
        f[f"U_{d}"] = raw[f"u_euler_{d}"]
    for c in ("xx", "xy", "xz", "yy", "yz", "zz"):
        f[f"gamma_{c}"] = raw[f"g_{c}"]
        f[f"K_{c}"] = units.lorene_curvature_to_code(raw[f"k_{c}"])
    f["rho"] = units.lorene_density_to_code(raw["nbar"])
    f["eps"] = np.where(f["rho"] > 0.0, raw["ener_spec"], 0.0)
    return f


def figures_in_code_units(fig):
    """LORENE's global figures (km, rad/s, Msun, G Msun^2/c) in code units."""
    return {"omega": units.lorene_omega_to_code(fig["omega"]),
            "separation": units.lorene_km_to_code(fig["dist"]),
            "baryon_mass": [fig["mass1_b"], fig["mass2_b"]],
            "adm_mass": fig["mass_adm"], "angular_momentum": fig["angu_mom"]}


def solution_eos(fig, eos=None):
    """Our EOS of a LORENE solution: its polytrope (from LORENE's figures), or for any other
    EOS the one given, which must be that the solution was made with (a piecewise polytrope
    made by this program: sphincs-id bns --eos SLy)."""
    from stages.physics.eos import make_eos

    g1, g2 = fig["gamma_poly1"], fig["gamma_poly2"]
    if g1 == 0.0 or g2 == 0.0:
        if eos is None or eos.kind != "piecewise":
            raise UserInputError(f"the LORENE solution uses the EOS {fig['eos_name1']}, not a "
                                 f"polytrope: give the piecewise polytrope it was made with "
                                 f"(e.g. --eos SLy)")
        return eos
    if g1 != g2 or fig["kappa_poly1"] != fig["kappa_poly2"]:
        raise UserInputError("the LORENE solution has two different EOSs; only a common one is "
                             "imported")
    poly = make_eos("polytrope", K=units.lorene_kappa_to_K(fig["kappa_poly1"], g1), gamma=g1)
    if eos is not None and (eos.kind != "polytrope" or not np.allclose(
            eos.table[2:], poly.table[2:], rtol=1e-9)):
        raise UserInputError(f"the LORENE solution is the polytrope K = {poly.params['K']:.6g}, "
                             f"gamma = {g1:g}, not the EOS given ({eos.name})")
    return poly


# --- the solution on the nested mesh -----------------------------------------------------------

def default_layout(fig, levels=None, points=64, outer=None, symmetry="bitant"):
    """A mesh for a LORENE binary: outer boundary 4 separations (code units unless given), and
    as many levels as keep the finest one around both stars with a margin of a quarter radius."""
    from stages.spacetime.mesh import MeshLayout

    sep = units.lorene_km_to_code(fig["dist"])
    radius = units.lorene_km_to_code(max(fig["rad1_x_opp"], fig["rad2_x_opp"],
                                         fig["rad1_x_comp"], fig["rad2_x_comp"]))
    outer = 4.0 * sep if outer is None else outer
    reach = 0.5 * units.lorene_km_to_code(fig["dist_mass"]) + 1.25 * radius
    if outer <= reach:
        raise UserInputError(f"the outer boundary ({outer:.4g}) must lie outside the stars, "
                             f"beyond {reach:.4g} from the centre")
    if levels is None:
        levels = 1
        while outer / 2.0**levels >= reach:
            levels += 1
    return MeshLayout(levels=levels, points=points, outer=outer, symmetry=symmetry)


def import_grid(resu, workdir, layout=None, eos=None, **layout_options):
    """(layout, data (levels, len(bns.BNS_FIELDS), ...), LORENE's figures, our EOS of the
    solution (solution_eos)) of `resu` sampled on every level of the mesh (default_layout
    unless `layout` is given)."""
    from stages.initial_data import bns

    _, fig = evaluate(resu, np.zeros((1, 3)), workdir)
    eos = solution_eos(fig, eos)
    layout = layout or default_layout(fig, **layout_options)
    data = bns.sample_on_mesh(layout, lambda x: evaluate(resu, x, workdir)[0])
    return layout, data, fig, eos


def grid_attrs(fig, resu, eos):
    """Root attributes of a LORENE grid file: what it is, its EOS (eos_kind, eos_name,
    eos_parameters as EOS.to_attrs writes them), LORENE's figures."""
    code = figures_in_code_units(fig)
    e = eos.to_attrs()
    attrs = {"initial_data": "lorene_bin_ns", "lorene_resu": str(resu),
             "eos_kind": e["kind"], "eos_name": e["name"], "eos_parameters": e["parameters"],
             "lorene_omega_code": code["omega"], "lorene_separation_code": code["separation"]}
    for key, value in fig.items():
        if key != "npoints":
            attrs[f"lorene_{key}"] = value
    return attrs


def attrs_eos(attrs):
    """The EOS of a grid file's attributes (grid_attrs; files before the piecewise binaries
    hold eos_K and eos_gamma of their polytrope)."""
    from stages.physics.eos import eos_from_attrs, make_eos

    if "eos_parameters" in attrs:
        return eos_from_attrs({"kind": attrs["eos_kind"], "name": attrs["eos_name"],
                               "parameters": attrs["eos_parameters"]})
    return make_eos("polytrope", K=float(attrs["eos_K"]), gamma=float(attrs["eos_gamma"]))


def check_report(layout, data, attrs, fd_order=4, particles=None, kernel="wendland_c6"):
    """The checks of a LORENE grid (bns.constraint_check, bns.integrals) against LORENE's own
    figures: constraint norms with and without the matter, baryon mass per star, ADM mass
    (surface and volume), J_z; relative differences where LORENE gives a value. With
    `particles` (a binary's particle datasets) also the constraint norms with the particles'
    T_munu mapped to the mesh (bns.particle_sources), and the MOOD counters of that mapping."""
    from stages.initial_data import bns

    eos = attrs_eos(attrs)
    sources = counters = None
    if particles is not None:
        sources, counters = bns.particle_sources(layout, data, particles, kernel)
    norms, u = bns.constraint_check(layout, data, eos, fd_order, sources)
    ints = bns.integrals(layout, data, eos)
    m_surf = bns.adm_mass_surface(u, layout)
    lor = {"baryon_mass": [float(attrs["lorene_mass1_b"]), float(attrs["lorene_mass2_b"])],
           "adm_mass": float(attrs["lorene_mass_adm"]), "J": float(attrs["lorene_angu_mom"]),
           "omega_rad_s": float(attrs["lorene_omega"])}

    def rel(a, b):
        return (a - b) / b

    report = {"constraints": norms,
              "baryon_mass": ints["baryon_mass"],
              "baryon_mass_rel_error": [rel(a, b) for a, b in zip(ints["baryon_mass"],
                                                                   lor["baryon_mass"], strict=True)],
              "adm_mass_volume": ints["adm_mass_volume"], "adm_mass_surface": m_surf,
              "adm_mass_rel_error": rel(ints["adm_mass_volume"], lor["adm_mass"]),
              "J": ints["J_z"], "J_rel_error": rel(ints["J_z"], lor["J"]),
              "lorene": lor, "finest_dx": layout.dx(layout.levels - 1), "levels": layout.levels}
    if counters is not None:
        report["particle_mapping"] = counters
        report["particle_sources"] = _source_consistency(ints, bns.particle_integrals(particles),
                                                         bns.source_integrals(layout, data, sources))
    return report


def _source_consistency(lorene_fluid, particles, mapped):
    """E and J_z of LORENE's fluid on the mesh, of the particles (their own quadrature) and of
    their map: the evolving metric starts from LORENE's, so the last two's departures from the
    first are the matter it does not hold (measured on the 42 km binary: 1 % more mapped S_i
    widens the orbit by 0.5 M within 1 ms, README "Binary neutron-star merger")."""
    out = {}
    for key in ("E", "J_z"):
        ref = lorene_fluid[key]
        out[key] = {"lorene": ref, "particles": particles[key], "mapped": mapped[key],
                    "particles_rel_error": (particles[key] - ref) / ref,
                    "mapped_rel_error": (mapped[key] - ref) / ref}
    return out
