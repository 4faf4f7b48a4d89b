"""SPH renders through sarracen with our kernel (stages.analyze.sarracen_frame, render): the data
frame round trip, our Wendland kernel's column table against its exact integral, the column of
N* of a TOV star integrating to its baryon mass, a slice through it reproducing the TOV density
profile, and the images and movie of `sphincs-analyze render` on a tiny run directory."""

from math import pi

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import quad

from sphincs_cli import analyze
from stages.initial_data import apm, tov
from stages.io.particle_file import read_particles, write_particles
from stages.physics.eos import make_eos
from stages.physics.kernels import w_array

pytest.importorskip("sarracen")
from stages.analyze import render  # noqa: E402
from stages.analyze.sarracen_frame import frame, read_frame, sphincs_kernel  # noqa: E402

SCENE = '[hydro]\nkernel = "wendland_c2"\n'  # the kernel a snapshot's scene names


def placed(star, n):
    """n particles of equal baryon number on the star (stretched close packing and the
    baryon-number correction, no APM iterations), Wendland C2 with 100 neighbours."""
    settings = apm.APMSettings(kernel="wendland_c2", neighbours=100, max_iterations=0)
    return apm.build_particles(star, n, settings)[0]


@pytest.fixture(scope="module")
def star():
    """The Font et al. star with 10000 particles."""
    star = tov.solve_tov(make_eos("polytrope", K=100, gamma=2), 1.28e-3)
    return star, placed(star, 10000)


@pytest.fixture(scope="module")
def run(star, tmp_path_factory):
    """A run directory of two snapshots of the star, the second with the star shrunk by 10 %."""
    path = tmp_path_factory.mktemp("render")
    _, p = star
    box = (np.full(3, -20.0), np.full(3, 20.0), ())
    for step, t, scale in ((0, 0.0, 1.0), (100, 203.0, 0.9)):
        arrays = dict(p, position=scale * p["position"], smoothing_length=scale * p["smoothing_length"])
        write_particles(path / f"snap_{step:06d}.h5", "snapshot", arrays, {"name": "polytrope"},
                        box, time=t, step=step, attrs={"scene": SCENE})
    return path


def test_the_frame_carries_our_particles(run):
    """Columns, kernel, mass and density columns, units and time of the snapshot."""
    arrays, _, _, attrs = read_particles(run / "snap_000100.h5")
    sdf = read_frame(run / "snap_000100.h5")
    assert len(sdf) == len(arrays["id"]) and sdf.params["time"] == 203.0
    np.testing.assert_array_equal(sdf[["x", "y", "z"]].to_numpy(), arrays["position"])
    np.testing.assert_array_equal(sdf["h"].to_numpy(), arrays["smoothing_length"])
    assert (sdf.mcol, sdf.rhocol, sdf.kernel.name) == ("baryon_number", "N_star", "wendland_c2")
    assert sdf.units["x"].startswith("Msun") and sdf.units["vx"].startswith("c")
    assert sdf.kernel.w(0.7, 3) == pytest.approx(float(w_array(0.7, 1.0, "wendland_c2")), rel=1e-15)


@pytest.mark.parametrize("name", ["wendland_c6", "cubic_spline"])
def test_column_table_is_the_line_of_sight_integral_of_our_kernel(name):
    """The table sarracen interpolates for column renders: int W(sqrt(q^2 + z^2)) dz to 1e-10,
    and the table integrates to 1 over the plane (2 pi int q F(q) dq)."""
    kernel = sphincs_kernel(name)
    table = kernel.get_column_kernel(1000)
    q = np.linspace(0.0, 2.0, 1000)
    for i in (0, 250, 600, 990):
        exact = quad(lambda z, qi=q[i]: float(w_array(np.hypot(qi, z), 1.0, name)), -2, 2,
                     points=(0.0,), epsabs=1e-15, epsrel=1e-13, limit=200)[0]
        assert table[i] == pytest.approx(exact, rel=1e-10, abs=1e-14)
    assert 2 * pi * np.trapezoid(q * table, q) == pytest.approx(1.0, abs=1e-5)


def test_column_of_n_star_integrates_to_the_baryon_mass(run, star):
    """sum over pixels of the column of N* times the pixel area = sum nu: measured 1.2e-6 at
    100, 200 and 400 pixels across, the floor of sarracen's linear interpolation in the
    1000-entry column table (the pixel sum of the smooth kernel converges beyond it)."""
    sdf = read_frame(run / "snap_000000.h5")
    img, L = render.image(sdf, "N_star", "xz", "column", pixels=200)
    area = (2 * L / 200) ** 2
    total = float(star[1]["baryon_number"].sum())
    assert img.sum() * area == pytest.approx(total, rel=1e-5)


def test_slice_is_the_sph_interpolant_of_our_particles(run, star):
    """Every pixel of a slice is sum_b V_b n_b W_b / sum_b V_b W_b (V = nu/N*, W with h_b of
    our kernel) at the pixel's centre, and 0 where sum_b V_b W_b < 1/2 (beyond the particles'
    surface), summed here by brute force: to 1e-12."""
    _, p = star
    sdf = read_frame(run / "snap_000000.h5")
    img, L = render.image(sdf, "density", "xz", "slice", half_width=6.0, pixels=24)
    c = -L + (np.arange(24) + 0.5) * 2 * L / 24
    X, Z = (a.ravel() for a in np.meshgrid(c, c))  # rows along z, columns along x
    pixels = np.stack([X, np.zeros_like(X), Z], axis=1)
    d = np.linalg.norm(pixels[:, None, :] - p["position"][None, :, :], axis=2)
    W = w_array(d, p["smoothing_length"][None, :], "wendland_c2") * (p["baryon_number"] / p["N_star"])
    inside = W.sum(axis=1) >= 0.5
    assert 0 < np.count_nonzero(~inside) < inside.size  # the image reaches beyond the surface
    np.testing.assert_allclose(img.ravel(), np.where(inside, W @ p["density"] / W.sum(axis=1), 0.0),
                               rtol=1e-12)


def slice_error(star, particles, pixels=80):
    """slice / TOV rho(r_iso) - 1 of the xy slice of the rest-frame density inside R/2."""
    sdf = frame(particles, {"scene": SCENE})
    R = star.R_iso
    img, L = render.image(sdf, "density", "xy", "slice", half_width=R, pixels=pixels)
    centres = -L + (np.arange(pixels) + 0.5) * 2 * L / pixels
    r = np.hypot(*np.meshgrid(centres, centres))
    inside = r < 0.5 * R
    return img[inside] / star.at_isotropic_radius(r[inside], "rho") - 1


def test_slice_reproduces_the_tov_density_profile(star):
    """The xy slice of the rest-frame density against the TOV rho(r_iso) inside R/2: median
    1.2 % (max 2.0 %) low at 10000 particles, whose own densities match it to 4e-5 (median).
    What is left is the kernel's smoothing of a concave profile, (1/6) <q^2> h^2 lap rho < 0:
    it has that sign everywhere and falls as h^2, by 2.39 from 3000 particles (h = 0.79 at the
    centre; median 2.9 %) to 10000 (h = 0.53; h^2 ratio 2.25)."""
    tov_star, p = star
    fine = slice_error(tov_star, p)
    coarse = slice_error(tov_star, placed(tov_star, 3000))
    assert np.all(fine < 0.0) and np.all(coarse < 0.0)
    assert np.median(np.abs(fine)) < 0.015 and np.max(np.abs(fine)) < 0.025
    assert np.median(np.abs(coarse)) / np.median(np.abs(fine)) > 1.9


def test_render_command_writes_images_and_a_movie(run, tmp_path):
    out, movie = tmp_path / "rho.png", tmp_path / "rho.gif"
    r = CliRunner().invoke(analyze.main, ["render", str(run), "--log", "--times", "0,1 ms",
                                          "--out", str(out), "--movie", str(movie),
                                          "--pixels", "64"], catch_exceptions=False)
    assert r.exit_code == 0, r.output
    import imageio.v2 as imageio

    frames = imageio.mimread(movie)
    assert len(frames) == 2 and frames[0].shape == frames[1].shape
    for stem in ("snap_000000", "snap_000100"):
        assert (tmp_path / f"rho_{stem}.png").stat().st_size > 1000


@pytest.mark.parametrize("args, message", [
    (["--quantity", "colour", "--out", "x.png"], "no per-particle field 'colour'"),
    (["--out", "x.png", "--horizon"], "no horizon record"),
    (["--movie", "x.avi"], "must end in .mp4 or .gif"),
    ([], "give --out")])
def test_render_bad_input(run, tmp_path, args, message):
    r = CliRunner().invoke(analyze.main, ["render", str(run), *args])
    assert r.exit_code == 2 and message in r.output, r.output
    assert not list(tmp_path.glob("x*"))
