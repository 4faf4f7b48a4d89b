"""sphincs-analyze: results and figures from the files the other stages write."""

import click

from sphincs_cli.common import guarded, print_json, version_option
from stages.analyze.waveform import DEFAULT_F_CUT
from stages.initial_data.tov import StarTarget, TOVStar
from stages.io.star_file import read_star


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@version_option()
def main():
    """Analyse star files and runs. Code units: G = c = Msun = 1."""


@main.command("id")
@click.argument("star_file", type=click.Path(dir_okay=False))
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write a plot (PNG): particle densities against the TOV profile when the file "
                   "has particles, else the TOV profile (density, pressure, masses, lapse, psi).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def id_cmd(star_file, plot, as_json):
    """Report the figures of an initial-data (star) file and, when it has particles, how well
    they reproduce the star (errors as fractions, not percent). A binary's grid file from
    `sphincs-id bns` gets the checks of the imported data: Hamiltonian and momentum constraints
    with the LORENE matter (and in vacuum, for scale), baryon mass per star, ADM mass and J
    against LORENE's values. A binary's particle file (`sphincs-id bns --particles`, e.g.
    bns.h5) gets, per star, the APM quality against the LORENE density (errors as fractions)
    and the baryon number against LORENE's M_b, then the checks of its grid file (bns.nc,
    beside it) with the constraints also computed with the particles' T_munu on the mesh."""
    if _file_attr(star_file, "initial_data") == "lorene_bin_ns_particles":
        report = _bns_particle_report(star_file)
        if as_json:
            print_json(report)
        else:
            _print_nested(report)
        return
    if _is_bns_grid(star_file):
        from stages.initial_data.lorene import check_report
        from stages.io.grid_file import read_grid

        layout, fields, data, attrs = read_grid(star_file)
        report = check_report(layout, data, attrs)
        if as_json:
            print_json(report)
        else:
            _print_nested(report)
        return
    record = read_star(star_file)
    star = TOVStar.from_record(record)
    particles = record["particles"]
    report = {"star": star.figures()}
    if particles:
        from stages.analyze.id_quality import particle_quality

        report |= particle_quality(StarTarget(star), particles)
        if "apm" in record["groups"]:
            report["apm"] = record["groups"]["apm"]["attrs"]
    if plot:
        from stages.analyze import plots
        from stages.io.figures import save_figure

        fig = plots.particle_star_figure(star, particles) if particles else plots.star_profile_figure(star)
        save_figure(fig, plot)
    if as_json:
        print_json(report)
        return
    _print_nested(report)


def _file_attr(path, name):
    """A root attribute of an HDF5 file, None if it is not one or lacks it, without raising."""
    import h5py

    try:
        with h5py.File(path, "r") as h5:
            v = h5.attrs.get(name)
    except (OSError, ValueError):
        return None
    return v.decode() if isinstance(v, bytes) else v


def _bns_particle_report(path):
    """A binary's particle file: per star, the APM quality against the LORENE target (stored
    at placement) and the baryon number against LORENE's M_b; then the checks of the grid file
    beside it (named by its grid_file attribute) with the constraints also computed with the
    particles' T_munu mapped to the mesh."""
    import json
    from pathlib import Path

    import numpy as np

    from stages.errors import UserInputError
    from stages.initial_data.lorene import check_report
    from stages.io.grid_file import read_grid
    from stages.io.particle_file import read_particles

    arrays, _, _, attrs = read_particles(path, kinds=("initial",))
    report = {"n_particles": len(arrays["id"])}
    for k in (1, 2):
        m = arrays["star"] == k
        mb = float(attrs["lorene_baryon_mass"][k - 1])
        err = np.abs(arrays["N_star"][m] / arrays["N_star_target"][m] - 1.0)
        report[f"star{k}"] = {"n_particles": int(m.sum()),
                              "baryon_number": float(arrays["baryon_number"][m].sum()),
                              "lorene_baryon_mass": mb,
                              "baryon_number_rel_error": float(arrays["baryon_number"][m].sum() / mb - 1),
                              "density_error_all": {"median": float(np.median(err)),
                                                    "p90": float(np.percentile(err, 90))},
                              "apm": json.loads(attrs[f"apm_star{k}"])}
    grid = Path(path).parent / attrs["grid_file"]
    if not grid.is_file():
        raise UserInputError(f"the grid file {grid} of {path} is missing: the particle-mapped "
                             f"constraints need it beside the particle file")
    layout, _, data, grid_attrs = read_grid(str(grid))
    kernel = json.loads(attrs.get("apm_settings", "{}")).get("kernel", "wendland_c6")
    report["grid"] = check_report(layout, data, grid_attrs, particles=arrays, kernel=kernel)
    return report


def _is_bns_grid(path):
    """A sphincs grid file written by `sphincs-id bns` (netCDF attributes), without raising."""
    try:
        import netCDF4

        with netCDF4.Dataset(path) as nc:
            return (getattr(nc, "format", None) == "sphincs-grid"
                    and getattr(nc, "initial_data", None) == "lorene_bin_ns")
    except (OSError, RuntimeError, ValueError):
        return False


def _print_nested(obj, indent=0):
    for k, v in obj.items():
        if isinstance(v, dict):
            click.echo(" " * indent + f"{k}:")
            _print_nested(v, indent + 2)
        else:
            click.echo(" " * indent + f"{k:32} {v}")


@main.command("shocktube")
@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write density, velocity and pressure against the exact solution (PNG).")
@click.option("--window", default="-0.5,0.5", show_default=True,
              help="x range over which the L1 errors are taken.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def shocktube_cmd(run_dir, plot, window, as_json):
    """L1 errors of the last snapshot of a shock-tube run against the exact special-relativistic
    Riemann solution, and how well the run conserved energy and momentum."""
    from stages.analyze.shocktube_report import shocktube_report

    try:
        lo, hi = (float(x) for x in window.split(","))
    except ValueError:
        from stages.errors import UserInputError

        raise UserInputError(f"--window must be two numbers 'lo,hi' (got '{window}')") from None
    report, fig = shocktube_report(run_dir, (lo, hi), want_figure=plot is not None)
    if plot:
        from stages.io.figures import save_figure

        save_figure(fig, plot)
    if as_json:
        print_json(report)
        return
    _print_nested(report)


@main.command("run")
@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def run_cmd(run_dir, as_json):
    """Conservation and bounds of any run from its diagnostics.nc: steps, energy and baryon
    drifts (max |q/q0 - 1|), con2prim counters, central-density change, surface growth,
    minimum lapse, and whether every recorded value stayed finite."""
    from pathlib import Path

    from stages.analyze.run_health import run_health
    from stages.errors import UserInputError
    from stages.io.timeseries import read_timeseries

    diag = Path(run_dir) / "diagnostics.nc"
    if not diag.exists():
        raise UserInputError(f"{run_dir} holds no diagnostics.nc; is it a sphincs-evolve run directory?")
    report = run_health(read_timeseries(diag))
    snaps = sorted(Path(run_dir).glob("snap_*.h5"))
    star = Path(run_dir) / "star.h5"
    if len(snaps) >= 2 and star.exists():
        import tomllib

        from stages.analyze.run_health import surface_health
        from stages.io.particle_file import read_particles

        first, last = (read_particles(p, kinds=("snapshot",))[0] for p in (snaps[0], snaps[-1]))
        try:
            kernel = tomllib.loads((Path(run_dir) / "scene.toml").read_text())["hydro"]["kernel"]
        except (OSError, tomllib.TOMLDecodeError, KeyError):
            raise UserInputError(f"{run_dir}/scene.toml is missing or damaged; it names the "
                                 f"kernel the surface detector needs") from None
        report |= surface_health(first, last, read_star(star)["tov"]["R_iso"], kernel)
    if as_json:
        print_json(report)
        return
    _print_nested(report)


@main.command("modes")
@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--quantity", default="central_density", show_default=True,
              help="the diagnostics.nc variable to analyse.")
@click.option("--t-min", default="0", show_default=True,
              help="skip the initial transient before this time: code units or e.g. '0.5 ms'.")
@click.option("--t-max", default=None,
              help="end the analysis at this time (default: the end of the run).")
@click.option("--detrend", type=click.Choice(["mean", "linear", "quadratic"]), default="linear",
              show_default=True, help="trend removed from the relative perturbation x/x0 - 1.")
@click.option("--threshold", type=float, default=0.1, show_default=True,
              help="a peak counts when at least this fraction of the highest one.")
@click.option("--star", type=click.Path(dir_okay=False), default=None,
              help="the background star for the reference frequencies (default: RUN/star.h5).")
@click.option("--ref", "refs", default=None,
              help="reference frequencies in kHz, 'F,H1,...' (instead of the star's).")
@click.option("--no-fit", is_flag=True, help="FFT peaks only, no damped-sinusoid fit.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write the time series and its spectrum with the reference lines (PNG).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def modes_cmd(run_dir, quantity, t_min, t_max, detrend, threshold, star, refs, no_fit, plot,
              as_json):
    """Oscillation frequencies (kHz) of a run's time series: FFT peaks refined by a Gaussian fit
    and by a damped-sinusoid fit, labelled F, H1, ... against the radial modes of the star
    (Cowling or full GR as the run's spacetime) when there is one."""
    from pathlib import Path

    from stages.analyze.modes import TimeSeries, find_modes
    from stages.errors import UserInputError
    from stages.physics.units import parse_time

    run = Path(run_dir)
    ts = TimeSeries.from_run(run, quantity)
    lo = parse_time(t_min)
    hi = None if t_max is None else parse_time(t_max)
    if hi is not None and hi <= lo:
        raise UserInputError(f"--t-max ({t_max}) must be later than --t-min ({t_min})")
    references, source = None, None
    if refs is not None:
        try:
            references = [float(x) for x in refs.split(",") if x.strip()]
        except ValueError:
            references = []
        if not references:
            raise UserInputError(f"--ref must be frequencies in kHz 'F,H1,...' (got '{refs}')")
        source = "--ref"
    else:
        references, source = _star_references(run, star)
    result = find_modes(ts, references, t_min=lo, t_max=hi, detrend=detrend, threshold=threshold,
                        fit=not no_fit)
    report = result.report()
    if source:
        report["references"] = source
    if plot:
        from stages.io.figures import save_figure

        save_figure(result.figure(), plot)
    if as_json:
        print_json(report)
        return
    _print_modes(report)


def _star_references(run, star):
    """Radial-mode frequencies of the star (RUN/star.h5 unless --star) for the run's spacetime,
    and a word on where they come from; (None, None) without a star."""
    import tomllib
    from pathlib import Path

    from stages.analyze.modes import reference_frequencies
    from stages.errors import UserInputError

    path = Path(star) if star else run / "star.h5"
    if star is None and not path.exists():
        return None, None
    scene_path = run / "scene.toml"
    try:
        scene = tomllib.loads(scene_path.read_text())
    except OSError:
        raise UserInputError(f"{scene_path} is missing: cannot tell whether the run is Cowling "
                             f"or BSSN for the star's reference frequencies") from None
    except tomllib.TOMLDecodeError as err:
        raise UserInputError(f"{scene_path} is not valid TOML ({err})") from None
    spacetime = scene.get("scene", {}).get("spacetime")
    star_obj = TOVStar.from_record(read_star(path))
    refs = reference_frequencies(star_obj, spacetime)
    if refs is None:
        if star:
            raise UserInputError(f"{scene_path} gives spacetime '{spacetime}': the star's "
                                 f"radial modes are references only for cowling or bssn runs")
        return None, None
    return refs, f"{path} ({'Cowling' if spacetime == 'cowling' else 'full GR'} radial modes)"


def _print_modes(rep):
    click.echo(f"{rep['quantity']}: {rep['duration_ms']:.4g} ms from t = {rep['t_min']:.6g} "
               f"({rep['samples']} samples), resolution {rep['bin_kHz']:.4g} kHz, "
               f"method {rep['method']}")
    if "references" in rep:
        click.echo(f"references: {rep['references']}")
    click.echo(f"{'mode':6}{'f [kHz]':>11}{'+- [kHz]':>11}{'FFT [kHz]':>11}{'fit [kHz]':>11}"
               f"{'ref [kHz]':>11}{'rel. err':>10}{'amplitude':>11}{'tau [ms]':>10}")

    def num(x, fmt):
        width = int(fmt.lstrip("+").split(".")[0])
        return f"{'-':>{width}}" if x is None else format(x, fmt)

    labelled = {p["label"]: p for p in rep["peaks"] if p["label"]}
    rows = [(lab, labelled.get(lab, {})) for lab in rep["modes"]]
    rows += [("-", p) for p in rep["peaks"] if not p["label"]]
    for lab, p in rows:
        click.echo(f"{lab:6}{num(p.get('f_kHz'), '11.4f')}{num(p.get('sigma_kHz'), '11.4f')}"
                   f"{num(p.get('f_fft_kHz'), '11.4f')}{num(p.get('f_fit_kHz'), '11.4f')}"
                   f"{num(rep.get(f'{lab}_ref_kHz'), '11.4f')}"
                   f"{num(rep.get(f'{lab}_error'), '+10.4f')}"
                   f"{num(p.get('amplitude'), '11.3g')}{num(p.get('damping_ms'), '10.3g')}")


@main.command("constraints")
@click.argument("run_dirs", nargs=-1, required=True, type=click.Path(file_okay=False))
@click.option("--quantity", default="H_L2", show_default=True,
              type=click.Choice(["H_L2", "M_L2", "G_L2", "solution_error"]),
              help="what convergence_order is measured on, given several runs.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write a plot (PNG) of the constraint norms against time.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def constraints_cmd(run_dirs, quantity, plot, as_json):
    """Constraint norms of bssn runs against time (Hamiltonian H, momentum M, Gamma G = Gt - Gd,
    L2 over the composite grid), growth and stability of each run, and, given runs of one scene
    at several resolutions, the convergence order of each norm between consecutive ones."""
    from stages.analyze.constraints import constraints_report, plot_constraints

    report, datasets = constraints_report(run_dirs, quantity)
    if plot:
        plot_constraints(report, datasets, plot)
    if as_json:
        print_json(report)
        return
    click.echo(f"{'run':28} {'dx':>9} {'t':>8} {'H_L2(0)':>10} {'H_L2(t)':>10} {'growth':>8} "
               f"{'min lapse':>9}  stable")
    for r in report["runs"]:
        click.echo(f"{r['run'][-28:]:28} {r['dx_finest']:9.4g} {r['t_final']:8.4g} "
                   f"{r['H_L2_initial']:10.3e} {r['H_L2_final']:10.3e} "
                   f"{r['hamiltonian_growth']:8.3g} {r['min_lapse_final']:9.4f}  "
                   f"{'yes' if r['stable'] else 'no'}")
    for q, c in report.get("convergence", {}).items():
        orders = ", ".join(f"{p['order']:.3f}" for p in c["pairs"])
        click.echo(f"convergence order of {q}: {orders}")


@main.command("horizons")
@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write a plot (PNG) of the masses, spins and radii against time.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def horizons_cmd(run_dir, plot, as_json):
    """Apparent horizons of a bssn run with a [horizons] table: the last find (time, area,
    irreducible mass sqrt(A/16 pi), spin from the circumference ratio and from the flat
    rotational vector, Christodoulou mass, centre, coordinate radii, residual max |Theta|)
    and, in the JSON, every find against time."""
    from stages.analyze.horizons import horizons_report, plot_horizons

    rep = horizons_report(run_dir)
    if plot:
        plot_horizons(rep, plot)
    if as_json:
        print_json(rep)
        return
    state = "found" if rep["found"] else "NOT found"
    click.echo(f"last horizon {state} at t = {rep['time']:.6g} ({rep['finds']} found, "
               f"{rep['failures']} not; first at t = {rep['first_found_time']})")
    for k in ("area", "M_irr", "M_christodoulou", "chi", "chi_flat", "J", "radius_mean",
              "radius_min", "radius_max", "residual"):
        click.echo(f"  {k:16} {rep[k]:.8g}")
    click.echo(f"  {'centre':16} {rep['centre']}")


@main.command("merger")
@click.argument("run_dir", metavar="RUN", type=click.Path(file_okay=False))
@click.option("--source", type=click.Choice(["psi4", "quadrupole"]), default="psi4",
              show_default=True, help="the strain from psi4 or from the particle quadrupole.")
@click.option("--extrapolate", type=click.Choice(["nakano", "polynomial", "none"]), default=None,
              help="psi4 to null infinity, as for sphincs-analyze gw (default nakano).")
@click.option("--radius", type=float, default=None,
              help="extraction radius for nakano/none (default: the outermost).")
@click.option("--omega0", default=None,
              help="cut-off of the fixed-frequency integration, as for sphincs-analyze gw.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write h22 and f_GW against time and the stars' tracks (PNG).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def merger_cmd(run_dir, source, extrapolate, radius, omega0, plot, as_json):
    """The products of a binary's run (sphincs-evolve SCENE --initial bns.h5): merger time (peak
    of |h22|), GW frequency early and at merger against twice LORENE's orbital frequency, the
    post-merger peak f2, radiated energy and angular momentum against LORENE's M_ADM and J, a
    black hole's time, mass and spin with the bound mass outside it, ejecta mass and mean speed,
    and the baryon number's drift. Frequencies in Hz, masses in Msun, times in ms."""
    from stages.analyze.merger import merger_figure, merger_report
    from stages.physics.units import parse_angular_frequency

    rep, gw = merger_report(run_dir, source=source, extrapolate=extrapolate, radius=radius,
                            omega0=None if omega0 is None else parse_angular_frequency(omega0))
    if plot and gw is not None:
        from pathlib import Path

        from stages.io.figures import save_figure
        from stages.io.timeseries import read_timeseries

        ds = read_timeseries(Path(run_dir) / "diagnostics.nc")
        save_figure(merger_figure(rep, gw, ds), plot)
    elif plot:
        click.echo(f"no plot: {rep['gw_note']}", err=True)
    if as_json:
        print_json(rep)
        return
    if rep["gw_note"]:
        click.echo(f"  {rep['gw_note']}")
    for k in ("t_merger_ms", "f_gw_initial_Hz", "f_gw_lorene_Hz", "f_gw_merger_Hz", "f2_Hz",
              "E_gw", "J_gw", "M_adm_initial", "J_adm_initial", "M_adm_change", "J_adm_change",
              "M_ej", "v_ej_mean", "M_disk", "baryon_drift"):
        v = rep.get(k)
        click.echo(f"  {k:16} {'-' if v is None else f'{v:.6g}'}")
    if rep["bh"] is not None:
        b = rep["bh"]
        click.echo(f"  black hole at {b['t_ms']:.4g} ms: M {b['M']:.5g}, chi {b['chi']:.3g}")
    for name, c in rep["checks"].items():
        click.echo(f"  check {name}: {'pass' if c['pass'] else 'FAIL'} "
                   f"({', '.join(f'{k} {v}' for k, v in c.items() if k != 'pass')})")


@main.command("collapse")
@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write a figure (PNG): the particles in |z| < 0.1 R_iso at four snapshot "
                   "times, coloured by density, with the horizon where found.")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def collapse_cmd(run_dir, plot, as_json):
    """The end of a collapse run against the star it came from: the first horizon's time, the
    last horizon's irreducible mass M_AH and spin against the star's ADM mass (spherical
    collapse: M_AH -> M_ADM, chi -> 0), the baryon number swallowed and still outside the
    horizon (account error: live + swallowed against the initial sum), the mesh's minimum
    lapse, the l = 2 psi4 peak (r |psi4|) and the Hamiltonian constraint."""
    from stages.analyze.collapse import collapse_report, plot_collapse

    rep = collapse_report(run_dir)
    if plot:
        plot_collapse(run_dir, plot)
    if as_json:
        print_json(rep)
        return
    click.echo(f"{run_dir}: t = {rep['t_end']:.6g} ({rep['t_end_ms']:.4g} ms), min lapse "
               f"{rep['min_lapse_final']:.4g}")
    if rep["M_AH"] is None:
        click.echo("  no apparent horizon found")
    else:
        click.echo(f"  first horizon at t = {rep['t_horizon']:.6g} ({rep['t_horizon_ms']:.4g} ms)"
                   f"; M_AH = {rep['M_AH']:.6g} against M_ADM = {rep['M_ADM']:.6g} "
                   f"({100 * rep['M_AH_error']:+.2f} %), chi = {rep['chi_AH']:.3g}")
    click.echo(f"  baryons: swallowed {rep['swallowed']:.6g} ({rep['swallowed_particles']} "
               f"particles), outside the horizon {rep['baryon_outside']:.4g} "
               f"({100 * rep['baryon_outside_fraction']:.3g} %), account error "
               f"{rep['baryon_account_error']:.1e}")


@main.command("gw")
@click.argument("run_dir", metavar="RUN", type=click.Path())
@click.option("--source", type=click.Choice(["psi4", "quadrupole", "lvk"]), default=None,
              help="psi4 modes of a bssn run's [gw] extraction (the default for a run "
                   "directory), the particle quadrupole formula (\"quadrupole\" in "
                   "output.diagnostics), or the modes of an LVK NR-injection file (the default "
                   "when RUN is a file).")
@click.option("--extrapolate", type=click.Choice(["nakano", "polynomial", "none"]), default=None,
              help="to null infinity: Nakano et al. 2015 at one radius (default), a polynomial "
                   "in 1/R over all radii (>= 3 spanning 2x), or none (r h at one radius).")
@click.option("--radius", type=float, default=None,
              help="coordinate extraction radius for nakano/none (default: the outermost).")
@click.option("--omega0", default=None,
              help="cut-off of the fixed-frequency integration: rad/Msun, or e.g. '0.4 kHz' "
                   "(cyclic); default f_cut x the spectral peak of each mode's r psi4.")
@click.option("--f-cut", type=float, default=None,
              help=f"the fraction of the spectral peak for the default omega0 ({DEFAULT_F_CUT}).")
@click.option("--theta", type=float, default=0.0, show_default=True,
              help="observer's polar angle (radians) for h+ and hx.")
@click.option("--phi", type=float, default=0.0, show_default=True,
              help="observer's azimuth (radians).")
@click.option("--modes", "modes_text", default=None,
              help="modes to use, 'l,m;l,m' (e.g. '2,2;2,-2'; default: all recorded).")
@click.option("--mass", type=float, default=None,
              help="ADM mass (Msun) for the areal radius, tortoise coordinate and M omega "
                   "(default: the psi4 data's adm_mass, else 0).")
@click.option("--distance", default=None,
              help="source distance for the dimensionless strain h = (r h)/D, e.g. '40 Mpc'.")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="write the strain modes and h+, hx (NetCDF).")
@click.option("--lvk", type=click.Path(dir_okay=False), default=None,
              help="write the strain modes as an LVK NR-injection file (HDF5, format 2) for "
                   "lalsimulation, in units of the run's mass (--mass; 1 Msun without one).")
@click.option("--mass-ratio", type=float, default=1.0, show_default=True,
              help="m1/m2 >= 1 of the --lvk file's two objects (lalsimulation requires the "
                   "requested masses to match it).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write r h+ and r hx, the mode amplitudes and frequencies (PNG).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def gw_cmd(run_dir, source, extrapolate, radius, omega0, f_cut, theta, phi, modes_text, mass,
           distance, out, lvk, mass_ratio, plot, as_json):
    """Gravitational waves of a run: the strain modes r h^{lm} at null infinity (from psi4 by
    fixed-frequency integration and extrapolation, or from the quadrupole formula), h+ and hx
    for an observer, peak amplitude, frequencies (1/Msun and kHz), radiated energy, and the
    error estimates of the cut-off and the extrapolation. Conventions: psi4 = d2/dt2 (h+ - i hx),
    h+ - i hx = sum h^{lm} -2Y_lm (LAL), omega = -d phase/dt (2 Omega for the (2,2) mode of a
    binary rotating about +z). RUN is a run directory or an LVK NR-injection file."""
    from pathlib import Path

    from stages.analyze.gw_report import gw_analysis
    from stages.errors import UserInputError
    from stages.physics.units import parse_angular_frequency, parse_length

    if f_cut is not None and omega0 is not None:
        raise UserInputError("give --omega0 or --f-cut, not both")
    if f_cut is not None and not 0.0 < f_cut < 1.0:
        raise UserInputError(f"--f-cut must lie between 0 and 1 (got {f_cut:g})")
    if source is None:
        source = "lvk" if Path(run_dir).is_file() else "psi4"
    result = gw_analysis(
        run_dir, source=source, extrapolate=extrapolate, radius=radius,
        omega0=None if omega0 is None else parse_angular_frequency(omega0),
        f_cut=DEFAULT_F_CUT if f_cut is None else f_cut, theta=theta, phi=phi,
        modes=_parse_modes(modes_text), mass=mass,
        distance=None if distance is None else _positive_distance(parse_length(distance)))
    record = None
    if lvk:  # before any file is written: a bad --mass-ratio writes nothing
        from stages.analyze.lvk import lvk_record

        objects = ("NS", "NS") if (Path(run_dir) / "star.h5").is_file() else ("none", "none")
        record = lvk_record(result, mass_ratio, Path(run_dir).name, objects)
    if out:
        import numpy as np

        from stages.io.gw_file import write_strain

        write_strain(out, result.t, [(h.l, h.m) for h in result.strain],
                     np.stack([h.values for h in result.strain], axis=-1),
                     (result.h_plus, result.h_cross), result.attrs, result.at_distance)
    if record is not None:
        from stages.io.lvk_file import write_lvk

        write_lvk(lvk, record)
    if plot:
        from stages.analyze.plots import gw_figure
        from stages.io.figures import save_figure

        save_figure(gw_figure(result), plot)
    if as_json:
        print_json(result.report)
        return
    _print_gw(result.report)


def _parse_modes(text):
    """'2,2;2,-2' -> [(2, 2), (2, -2)]; None -> None."""
    if text is None:
        return None
    from stages.errors import UserInputError

    try:
        modes = [tuple(int(x) for x in part.split(",")) for part in text.split(";") if part.strip()]
    except ValueError:
        modes = []
    if not modes or any(len(lm) != 2 for lm in modes):
        raise UserInputError(f"--modes must be 'l,m;l,m;...' (got '{text}')")
    return modes


def _positive_distance(d):
    from stages.errors import UserInputError

    if not d > 0.0:
        raise UserInputError(f"--distance must be positive (got {d:g})")
    return d


def _print_gw(rep):
    where = "" if rep.get("radius") is None else f" at r = {rep['radius']:g}"
    click.echo(f"source {rep['source']}, extrapolation {rep['extrapolation']}{where}, mass "
               f"{rep['mass']:g} ({rep['mass_source']}), time: {rep['time']}")
    click.echo(f"{'mode':8}{'max |r h|':>12}{'t_max':>10}{'omega':>10}{'f [kHz]':>10}"
               f"{'peak [kHz]':>11}{'energy':>11}{'omega0':>9}{'err w0':>9}{'err ext':>9}")

    def num(x, fmt):
        width = int(fmt.split(".")[0])
        return f"{'-':>{width}}" if x is None else format(x, fmt)

    for r in rep["modes"]:
        at = r.get("at_amplitude_max", {})
        click.echo(f"{r['l']},{r['m']:<6}{r['amplitude_max']:12.4e}{num(r['t_amplitude_max'], '10.2f')}"
                   f"{num(at.get('omega'), '10.4f')}{num(at.get('f_kHz'), '10.4f')}"
                   f"{num(r.get('spectral_peak', {}).get('f_kHz'), '11.4f')}"
                   f"{r['energy']:11.3e}{num(r['omega0'], '9.4f')}"
                   f"{num(r['omega0_error'], '9.1e')}{num(r['extrapolation_error'], '9.1e')}")
    ob = rep["observer"]
    line = (f"observer (theta, phi) = ({ob['theta']:g}, {ob['phi']:g}): max |r h+| = "
            f"{ob['h_plus_max']:.4e}, max |r hx| = {ob['h_cross_max']:.4e} Msun")
    if "distance_Mpc" in ob:
        line += f"; at {ob['distance_Mpc']:g} Mpc max |h| = {ob['amplitude_max_at_distance']:.4e}"
    click.echo(line)
    click.echo(f"radiated energy {rep['energy_total']:.4e} Msun c^2")


@main.command("ejecta")
@click.argument("run", type=click.Path())
@click.option("--criterion", type=click.Choice(["geodesic", "bernoulli"]), default="geodesic",
              show_default=True, help="which criterion the mean v_inf, the histograms and the "
                                      "origin use (the masses are given for both).")
@click.option("--v-min", type=float, default=1e-6, show_default=True,
              help="velocity floor [c]: a particle counts as unbound when v_inf exceeds it "
                   "(the default lies above the round-off of -u_t; 0 is the plain criterion).")
@click.option("--tracer", "tracers", multiple=True,
              help="a per-particle float dataset to histogram over the ejecta (repeatable); "
                   "Ye and electron_fraction are taken whenever present.")
@click.option("--snapshot-every", type=click.IntRange(min=1), default=1, show_default=True,
              help="analyse every N-th snapshot (the first and the last always).")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="write the per-snapshot time series (NetCDF, coordinate time).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="write ejecta mass against time, v_inf and polar-angle histograms and the "
                   "ejecta's origin (PNG).")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object instead of a table.")
@guarded
def ejecta_cmd(run, criterion, v_min, tracers, snapshot_every, out, plot, as_json):
    """Unbound baryon mass of a run (RUN: a run directory or one snapshot file) by the geodesic
    (-u_t > 1) and Bernoulli (-h u_t > 1) criteria, per snapshot; for the last one the mean
    terminal velocity, histograms of v_inf, polar angle and tracers, and where the ejecta
    started. Masses in Msun (baryon), velocities in c."""
    from stages.analyze import ejecta

    result = ejecta.analyse(run, criterion, v_min, tracers, snapshot_every)
    if out:
        ejecta.write_series(out, result)
    if plot:
        from stages.io.figures import save_figure

        save_figure(ejecta.figure(result), plot)
    if as_json:
        print_json(result.report)
        return
    _print_ejecta(result.report)


def _print_ejecta(rep):
    def num(x, spec):
        return "-" if x is None or x != x else format(x, spec)  # NaN: nothing unbound

    click.echo(f"{rep['snapshot']}: t = {rep['time']:.6g} ({rep['time_ms']:.4g} ms), "
               f"{rep['n_particles']} particles, M_total = {rep['M_total']:.6g} Msun, "
               f"lapse {rep['lapse']}")
    for name, key in (("geodesic ", "geodesic"), ("Bernoulli", "bernoulli")):
        click.echo(f"M_ej {name} {rep[f'M_ej_{key}']:.6g} Msun "
                   f"({rep[f'n_unbound_{key}']} particles)")
    click.echo(f"mean v_inf ({rep['criterion']}, v_min = {rep['v_min']:g} c): "
               f"{num(rep['v_ej_mean'], '.4f')} c")
    o = rep["origin"]
    click.echo(f"origin at t = {o['time']:.6g}: {o['n_found']} of {o['n_ejecta']} found, "
               f"mass-weighted mean radius {num(o['r_mean'], '.4g')} "
               f"(all particles {o['r_mean_all']:.4g})")
    for k, h in rep["histograms"].items():
        if "mean" in h:
            click.echo(f"tracer {k}: mass-weighted mean over the ejecta {num(h['mean'], '.4g')}")
    s = rep["series"]
    click.echo(f"{'t':>12} {'t [ms]':>10} {'M_ej geo':>12} {'M_ej Bern':>12} {'v_ej':>8}")
    for t, tm, mg, mb, ve in zip(s["time"], s["time_ms"], s["M_ej_geodesic"],
                                 s["M_ej_bernoulli"], s["v_ej_mean"], strict=True):
        click.echo(f"{t:12.6g} {tm:10.4g} {mg:12.6g} {mb:12.6g} {num(ve, '.4f'):>8}")


@main.command("xdmf")
@click.argument("run_dir", metavar="RUN", type=click.Path(file_okay=False))
@click.option("--upgrade", is_flag=True,
              help="first rewrite grid files of format version 1 (z varying fastest, which "
                   "XDMF cannot describe) in version 2; the values stay the same.")
@guarded
def xdmf_cmd(run_dir, upgrade):
    """Write the XDMF sidecars of a run for ParaView and VisIt: snap_NNNNNN.xmf beside each
    particle snapshot, grid_NNNNNN.xmf beside each grid file, and particles.xmf and grids.xmf,
    the whole run as one time series. New runs get the per-file sidecars as they write."""
    from stages.io.run_sidecars import write_run_sidecars

    written = write_run_sidecars(run_dir, upgrade=upgrade)
    click.echo(f"wrote {len(written)} XDMF files in {run_dir}")


@main.command("render")
@click.argument("run", type=click.Path())
@click.option("--quantity", default="density", show_default=True,
              help="any per-particle field of the snapshots (density, N_star, pressure, "
                   "specific_internal_energy, lorentz_factor, vx, ...).")
@click.option("--plane", type=click.Choice(["xy", "xz", "yz"]), default="xy", show_default=True)
@click.option("--slice/--column", "is_slice", default=True,
              help="the field on the plane through the origin (default), or its integral "
                   "along the normal (the column of N_star integrates to the baryon mass).")
@click.option("--times", default=None,
              help="snapshot times, 'T,T,...' in code units or e.g. '0.5 ms,1 ms' (the nearest "
                   "snapshots; default: the last for --out, all for --movie).")
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="write the image (PNG); NAME_snap_NNNNNN.png for several times.")
@click.option("--movie", type=click.Path(dir_okay=False), default=None,
              help="write a movie over the snapshots (.mp4 or .gif).")
@click.option("--log", is_flag=True, help="logarithmic colour scale (6 decades at most).")
@click.option("--horizon", is_flag=True,
              help="draw the apparent horizon recorded by the run (its mean coordinate radius).")
@click.option("--pixels", type=click.IntRange(min=16, max=4096), default=400, show_default=True)
@click.option("--half-width", default=None,
              help="the image spans +-this about the origin, code units or e.g. '20 km' "
                   "(default: every particle's kernel support).")
@guarded
def render_cmd(run, quantity, plane, is_slice, times, out, movie, log, horizon, pixels,
               half_width):
    """SPH-interpolated images of a particle field with the particles' own kernel and smoothing
    lengths (sarracen), colour bar with units, time stamp and, with --horizon, the apparent
    horizon; a movie over the snapshots (imageio). RUN is a run directory or one snapshot."""
    from stages.analyze.render import render_run
    from stages.physics.units import parse_length, parse_time

    picked = None if times is None else [parse_time(t) for t in times.split(",") if t.strip()]
    if picked is None and movie is None:
        picked = [float("inf")]  # the last snapshot
    written = render_run(run, quantity, plane, "slice" if is_slice else "column", picked, out,
                         movie, log, horizon, pixels,
                         None if half_width is None else parse_length(half_width))
    for path in written:
        click.echo(f"wrote {path}")
