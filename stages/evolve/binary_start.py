"""The initial state of a binary neutron star (issue 19): the particle file of `sphincs-id bns`
and the LORENE metric as the first BSSN state of a coupled run.

The metric: the grid file written beside the particles (its attribute grid_file) when it holds
the scene's mesh, otherwise the LORENE solution (its attribute lorene_resu) evaluated anew at
every point of the scene's levels (stages.initial_data.lorene.import_grid). Both give the ADM
fields and K_ij, which become BSSN variables as in `sphincs-analyze id` (bns.bssn_levels), so the
run's first constraint norms are those of the imported data with the particles' T_munu.

The particles keep their positions, baryon numbers and coordinate velocities v^i = alpha U^i -
beta^i; their densities are made anew in the mesh's metric (star_start.fluid_state), so the
binary starts in the equilibrium of its own discretisation, as a single star does.

Symmetry: the whole particle set is evolved and folded onto the mirrored mesh for T_munu
(tmunu.folded). A binary is symmetric under z -> -z (bitant) but not under x -> -x or y -> -y,
since the stars orbit: `check_symmetry` refuses a mesh symmetry the particles and their
velocities do not have.

The run's background record (binary.h5 in the run directory; stages.io.binary_file) holds
LORENE's figures, the count of star 1's particles (ids below it), the matter's radius and the
mass that particles leaving the mesh orbit (LORENE's ADM mass).
"""

import json
import tempfile
from pathlib import Path

import numpy as np

from stages.errors import UserInputError
from stages.initial_data import bns, lorene
from stages.io.grid_file import read_grid
from stages.io.particle_file import read_particles
from stages.physics import units

BINARY_KIND = "lorene_bin_ns_particles"
# the largest mirror asymmetry a particle set may have for a mirrored axis (check_symmetry)
ASYMMETRY_MAX = 0.2


def is_binary_file(path):
    """Whether `path` is a binary's particle file (sphincs-id bns --particles), without raising."""
    import h5py

    try:
        with h5py.File(path, "r") as h5:
            kind = h5.attrs.get("initial_data")
    except OSError:
        return False
    return (kind.decode() if isinstance(kind, bytes) else kind) == BINARY_KIND


def read_binary_particles(path):
    """(datasets, EOS attributes, file attributes) of a binary's particle file."""
    arrays, eos_attrs, _, attrs = read_particles(path, kinds=("initial",))
    if "star" not in arrays or "smoothing_length" not in arrays:
        raise UserInputError(f"{path} lacks the datasets star and smoothing_length of a binary's "
                             f"particle file; make it anew with sphincs-id bns --particles N")
    return arrays, eos_attrs, attrs


def check_neighbours(scene, attrs, path):
    """Refuse a scene whose SPH neighbour number is not the one the APM placed the particles
    for: their SPH density would differ at t = 0 from the density they were relaxed to, and the
    stars start out of equilibrium. Measured on the 42 km binary (2 x 3000 particles placed at
    300 neighbours, evolved at 100): the central density falls 20 % in 0.25 ms, the particles'
    J_z rises to +0.5 % of LORENE's and their map's to +1.2 %, and the orbit widens by 16 % in
    f_GW; placed at 100, the star pulsates by 6 % and the orbit does not widen (README)."""
    placed = json.loads(attrs.get("apm_settings", "{}")).get("neighbours")
    wanted = scene["hydro"]["neighbours"]
    if placed is not None and int(placed) != wanted:
        raise UserInputError(
            f"the particles of {path} were placed for {placed} SPH neighbours and the scene "
            f"evolves them with hydro.neighbours = {wanted}, which changes their density at the "
            f"start: make them with sphincs-id bns --neighbours {wanted}, or set "
            f"hydro.neighbours = {placed}")


def check_symmetry(layout, x, v, nu, path):
    """Refuse a mesh symmetry the particle set lacks. For a mirrored axis a the set must be
    even under x_a -> -x_a: the baryon centre on the plane, and every other velocity component
    even in x_a (sum nu sign(x_a) v_b ~ 0). An orbiting binary fails this for x and y by
    O(1)."""
    names = "xyz"
    for a, mirrored in enumerate(layout.mirrored):
        if not mirrored:
            continue
        side = np.sign(x[:, a])
        worst = abs(np.sum(nu * x[:, a])) / max(np.sum(nu * np.abs(x[:, a])), 1e-300)
        for b in range(3):
            if b != a:
                scale = np.sum(nu * np.abs(v[:, b]))
                if scale > 0.0:
                    worst = max(worst, abs(np.sum(nu * side * v[:, b])) / scale)
        if worst > ASYMMETRY_MAX:
            raise UserInputError(
                f"the particles of {path} are not symmetric under {names[a]} -> -{names[a]} "
                f"(asymmetry {worst:.2f}), which grid.symmetry = '{layout.symmetry}' assumes; "
                f"a binary's orbit allows only 'bitant' or 'none'")


def check_fits(layout, x, path):
    """Both stars inside the finest level (their particles; the kernel supports of the
    outermost may reach a little beyond it, into the next level, which maps and interpolates
    there as everywhere)."""
    finest = layout.half_width(layout.levels - 1)
    extent = float(np.max(np.abs(x)))
    if extent > finest:
        raise UserInputError(
            f"the stars of {path} reach |x_i| = {extent:.4g}, beyond the finest level's "
            f"half-width {finest:.4g}; lower grid.levels or raise grid.outer_boundary (the "
            f"finest half-width is outer_boundary / 2^(levels-1))")


def binary_metric(layout, attrs, path, eos):
    """(levels, len(bns.BNS_FIELDS), ...) the LORENE fields on the scene's mesh, and the grid
    file's attributes (LORENE's figures): from the grid file beside the particles when it holds
    this mesh, else from the LORENE solution evaluated anew (module doc; `eos`, the particle
    file's cold EOS, is the solution's)."""
    path = Path(path)
    grid = path.parent / str(attrs.get("grid_file", ""))
    if attrs.get("grid_file") and grid.is_file():
        glayout, fields, data, gattrs = read_grid(grid)
        if tuple(fields) != bns.BNS_FIELDS:
            raise UserInputError(f"{grid} is not the grid file of a LORENE binary "
                                 f"(sphincs-id bns)")
        if _same_mesh(glayout, layout):
            return np.ascontiguousarray(data), gattrs
        where = f"{grid} holds another mesh ({glayout.levels} levels of {glayout.points}, outer " \
                f"{glayout.outer:.6g}, {glayout.symmetry})"
    else:
        where = f"its grid file {grid.name or '(none named)'} is not beside it"
    resu = Path(str(attrs.get("lorene_resu", "")))
    if not resu.is_file():
        raise UserInputError(f"{path} has no metric for this mesh: {where}, and its LORENE "
                             f"solution {resu} is not there to evaluate anew; make the grid "
                             f"file with sphincs-id bns --levels {layout.levels} --points "
                             f"{layout.points} --outer {layout.outer:.10g} --symmetry "
                             f"{layout.symmetry}")
    missing = lorene.lorene_installed()
    if missing is not None:
        raise UserInputError(f"{path} has no metric for this mesh ({where}) and LORENE, which "
                             f"would evaluate it anew, is not installed: {missing}")
    with tempfile.TemporaryDirectory() as tmp:
        layout, data, fig, eos = lorene.import_grid(resu, tmp, layout=layout, eos=eos)
    return data, lorene.grid_attrs(fig, resu, eos)


def _same_mesh(a, b):
    return (a.levels == b.levels and a.points == b.points and a.symmetry == b.symmetry
            and a.ghost == b.ghost and np.isclose(a.outer, b.outer, rtol=1e-12, atol=0.0))


def binary_record(eos_attrs, attrs, gattrs, arrays):
    """The run's background record (module doc): {"eos": ..., "binary": scalars}."""
    star = arrays["star"]
    first = int(np.count_nonzero(star == 1))
    if not np.all(star[:first] == 1):
        raise UserInputError("the particles of star 1 must come first in a binary's particle file")
    radius = float(np.max(np.linalg.norm(arrays["position"], axis=1)
                          + 2.0 * arrays["smoothing_length"]))
    return {"eos": dict(eos_attrs), "binary": {
        "M_adm": float(gattrs["lorene_mass_adm"]),
        "J_adm": float(gattrs["lorene_angu_mom"]),
        "omega": float(gattrs["lorene_omega_code"]),
        "separation": float(gattrs["lorene_separation_code"]),
        "f_gw_initial_Hz": float(gattrs["lorene_omega"]) / np.pi,
        "M_b1": float(gattrs["lorene_mass1_b"]), "M_b2": float(gattrs["lorene_mass2_b"]),
        "star1_particles": first, "matter_radius": radius,
        "lorene_resu": str(attrs.get("lorene_resu", "")),
    }}


def describe(record):
    b = record["binary"]
    return (f"binary: M_ADM {b['M_adm']:.6g}, J {b['J_adm']:.6g}, separation "
            f"{units.code_to_km(b['separation']):.4g} km, f_GW {b['f_gw_initial_Hz']:.5g} Hz")


def orbit_row(ids, nu, x, star1_particles):
    """The diagnostics row's orbit: each star's baryon centre (ids below star1_particles are
    star 1), their coordinate separation and the orbital phase atan2(dy, dx) of star 2 seen
    from star 1 (in (-pi, pi]; meaningful until the stars touch)."""
    one = ids < star1_particles
    row = {}
    centres = []
    for k, sel in ((1, one), (2, ~one)):
        m = nu[sel]
        c = (m[:, None] * x[sel]).sum(axis=0) / m.sum() if m.size else np.full(3, np.nan)
        centres.append(c)
        row |= {f"star{k}_x": float(c[0]), f"star{k}_y": float(c[1]), f"star{k}_z": float(c[2])}
    d = centres[1] - centres[0]
    return row | {"separation": float(np.linalg.norm(d)),
                  "orbital_phase": float(np.arctan2(d[1], d[0]))}
