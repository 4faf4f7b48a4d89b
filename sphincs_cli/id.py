"""sphincs-id: initial data (TOV stars, mass-radius sequences, EOS summaries)."""

import click
import numpy as np

from sphincs_cli.common import Progress, guarded, print_json, version_option
from sphincs_cli.eos_options import eos_from_options, eos_options, parse_number
from stages.errors import UserInputError
from stages.initial_data import apm, tov
from stages.io.star_file import read_star, write_star
from stages.physics import units
from stages.physics.eos import PRESETS, make_eos
from stages.physics.kernels import KERNEL_IDS


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@version_option()
def main():
    """Build initial data for sphincs-evolve. Code units: G = c = Msun = 1."""


def particle_options(fn):
    opts = [
        click.option("--kernel", type=click.Choice(list(KERNEL_IDS)), default="wendland_c6",
                     show_default=True, help="SPH kernel."),
        click.option("--neighbours", type=int, default=None,
                     help="neighbours inside each particle's support 2h (default: 300 for C6)."),
        click.option("--apm-iterations", type=int, default=apm.APMSettings.max_iterations,
                     show_default=True, help="largest number of APM iterations."),
        click.option("--apm-start", type=click.Choice(apm.STARTS), default="stretched",
                     show_default=True,
                     help="where the APM starts: the FCC lattice stretched to the star's "
                          "enclosed baryon number, the uniform lattice cut to the star, or that "
                          "lattice jittered by 0.3 of its spacing."),
        click.option("--equatorial-symmetry", is_flag=True,
                     help="mirror the z > 0 particles to z < 0, as SPHINCS_ID does."),
        click.option("--seed", type=int, default=0, show_default=True,
                     help="seed of the lattice orientation."),
    ]
    for opt in reversed(opts):
        fn = opt(fn)
    return fn


def _settings(kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry, seed):
    return apm.APMSettings(kernel=kernel, neighbours=neighbours, max_iterations=apm_iterations,
                           start=apm_start, equatorial=equatorial_symmetry, seed=seed)


def _particle_record(star, n, settings):
    """Star record with APM particles; the progress line goes to stderr."""
    progress = Progress("APM iteration")
    particles, history, attrs = apm.build_particles(
        star, n, settings, lambda i, tot, med, p90: progress(
            i, tot, f"interior error against the smoothed target (equal nu): median {med:.2e}, p90 {p90:.2e}"))
    progress.done()
    record = star.record()
    record["particles"] = particles
    record["groups"] = {"apm": {"datasets": history, "attrs": attrs}}
    return record, attrs


@main.command("tov")
@eos_options
@click.option("--rho-c", default=None,
              help="central rest-mass density: code units, or with a unit, e.g. '7.9e14g/cm3'.")
@click.option("--mass", type=float, default=None,
              help="gravitational mass [Msun]: build the stable star of this mass instead.")
@click.option("--steps", type=click.IntRange(16, 10**6), default=tov.DEFAULT_STEPS, show_default=True,
              help="RK4 steps in log-enthalpy, centre to surface.")
@click.option("--particles", "n_particles", type=int, default=None,
              help="also place this many SPH particles of equal baryon number by the APM.")
@particle_options
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="write the star file (HDF5) here.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def tov_cmd(eos_name, K, gamma, gamma_th, log10_p1, gammas, rho_c, mass, steps, n_particles,
            kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry, seed, output, as_json):
    """Solve the TOV equations for one star and (with -o) write its star file.

    Prints M, M_b (baryon rest mass), areal radius R, isotropic radius R_iso and compactness;
    masses in Msun, lengths in code units (1.476625 km) unless the key says _km. With
    --particles, the star file also holds SPH particles placed by the Artificial Pressure
    Method (see `sphincs-analyze id` for their quality).
    """
    eos = eos_from_options(eos_name, K, gamma, gamma_th, log10_p1, gammas)
    if (rho_c is None) == (mass is None):
        raise UserInputError("give exactly one of --rho-c and --mass")
    settings = _settings(kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry, seed)
    if n_particles is not None:
        apm.check_request(n_particles, settings)
        if not output:
            raise UserInputError("--particles needs -o/--output to write the particles to")
    rc = tov.rho_c_for_mass(eos, mass, steps) if mass is not None else units.parse_density(rho_c)
    star = tov.solve_tov(eos, rc, steps)
    record, attrs = star.record(), {}
    if n_particles is not None:
        record, attrs = _particle_record(star, n_particles, settings)
    if output:
        write_star(output, record)
    fig = star.figures()
    if n_particles is not None:
        fig |= {"n_particles": n_particles, "apm_iterations": attrs["iterations"],
                "apm_wall_seconds": attrs["wall_seconds"]}
    if as_json:
        print_json(fig | ({"output": output} if output else {}))
        return
    click.echo(f"TOV star, EOS {eos.name}")
    click.echo(f"  rho_c        {fig['rho_c']:.6e}   ({fig['rho_c_cgs']:.4e} g/cm^3)")
    click.echo(f"  M            {fig['M']:.6f} Msun")
    click.echo(f"  M_b          {fig['M_b']:.6f} Msun")
    click.echo(f"  R            {fig['R']:.6f}   ({fig['R_km']:.4f} km, areal)")
    click.echo(f"  R_iso        {fig['R_iso']:.6f}   ({fig['R_iso_km']:.4f} km, isotropic)")
    click.echo(f"  compactness  {fig['compactness']:.6f}")
    if output:
        click.echo(f"  wrote {output}")


@main.command("particles")
@click.argument("star_file", type=click.Path(dir_okay=False))
@click.option("--particles", "n_particles", type=int, required=True,
              help="number of SPH particles of equal baryon number.")
@particle_options
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="write the star file with particles (HDF5) here.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object.")
@guarded
def particles_cmd(star_file, n_particles, kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry,
                  seed, output, as_json):
    """Place APM particles on the TOV star of an existing star file."""
    settings = _settings(kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry, seed)
    apm.check_request(n_particles, settings)
    star = tov.TOVStar.from_record(read_star(star_file))
    record, attrs = _particle_record(star, n_particles, settings)
    write_star(output, record)
    summary = {"output": output, "n_particles": n_particles, "apm_iterations": attrs["iterations"],
               "apm_wall_seconds": attrs["wall_seconds"]}
    if as_json:
        print_json(summary)
    else:
        click.echo(f"wrote {n_particles} particles to {output} after {attrs['iterations']} APM "
                   f"iterations ({attrs['wall_seconds']:.1f} s)")


@main.command("grid")
@click.argument("scene_file", type=click.Path(dir_okay=False))
@click.argument("overrides", nargs=-1)
@click.option("--star", "star_file", type=click.Path(dir_okay=False), required=True,
              help="star file whose TOV metric is put on the mesh.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="write the grid file (NetCDF, one group per level) here.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object.")
@guarded
def grid_cmd(scene_file, overrides, star_file, output, as_json):
    """The static TOV metric (lapse, shift, spatial metric in isotropic coordinates) on every
    level of the mesh in the scene's [grid] table, ghosts included; sphincs-evolve --grid
    reads it back. OVERRIDES ('table.key=value') change the scene as in sphincs-evolve."""
    from stages.io.grid_file import write_grid
    from stages.io.scene import load_scene
    from stages.spacetime.mesh import ADM_FIELDS, MeshLayout
    from stages.spacetime.tov_metric import star_identity, tov_adm_fields

    scene = load_scene(scene_file, overrides)
    if "grid" not in scene:
        raise UserInputError(f"{scene_file} has no [grid] table (spacetime = "
                             f"'{scene['scene']['spacetime']}' builds no mesh)")
    layout = MeshLayout.from_scene(scene["grid"])
    record = read_star(star_file)
    data = tov_adm_fields(tov.TOVStar.from_record(record), layout)
    write_grid(output, layout, ADM_FIELDS, data, star_identity(record))
    summary = {"output": output, "levels": layout.levels, "shape": list(layout.shape),
               "finest_dx": layout.dx(layout.levels - 1),
               "central_lapse": float(data[-1, 0].min())}
    if as_json:
        print_json(summary)
    else:
        click.echo(f"wrote {layout.levels} levels of {layout.shape} points (finest dx "
                   f"{summary['finest_dx']:.4g}) to {output}")


@main.command("shocktube")
@click.option("--left", required=True,
              help="left state (x < 0), e.g. 'rho=10,p=13.33,v=0', or 'vacuum'.")
@click.option("--right", required=True,
              help="right state (x > 0), e.g. 'rho=1,p=1e-6,v=0', or 'vacuum'.")
@click.option("--gamma", default="5/3", show_default=True, help="ideal-gas index (e.g. 5/3 or 1.4).")
@click.option("--nx", type=int, default=200, show_default=True,
              help="lattice planes per unit length along x in the denser state.")
@click.option("--cells-yz", type=click.IntRange(2, 64), default=4, show_default=True,
              help="periodic cross-section in lattice cells of the thinner state.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="write the initial particle file (HDF5) here.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object.")
@guarded
def shocktube_cmd(left, right, gamma, nx, cells_yz, output, as_json):
    """A 3D special-relativistic shock tube of equal-baryon-number particles.

    Densities are rest-frame densities, pressures in the same units (c = 1), velocities along
    x in units of c. The box is periodic in x, y and z, with x in [-1, 1): a mirrored second
    interface at x = +-1 keeps energy and momentum exactly conserved; analyse |x| < 0.5.
    """
    from sphincs_cli.eos_options import parse_number
    from stages.initial_data.shocktube import build_tube, parse_state
    from stages.io.particle_file import write_particles

    lstate, rstate = parse_state(left, "left"), parse_state(right, "right")
    g = parse_number(gamma, "--gamma")
    eos = make_eos("ideal_gas", gamma=g, K=0.0)
    arrays, lo, hi = build_tube(lstate, rstate, g, nx, cells_yz)
    problem = {"problem_gamma": g, "problem_interface": 0.0}
    if lstate is not None and rstate is not None:  # a Riemann problem the analysis can solve
        problem |= {"problem_left": np.array(lstate), "problem_right": np.array(rstate)}
    write_particles(output, "initial", arrays, eos.to_attrs(), (lo, hi, (0, 1, 2)), attrs=problem)
    summary = {"output": output, "n_particles": len(arrays["id"]), "box_lo": lo, "box_hi": hi,
               "baryon_number_per_particle": float(arrays["baryon_number"][0])}
    if as_json:
        print_json(summary)
    else:
        click.echo(f"wrote {summary['n_particles']} particles to {output} (box {lo} .. {hi})")


@main.command("sequence")
@eos_options
@click.option("--n", "n_stars", type=click.IntRange(3, 100000), default=200, show_default=True,
              help="number of stars, log-spaced in central density.")
@click.option("--rho-min", default=str(tov.SCAN_RHO_MIN), show_default=True,
              help="lowest central density (code units or with a unit).")
@click.option("--rho-max", default=str(tov.SCAN_RHO_MAX), show_default=True,
              help="highest central density (code units or with a unit).")
@click.option("--steps", type=click.IntRange(16, 10**6), default=tov.DEFAULT_STEPS, show_default=True)
@click.option("--plot", type=click.Path(dir_okay=False), default=None, help="write an M-R plot (PNG).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def sequence_cmd(eos_name, K, gamma, gamma_th, log10_p1, gammas, n_stars, rho_min, rho_max, steps,
                 plot, as_json):
    """Mass-radius sequence and maximum mass (M_max, rho_c_max, R_at_M_max)."""
    eos = eos_from_options(eos_name, K, gamma, gamma_th, log10_p1, gammas)
    lo, hi = units.parse_density(rho_min), units.parse_density(rho_max)
    if not (0.0 < lo < hi):
        raise UserInputError(f"need 0 < --rho-min < --rho-max (got {lo:g}, {hi:g})")
    rc, M, Mb, R, _ = tov.mass_radius_sequence(eos, np.geomspace(lo, hi, n_stars), steps)
    m_max, rc_max, r_max = tov.maximum_mass(eos, lo, hi, steps)
    summary = {"eos": eos.name, "M_max": m_max, "rho_c_max": rc_max,
               "rho_c_max_cgs": units.density_code_to_cgs(rc_max), "R_at_M_max": r_max,
               "R_at_M_max_km": units.code_to_km(r_max)}
    if plot:
        from stages.analyze.plots import mass_radius_figure
        from stages.io.figures import save_figure

        save_figure(mass_radius_figure(eos.name, R, M, int(np.argmax(M))), plot)
    if as_json:
        print_json(summary | {"sequence": {"rho_c": rc, "M": M, "M_b": Mb, "R": R,
                                           "R_km": units.code_to_km(R)}})
        return
    click.echo(f"{'rho_c':>12} {'rho_c[g/cm3]':>13} {'M':>9} {'M_b':>9} {'R':>9} {'R[km]':>8}")
    for row in zip(rc, units.density_code_to_cgs(rc), M, Mb, R, units.code_to_km(R), strict=True):
        click.echo("{:12.5e} {:13.5e} {:9.5f} {:9.5f} {:9.5f} {:8.4f}".format(*row))
    click.echo(f"M_max = {m_max:.6f} Msun at rho_c = {rc_max:.6e} ({summary['rho_c_max_cgs']:.4e} "
               f"g/cm^3), R = {r_max:.5f} ({summary['R_at_M_max_km']:.4f} km)")


@main.command("eos")
@click.argument("names", nargs=-1)
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def eos_cmd(names, as_json):
    """Summarise EOS presets: dividing densities, where c_s reaches 1, maximum mass.

    NAMES defaults to every piecewise-polytrope preset (Read et al. 2009 with the SLy crust).
    """
    rows = {}
    for name in names or PRESETS:
        eos = make_eos(name)
        causal = eos.causal_limit_density()
        m_max, rc_max, _ = tov.maximum_mass(eos)
        rows[eos.name] = {
            "kind": eos.kind, "parameters": eos.params,
            "dividing_densities_cgs": units.density_code_to_cgs(eos.dividing_densities),
            "rho_causal": causal,
            "rho_causal_cgs": None if causal is None else units.density_code_to_cgs(causal),
            "M_max": m_max, "rho_c_max": rc_max,
            "causal_at_M_max": causal is None or causal > rc_max,
        }
    if as_json:
        print_json(rows)
        return
    click.echo(f"{'EOS':8} {'rho(c_s=1)[g/cm3]':>18} {'M_max':>8} {'rho_c_max[g/cm3]':>17}  causal at M_max")
    for name, r in rows.items():
        c = "-" if r["rho_causal_cgs"] is None else f"{r['rho_causal_cgs']:.4e}"
        click.echo(f"{name:8} {c:>18} {r['M_max']:8.4f} "
                   f"{units.density_code_to_cgs(r['rho_c_max']):17.4e}  {r['causal_at_M_max']}")


def _bns_particles(resu, workdir, fig, eos, n, settings, path, grid_path):
    """APM particles of both stars (stages.initial_data.bns_particles) with the solution's
    cold EOS, written atomically to `path`; returns their datasets. The progress line goes to
    stderr."""
    from pathlib import Path

    from stages.initial_data import bns_particles, lorene
    from stages.io.particle_file import write_particles

    progress = Progress("APM iteration")
    arrays, attrs = bns_particles.binary_particles(
        lambda x: lorene.evaluate(resu, x, workdir)[0], fig, eos, n, settings,
        lambda k, i, tot, med, p90: progress(i, tot, f"star {k}: interior density error "
                                                     f"(equal nu) median {med:.2e}, p90 {p90:.2e}"))
    progress.done()
    attrs |= {"grid_file": Path(grid_path).name, "lorene_resu": str(resu)}
    pos = arrays["position"]
    write_particles(path, "initial", arrays, eos.to_attrs(), (pos.min(axis=0), pos.max(axis=0), ()),
                    attrs=attrs)
    return arrays


@main.command("bns")
@click.option("--lorene", "resu", type=click.Path(dir_okay=False), default=None,
              help="import this LORENE Bin_star solution (resu.d) instead of computing one.")
@eos_options
@click.option("--baryon-mass", default="1.625", show_default=True,
              help="baryon mass of each star [Msun], or 'M1,M2'.")
@click.option("--separation", default="45km", show_default=True,
              help="coordinate distance between the density maxima, e.g. '45km' (code units "
                   "without a unit).")
@click.option("--irrotational/--corotating", default=True, show_default=True,
              help="the stars' rotational state (LORENE's Bin_star).")
@click.option("--resolution", type=int, default=17, show_default=True,
              help="LORENE's radial collocation points per domain: 9 (smoke test), 17, 25 or 33.")
@click.option("--workdir", type=click.Path(file_okay=False), default=None,
              help="where LORENE runs and keeps its files (default: OUTPUT with .lorene).")
@click.option("--levels", type=int, default=None,
              help="mesh levels (default: as many as keep the finest around both stars).")
@click.option("--points", type=int, default=64, show_default=True,
              help="interior points per direction on each level (a multiple of 4).")
@click.option("--outer", default=None,
              help="half-width of the coarsest level, e.g. '180km' (default 4 separations).")
@click.option("--symmetry", type=click.Choice(["none", "bitant"]), default="bitant",
              show_default=True, help="mesh symmetry; LORENE's binaries are symmetric in z.")
@click.option("--check/--no-check", default=True, show_default=True,
              help="compute the constraints, masses and J of the imported data.")
@click.option("--particles", "n_particles", type=int, default=None,
              help="also place this many SPH particles (both stars) by the APM and write them "
                   "beside the grid file with the suffix .h5.")
@particle_options
@click.option("-o", "--output", type=click.Path(dir_okay=False), required=True,
              help="the grid file (NetCDF, one group per level), e.g. bns.nc; or, with "
                   "--particles, the particle file bns.h5 (the grid file is then bns.nc).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object.")
@guarded
def bns_cmd(resu, eos_name, K, gamma, gamma_th, log10_p1, gammas, baryon_mass, separation,
            irrotational, resolution, workdir, levels, points, outer, symmetry, check, n_particles,
            kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry, seed, output, as_json):
    """Binary neutron stars from LORENE (Gourgoulhon et al. 2001, PRD 63, 064029) on the mesh.

    Either imports --lorene resu.d, or writes LORENE's Bin_star parameter files for a
    polytrope (--K, --gamma in code units, G = c = Msun = 1), runs init_bin and coal in the
    work directory and imports their result. The grid file holds, on every level (ghosts
    included), the lapse, the shift (beta^i = -N^i of LORENE), gamma_ij, K_ij and the fluid
    (rho, eps, Eulerian U^i); its attributes hold LORENE's Omega, M_ADM, J and baryon masses.
    With --check (default), reports the Hamiltonian and momentum constraints with the LORENE
    matter, the baryon mass per star, the ADM mass and J against LORENE's (as in
    `sphincs-analyze id`). LORENE (GPL-2) runs as separate programs built in lorene/.

    With --particles N, a particle file (format sphincs-particles, kind initial) is written beside
    the grid file: -o bns.nc or -o bns.h5 gives both bns.nc and bns.h5. Each star gets particles of equal baryon number by
    the APM against LORENE's N* = sqrt(gamma) W rho (N split in proportion to the baryon
    masses; for stars within 0.5 % of each other star 2 is star 1 mirrored, x -> -x); the
    final correction makes each star's baryon number its LORENE M_b. Velocities are the
    coordinate velocities v^i = alpha U^i - beta^i of the LORENE fluid. `sphincs-analyze id
    bns.h5` reports their quality per star and the constraints with their mapped T_munu.
    """
    import tempfile
    from pathlib import Path

    from stages.initial_data import lorene
    from stages.io.grid_file import write_grid

    summary = {}
    settings = particle_path = None
    grid_path = Path(output)
    if grid_path.suffix == ".h5":  # -o bns.h5: the particle file, with the grid file bns.nc
        if n_particles is None:
            raise UserInputError(f"-o {output} names a particle file: add --particles N, or name "
                                 f"the grid file (NetCDF, e.g. bns.nc)")
        grid_path = grid_path.with_suffix(".nc")
    output = str(grid_path)
    if n_particles is not None:
        settings = _settings(kernel, neighbours, apm_iterations, apm_start, equatorial_symmetry, seed)
        particle_path = grid_path.with_suffix(".h5")
    eos = eos_from_options(eos_name, K, gamma, gamma_th, log10_p1, gammas)
    if eos.kind not in ("polytrope", "piecewise"):
        raise UserInputError(f"LORENE's Bin_star driver takes a polytrope or a piecewise "
                             f"polytrope (--eos SLy, APR3, ...; the cold EOS: the thermal part "
                             f"is the evolution's), not '{eos_name}'")
    if resu is None:
        masses = [parse_number(m, "--baryon-mass") for m in baryon_mass.split(",")] if baryon_mass else []
        if len(masses) == 1:
            masses *= 2
        if len(masses) != 2:
            raise UserInputError(f"--baryon-mass takes one or two masses, not '{baryon_mass}'")
        poly = eos.kind == "polytrope"
        req = lorene.BinaryRequest(K=eos.params["K"] if poly else None,
                                   gamma=eos.params["gamma"] if poly else None,
                                   pieces=None if poly else (eos.params["log10_p1"],
                                                             *eos.params["gammas"]),
                                   baryon_mass=tuple(masses),
                                   separation_km=units.code_to_km(units.parse_length(separation)),
                                   irrotational=irrotational, resolution=resolution)
        wd = Path(workdir or str(Path(output).with_suffix("")) + ".lorene")
        progress = Progress("LORENE coal step")
        resu, figs = lorene.run_bin_star(
            req, wd, lambda i, n, d: progress(min(i, n), n, f"relative enthalpy change {d:.2e}"))
        progress.done()
        summary["lorene_run"] = figs
    outer_code = None if outer is None else units.parse_length(outer)
    with tempfile.TemporaryDirectory() as tmp:
        layout, data, fig, eos = lorene.import_grid(resu, tmp, eos=eos if eos_name.lower() !=
                                                    "polytrope" else None,
                                                    levels=levels, points=points,
                                               outer=outer_code, symmetry=symmetry)
        particles = None
        if n_particles is not None:
            particles = _bns_particles(resu, tmp, fig, eos, n_particles, settings, particle_path,
                                       output)
            summary["particles"] = {"output": str(particle_path), "n_particles": len(particles["id"])}
    from stages.initial_data.bns import BNS_FIELDS

    attrs = lorene.grid_attrs(fig, resu, eos)
    write_grid(output, layout, BNS_FIELDS, data, attrs)
    summary |= {"output": output, "levels": layout.levels, "shape": list(layout.shape),
                "outer": layout.outer, "finest_dx": layout.dx(layout.levels - 1),
                "lorene": {k: fig[k] for k in ("omega", "mass_adm", "angu_mom", "mass1_b",
                                               "mass2_b", "dist")}}
    if check:
        summary["checks"] = lorene.check_report(layout, data, attrs, particles=particles,
                                                kernel=settings.kernel if settings else "wendland_c6")
    if as_json:
        print_json(summary)
        return
    lo = summary["lorene"]
    click.echo(f"LORENE binary: Omega {lo['omega']:.6g} rad/s, M_ADM {lo['mass_adm']:.6f} Msun, "
               f"J {lo['angu_mom']:.6f} G Msun^2/c, separation {lo['dist']:.4g} km")
    click.echo(f"wrote {layout.levels} levels of {layout.shape} points (finest dx "
               f"{summary['finest_dx']:.4g}) to {output}")
    if check:
        c = summary["checks"]
        n = c["constraints"]
        click.echo(f"  H_L2 {n['lorene_matter']['H_L2']:.3e} (vacuum {n['vacuum']['H_L2']:.3e}), "
                   f"M_L2 {n['lorene_matter']['M_L2']:.3e} (vacuum {n['vacuum']['M_L2']:.3e})")
        if "particle_matter" in n:
            click.echo(f"  with the particles' T_munu: H_L2 {n['particle_matter']['H_L2']:.3e}, "
                       f"M_L2 {n['particle_matter']['M_L2']:.3e}")
        click.echo(f"  baryon masses {c['baryon_mass'][0]:.6f}, {c['baryon_mass'][1]:.6f} Msun; "
                   f"M_ADM {c['adm_mass_volume']:.6f} (surface {c['adm_mass_surface']:.6f}); "
                   f"J {c['J']:.6f}")
    if particle_path is not None:
        click.echo(f"wrote {summary['particles']['n_particles']} particles to {particle_path}")
