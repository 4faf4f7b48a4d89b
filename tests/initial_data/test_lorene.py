"""LORENE binaries (issue 9): parameter files, unit conversions, and, where LORENE is installed,
a 9x7x4 irrotational binary computed in the test session, imported onto the mesh and checked.

Reference (LORENE 2016 on this machine type, 17x13x12, virial error 2.5e-6): Gamma = 2,
kappa = 0.03325 (K = 123.719), M_b = 1.625 per star, 45 km: Omega = 1851.14 rad/s,
M_ADM = 2.998587 Msun, J = 8.835571 G Msun^2/c. At 9x7x4 Omega is 1.6 % high.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from sphincs_cli import analyze
from sphincs_cli import id as id_cli
from stages.errors import UserInputError
from stages.initial_data import lorene
from stages.physics import units
from tests.conftest import K_REF, needs_lorene

OMEGA_REF, M_ADM_REF, J_REF = 1851.14, 2.998587, 8.835571


def run(cli, args):
    return CliRunner().invoke(cli.main, args, catch_exceptions=False)


def test_lorene_units_match_debian_constants_and_round_trip():
    # kappa = 0.03325 rho_nuc c^2 / n_nuc^2 is K = 123.719 in G = c = Msun = 1 (LORENE 2016)
    assert K_REF == pytest.approx(123.719, abs=5e-4)
    for g in (1.8, 2.0, 2.75, 3.0):
        assert units.K_to_lorene_kappa(units.lorene_kappa_to_K(0.1, g), g) == pytest.approx(0.1, rel=1e-14)
    x = np.array([1.0, 45.0, 1e3])
    assert units.code_to_lorene_km(units.lorene_km_to_code(x)) == pytest.approx(x, rel=1e-15)
    w = 1851.14
    assert units.code_to_lorene_omega(units.lorene_omega_to_code(w)) == pytest.approx(w, rel=1e-15)
    # LORENE's Msun length G msol / c^2 differs from the IAU one by 3e-5 only
    assert units.LORENE_LENGTH_M / (units.LENGTH_KM * 1e3) == pytest.approx(1.0, abs=5e-5)
    assert units.LORENE_LENGTH_M == pytest.approx(1476.5813, abs=1e-3)
    # rho_nuc in code units; a density of 1 kg/m^3 and a curvature of 1/km
    assert units.lorene_density_to_code(units.LORENE_RHONUC_SI) == pytest.approx(2.68754e-4, rel=1e-5)
    assert units.lorene_curvature_to_code(1.0) == pytest.approx(1.4765813, rel=1e-7)


def test_parameter_files_carry_the_request():
    req = lorene.BinaryRequest(K=K_REF, gamma=2.0, baryon_mass=(1.625, 1.625),
                               separation_km=45.0, irrotational=False, resolution=9)
    files, radii = lorene.parameter_files(req)
    assert set(files) == {"par_eos1.d", "par_eos2.d", "par_grid1.d", "par_grid2.d",
                          "par_init.d", "parcoal.d"}
    init = files["par_init.d"].splitlines()
    assert float(init[3].split()[0]) == 45.0
    assert init[5].split()[0] == "0" and init[7].split()[0] == "0"  # corotating
    # initial enthalpy: that of the TOV star of M_b = 1.625, ln(1 + 2 K rho_c)
    assert float(init[4].split()[0]) == pytest.approx(0.2129, abs=2e-4)
    eos = files["par_eos1.d"].splitlines()
    assert float(eos[2].split()[0]) == 2.0
    assert float(eos[3].split()[0]) == pytest.approx(0.03325, rel=1e-13)
    grid = files["par_grid1.d"].splitlines()
    assert [int(grid[i].split()[0]) for i in (2, 4, 5)] == [4, 7, 4]
    coal = files["parcoal.d"].splitlines()
    assert float(coal[4].split()[0]) == 1.625 and float(coal[5].split()[0]) == 1.625
    assert len(coal) == 8 + len(lorene._COAL)
    assert 13.0 < radii[0] < 14.5  # isotropic radius [km] of the isolated star


@pytest.mark.parametrize("kw, words", [
    ({"separation_km": 25.0}, "touch"),
    ({"resolution": 12}, "--resolution"),
    ({"baryon_mass": (5.0, 5.0)}, "no stable star"),
    ({"gamma": 0.9}, "gamma"),
])
def test_bad_requests_are_refused(kw, words):
    args = dict(K=K_REF, gamma=2.0, baryon_mass=(1.625, 1.625), separation_km=45.0, resolution=9)
    args.update(kw)
    with pytest.raises(UserInputError, match=words):
        lorene.parameter_files(lorene.BinaryRequest(**args))


def test_missing_or_foreign_resu_is_refused_in_one_sentence(tmp_path):
    r = run(id_cli, ["bns", "--lorene", str(tmp_path / "nope.d"), "-o", str(tmp_path / "g.nc")])
    assert r.exit_code == 2 and "does not exist" in r.output
    bad = tmp_path / "resu.d"
    bad.write_bytes(b"This is not a LORENE file at all, but text.\n" * 4)
    r = run(id_cli, ["bns", "--lorene", str(bad), "-o", str(tmp_path / "g.nc")])
    assert r.exit_code == 2 and "not a LORENE" in r.output
    assert len(r.output.strip().splitlines()) == 1


def test_eos_the_driver_cannot_express_and_touching_stars(tmp_path):
    r = run(id_cli, ["bns", "--eos", "hybrid", "-o", str(tmp_path / "g.nc")])
    assert r.exit_code == 2 and "piecewise polytrope" in r.output
    r = run(id_cli, ["bns", "--K", "123.719", "--separation", "20km", "--resolution", "9",
                     "-o", str(tmp_path / "g.nc")])
    assert r.exit_code == 2 and "touch" in r.output


def test_lorene_not_installed_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setenv("SPHINCS_LORENE_DIR", str(tmp_path / "nolorene"))
    monkeypatch.setenv("HOME_LORENE", str(tmp_path / "nolorene"))
    r = run(id_cli, ["bns", "--K", "123.719", "--resolution", "9", "-o", str(tmp_path / "g.nc")])
    assert r.exit_code == 2 and "apt-get install" in r.output


# --- with LORENE -------------------------------------------------------------------------------

@pytest.fixture(scope="session")
def imported9(binary9, tmp_path_factory):
    """The binary on 3 levels of 32 and of 64 points (bitant)."""
    resu, _ = binary9
    wd = tmp_path_factory.mktemp("import9")
    out = {}
    for points in (32, 64):
        layout, data, fig, eos = lorene.import_grid(resu, wd, points=points)
        out[points] = (layout, data, lorene.grid_attrs(fig, resu, eos))
    return out


@needs_lorene
def test_lorene_binary_has_the_reference_figures(binary9):
    _, figs = binary9
    # 9x7x4: Omega 1.6 % above the converged value, M_ADM within 0.1 %, J within 3 %
    assert figs["omega_rad_s"] == pytest.approx(OMEGA_REF * 1.016, rel=3e-3)
    assert 2.0 * figs["half_adm_mass"] == pytest.approx(M_ADM_REF, rel=1e-3)
    assert figs["angular_momentum"] == pytest.approx(J_REF, rel=3e-2)
    assert abs(figs["virial_M"]) < 2e-3


@needs_lorene
def test_exported_fields_are_the_binary(binary9, tmp_path):
    resu, _ = binary9
    x = units.lorene_km_to_code(np.array([[-22.5, 0, 0], [22.5, 0, 0], [0, 0, 0], [2000, 0, 0]]))
    f, fig = lorene.evaluate(resu, x, tmp_path)
    assert fig["mass1_b"] == pytest.approx(1.625, rel=1e-5) and fig["dist"] == 45.0
    # equal stars: mirror images in x; matter at the centres, none between them or far away
    assert f["rho"][0] == pytest.approx(f["rho"][1], rel=1e-12) and f["rho"][0] > 5e-4
    assert f["rho"][2] == 0.0 and f["rho"][3] == 0.0
    assert f["eps"][0] == pytest.approx(K_REF * f["rho"][0], rel=1e-6)  # Gamma = 2 polytrope
    # orbit about +z: star 1 (x < 0) moves to -y; the standard shift drags along (beta^y > 0)
    assert f["U_y"][0] < -0.05 and f["U_y"][1] == pytest.approx(-f["U_y"][0], rel=1e-12)
    assert f["beta_y"][0] > 0.0
    assert 0.99 < f["alpha"][3] < 1.0 and f["gamma_xx"][3] == pytest.approx(1.0, abs=5e-3)


@needs_lorene
def test_imported_data_satisfy_the_constraints(imported9):
    from stages.initial_data import bns

    h, m = {}, {}
    for points, (layout, data, attrs) in imported9.items():
        rep = lorene.check_report(layout, data, attrs)
        c = rep["constraints"]
        h[points], m[points] = c["lorene_matter"]["H_L2"], c["lorene_matter"]["M_L2"]
        # the LORENE matter cancels most of the geometry's constraint terms
        assert c["lorene_matter"]["H_L2"] < 0.02 * c["vacuum"]["H_L2"]
        assert c["lorene_matter"]["M_L2"] < 0.25 * c["vacuum"]["M_L2"]
        # masses and J from the mesh against LORENE's own (0.2 % at 32 points)
        assert rep["baryon_mass_rel_error"][0] == pytest.approx(0.0, abs=2e-3)
        assert rep["baryon_mass"][0] == pytest.approx(rep["baryon_mass"][1], rel=1e-12)
        assert rep["adm_mass_rel_error"] == pytest.approx(0.0, abs=2.5e-3)
        assert rep["J_rel_error"] == pytest.approx(0.0, abs=2.5e-3)
    # H converges with the mesh (the surface's kink limits the order); M is LORENE's own
    # 9x7x4 error (it does not change with the mesh), far below the vacuum size
    assert h[64] < 0.6 * h[32]
    assert m[64] == pytest.approx(m[32], rel=0.1)
    # the momentum sign: with S_i reversed the constraint is ten times worse
    layout, data, attrs = imported9[32]
    flipped = data.copy()
    for d in "xyz":
        flipped[:, bns.BNS_FIELDS.index(f"U_{d}")] *= -1.0
    bad = bns.constraint_check(layout, flipped, lorene.attrs_eos(attrs))[0]["lorene_matter"]["M_L2"]
    assert bad > 5.0 * m[32]


@needs_lorene
def test_cli_import_and_analyze(binary9, tmp_path):
    resu, _ = binary9
    out = tmp_path / "bns.nc"
    r = run(id_cli, ["bns", "--lorene", str(resu), "--points", "32", "--json", "-o", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["levels"] == 3 and Path(out).is_file()
    r = run(analyze, ["id", str(out), "--json"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["adm_mass_volume"] == pytest.approx(s["checks"]["adm_mass_volume"], rel=1e-12)
    assert rep["lorene"]["omega_rad_s"] == pytest.approx(OMEGA_REF * 1.016, rel=3e-3)


@pytest.mark.parametrize("args, output, words", [
    (["--baryon-mass", "heavy"], "g.nc", "cannot read --baryon-mass 'heavy'"),
    (["--baryon-mass", "1.6,x"], "g.nc", "cannot read --baryon-mass 'x'"),
    ([], "g.h5", "names a particle file: add --particles N"),
])
def test_bad_bns_options_are_one_sentence(tmp_path, args, output, words):
    r = run(id_cli, ["bns", "--K", "123.719", "--resolution", "9", *args, "-o", str(tmp_path / output)])
    assert r.exit_code == 2 and words in r.output
    assert len(r.output.strip().splitlines()) == 1


# --- particles for the binary (METHOD.md 9.2-9.3) ------------------------------------------------

PARTICLE_ARGS = ["--particles", "4000", "--neighbours", "60", "--apm-iterations", "10",
                 "--equatorial-symmetry", "--points", "32"]


@pytest.fixture(scope="session")
def particles9(binary9, tmp_path_factory):
    """APM particles (2 x 2000, 60 neighbours, 10 iterations) on the 9x7x4 binary, the grid
    on 3 levels of 32 points, and the import's checks (about 15 s)."""
    from stages.io.particle_file import read_particles

    resu, _ = binary9
    out = tmp_path_factory.mktemp("particles9") / "bns.h5"  # the issue's -o: grid file bns.nc
    r = run(id_cli, ["bns", "--lorene", str(resu), *PARTICLE_ARGS, "--json", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert out.with_suffix(".nc").is_file()
    arrays, eos, _, attrs = read_particles(out.with_suffix(".h5"))
    return out, json.loads(r.stdout), arrays, attrs


@needs_lorene
def test_binary_particles_baryon_numbers_and_mirror_symmetry(particles9):
    _, summary, p, attrs = particles9
    assert summary["particles"]["n_particles"] == 4000
    one, two = p["star"] == 1, p["star"] == 2
    assert one.sum() == two.sum() == 2000
    # each star carries LORENE's baryon mass after the correction, to round-off
    for m, mb in zip((one, two), attrs["lorene_baryon_mass"], strict=True):
        assert p["baryon_number"][m].sum() == pytest.approx(mb, rel=1e-14)
        assert mb == pytest.approx(1.625, rel=1e-5)
    # equal stars: star 2 is star 1 mirrored (x -> -x), exactly; both are symmetric in z
    assert np.array_equal(p["position"][two], p["position"][one] * [-1.0, 1.0, 1.0])
    for k in ("baryon_number", "smoothing_length", "N_star"):
        assert np.array_equal(p[k][two], p[k][one])
    half = np.flatnonzero(one)[:1000]
    assert np.array_equal(p["position"][half + 1000], p["position"][half] * [1.0, 1.0, -1.0])
    # LORENE's fluid maps as (U^x, U^y, U^z) -> (U^x, -U^y, -U^z) under the mirror
    assert np.allclose(p["velocity"][two], p["velocity"][one] * [1.0, -1.0, -1.0], rtol=0, atol=1e-12)
    q = json.loads(attrs["apm_star1"])
    assert q["nu_ratio"] <= 2.0 and q["table_baryon_mass"] == pytest.approx(1.625, rel=3e-3)


@needs_lorene
def test_binary_particles_reproduce_the_lorene_density(particles9):
    _, _, p, attrs = particles9
    for k in (1, 2):
        q = json.loads(attrs[f"apm_star{k}"])
        # 2000 particles, 60 neighbours, 10 iterations (measured: interior median 4e-6, p90
        # 0.12; enclosed baryon number within 0.74 % of M_b at every scaled radius)
        assert q["interior"]["median"] < 1e-4 and q["interior"]["p90"] < 0.2
        assert q["enclosed_baryon_error"] < 0.015
        assert q["outermost_radius_over_surface"] < 1.0
    # against LORENE's N* at the particles themselves (not the tabulated target): median 2.4e-4
    err = np.abs(p["N_star"] / p["N_star_target"] - 1.0)
    assert np.median(err) < 1e-3


@needs_lorene
def test_apm_converges_on_a_binary_star_from_a_random_start(binary9, tmp_path):
    """The tidally deformed star 1 from a jittered uniform lattice: the APM lowers the error
    against the smoothed target to within twice the stretched start's and keeps a late
    iteration (issue 21; measured at 4000 particles, 100 neighbours, 60 iterations: kept 59,
    median / p90 1.1e-2 / 3.0e-2 against the stretched start's 1.5e-2 / 1.0e-1)."""
    from stages.initial_data import apm, bns_particles

    resu, _ = binary9
    _, fig = lorene.evaluate(resu, np.zeros((1, 3)), tmp_path)
    target = bns_particles.star_target(lambda x: lorene.evaluate(resu, x, tmp_path)[0], fig, 0)
    settings = apm.APMSettings(neighbours=100, max_iterations=60, stall_window=60, start="random")
    pos, history, _, kept = apm.relax(target, 4000, settings)
    _, stretched, _, _ = apm.relax(target, 4000, apm.APMSettings(neighbours=100, max_iterations=1))
    assert history["p90_error"][0] > 0.5 and kept > 30
    assert history["median_error"][kept] < 2 * stretched["median_error"][0]
    assert history["p90_error"][kept] < 2 * stretched["p90_error"][0]
    assert np.max(target.scaled_radius(pos)) < 1.0


@needs_lorene
def test_binary_particles_move_with_the_lorene_fluid(particles9, binary9, tmp_path):
    from stages.initial_data.bns_particles import fluid_at

    resu, _ = binary9
    _, _, p, _ = particles9
    f, fig = lorene.evaluate(resu, p["position"], tmp_path)
    alpha = f["alpha"]
    for i, d in enumerate("xyz"):  # v^i = alpha U^i - beta^i (coordinate velocity)
        assert p["velocity"][:, i] == pytest.approx(alpha * f[f"U_{d}"] - f[f"beta_{d}"], abs=1e-14)
    sg, w, _ = fluid_at(f)
    assert p["lorentz_factor"] == pytest.approx(w, rel=1e-14)
    # rest-frame density from the SPH estimate, cold Gamma = 2 polytrope: P = K n^2
    assert p["density"] == pytest.approx(p["N_star"] / (sg * w), rel=1e-14)
    assert p["pressure"] == pytest.approx(K_REF * p["density"] ** 2, rel=1e-6)
    # on average each star moves with the orbit: <v^y> = Omega x_c (0.141 c) within 1 %
    omega = units.lorene_omega_to_code(fig["omega"])
    for k in (1, 2):
        m = p["star"] == k
        x_c = np.average(p["position"][m, 0], weights=p["baryon_number"][m])
        assert np.mean(p["velocity"][m, 1]) == pytest.approx(omega * x_c, rel=1e-2)


@needs_lorene
def test_constraints_with_the_particles_matter(particles9):
    out, summary, _, _ = particles9
    c = summary["checks"]["constraints"]
    h_p, h_l, h_v = (c[k]["H_L2"] for k in ("particle_matter", "lorene_matter", "vacuum"))
    m_p, m_l = c["particle_matter"]["M_L2"], c["lorene_matter"]["M_L2"]
    # 2 x 2000 particles (median h 1.13) on 32 points (finest dx 1.90): measured H 1.9e-5 against
    # 5.1e-6 with the LORENE matter (x 3.75) and 3.4e-4 in vacuum; M 5.5e-6 against 5.2e-6
    # (without the surface fill of the mapping: H 1.2e-4, M 1.2e-5)
    assert h_p < 8.0 * h_l and h_p < 0.1 * h_v
    assert m_p < 1.5 * m_l
    # the particles' own quadrature of LORENE's E and J_z (measured +0.21 % and +0.20 %) and
    # their map onto the mesh (+0.89 % and +0.94 %), which the evolving metric starts from
    for name, s in summary["checks"]["particle_sources"].items():
        assert abs(s["particles_rel_error"]) < 5e-3, name
        assert abs(s["mapped_rel_error"]) < 2e-2, name
    mapping = summary["checks"]["particle_mapping"]
    assert mapping["points"] == mapping["vacuum"] + mapping["restricted"] + sum(
        v for k, v in mapping.items() if k.startswith("order_"))
    # sphincs-analyze id on the particle file: per-star figures and the same constraints
    r = run(analyze, ["id", str(out.with_suffix(".h5")), "--json"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout)
    assert rep["star1"]["baryon_number_rel_error"] == pytest.approx(0.0, abs=1e-14)
    assert rep["star2"]["apm"]["mirrored"] is True
    assert rep["grid"]["constraints"]["particle_matter"]["H_L2"] == pytest.approx(h_p, rel=1e-12)


def test_piecewise_polytrope_parameter_file():
    """LORENE's Eos_multi_poly (type 110) for Read et al.'s SLy: the densest crust piece, the
    core indices, log10(p1/c^2) in g/cm^3, and the initial enthalpy ln(1 + eps + P/rho) of our
    SLy TOV star of that baryon mass."""
    from scipy.optimize import brentq

    from stages.initial_data import tov
    from stages.physics.eos import PRESETS, SLY_CRUST, make_eos

    req = lorene.BinaryRequest(pieces=PRESETS["SLy"], baryon_mass=(1.4232, 1.4232),
                               separation_km=45.0, resolution=9)
    assert req.eos().name == "piecewise" and req.eos().kind == "piecewise"
    files, _ = lorene.parameter_files(req)
    eos = [line.split("\t")[0] for line in files["par_eos1.d"].splitlines()]
    assert eos[0] == "110" and int(eos[2]) == 4
    assert [float(g) for g in eos[3:7]] == [SLY_CRUST[-1][0], 3.005, 2.988, 2.851]
    assert float(eos[7]) == SLY_CRUST[-1][1]
    assert float(eos[8]) == pytest.approx(34.384 - 2 * np.log10(units.C_CGS), rel=1e-15)
    assert [float(r) for r in eos[9:11]] == [14.7, 15.0] and eos[12:] == ["0."] * 3
    sly = make_eos("SLy")
    hc = float(files["par_init.d"].splitlines()[4].split()[0])
    rc_max = tov.maximum_mass(sly)[1]
    rho_c = brentq(lambda r: tov.tov_figures(sly, r)[1] - 1.4232, 1e-6, rc_max, xtol=1e-14)
    assert hc == pytest.approx(np.log(1 + sly.eps_cold(rho_c).item()
                                      + sly.p_cold(rho_c).item() / rho_c), rel=1e-12)
