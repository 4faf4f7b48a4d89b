"""SPH renders of a run's particles (sphincs-analyze render): images of any per-particle field,
interpolated with the particles' own kernel and smoothing lengths by sarracen
(stages.analyze.sarracen_frame), and movies over the snapshots by imageio.

  * slice: A(x) = sum_b (nu_b/N*_b) A_b W(x - x_b, h_b) / sum_b (nu_b/N*_b) W(x - x_b, h_b) on
    the plane through the origin (sarracen's normalised cross section, exact for a constant
    field and free of the deficit at a free surface that the plain sum has), and vacuum (0)
    where the plain sum of the weights is below 1/2: the normalised sum would carry the
    outermost particles' values out to their kernels' reach, 2h beyond the surface.
  * column: int A dz = sum_b (nu_b/N*_b) A_b int W dz along the axis normal to the plane, not
    normalised, so that the column of N_star integrates over the image to the baryon mass
    sum nu (the pixel quadrature is the only error).
The image spans +-half_width about the origin (default: every particle's support), pixel
centres as sarracen places them; the colour scale is shared by all frames of a movie. A run's
apparent horizon, where one was found within 2 M of a frame's time, is drawn as a circle of its
mean coordinate radius.
"""

from pathlib import Path

import numpy as np

from stages.analyze.horizons import horizon_near, read_horizon_record
from stages.analyze.plots import plt
from stages.analyze.sarracen_frame import read_frame
from stages.errors import UserInputError
from stages.extras import need
from stages.io.figures import save_figure, save_movie
from stages.io.particle_file import FIELD_UNITS, snapshot_time
from stages.physics import units

PLANES = {"xy": ("x", "y", "z"), "xz": ("x", "z", "y"), "yz": ("y", "z", "x")}
MODES = ("slice", "column")
FPS = 8
SURFACE_WEIGHT = 0.5  # a slice pixel with less kernel weight lies outside the particles' surface


def default_half_width(sdf, plane):
    """The half-width that holds every particle's kernel support (2h) in the plane's axes."""
    a, b, _ = PLANES[plane]
    h = sdf["h"].to_numpy()
    return float(max(np.max(np.abs(sdf[a].to_numpy()) + 2 * h),
                     np.max(np.abs(sdf[b].to_numpy()) + 2 * h)))


def image(sdf, quantity, plane="xy", mode="slice", half_width=None, pixels=400):
    """(pixels x pixels array, half_width): rows along the plane's second axis, columns along
    its first (module docstring)."""
    interpolate = need("sarracen.interpolate", "viz", "rendering")
    if plane not in PLANES:
        raise UserInputError(f"unknown plane '{plane}'; use {', '.join(PLANES)}")
    if mode not in MODES:
        raise UserInputError(f"unknown render mode '{mode}'; use {', '.join(MODES)}")
    if quantity not in sdf.columns:
        raise UserInputError(f"the snapshot has no per-particle field '{quantity}'; it has "
                             f"{', '.join(map(str, sdf.columns))}")
    a, b, c = PLANES[plane]
    L = default_half_width(sdf, plane) if half_width is None else float(half_width)
    if not L > 0.0:
        raise UserInputError(f"the image half-width must be positive (got {L:g})")
    common = {"x": a, "y": b, "kernel": sdf.kernel, "x_pixels": pixels, "y_pixels": pixels,
              "xlim": (-L, L), "ylim": (-L, L), "dens_weight": False}
    if mode == "column":
        img = interpolate.interpolate_3d_proj(sdf, quantity, normalize=False, **common)
    else:
        with np.errstate(invalid="ignore"):  # 0/0 where no kernel reaches: sarracen gives 0
            img = interpolate.interpolate_3d_cross(sdf, quantity, z=c, z_slice=0.0,
                                                   normalize=True, **common)
            sdf["_unity"] = 1.0  # the plain sum of V_b W_b: 1 inside, 1/2 at a flat surface
            weight = interpolate.interpolate_3d_cross(sdf, "_unity", z=c, z_slice=0.0,
                                                      normalize=False, **common)
            del sdf["_unity"]
        img = np.where(np.asarray(weight) >= SURFACE_WEIGHT, img, 0.0)
    return np.asarray(img), L


def label(quantity, plane, mode):
    unit = FIELD_UNITS.get(quantity, "code units")
    if mode == "column":
        return f"column of {quantity} along {PLANES[plane][2]} [{unit} x Msun]"
    return f"{quantity} [{unit}]"


def figure(img, L, quantity, plane, mode, time, log=False, limits=None, horizon=None):
    """A matplotlib figure of one image: colour bar with units, time stamp, horizon circle."""
    from matplotlib.colors import LogNorm, Normalize

    a, b, _ = PLANES[plane]
    lo, hi = limits if limits is not None else color_limits([img], log)
    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=100)
    norm = LogNorm(lo, hi) if log else Normalize(lo, hi)
    shown = np.where(img > 0.0, img, np.nan) if log else img
    im = ax.imshow(shown, origin="lower", extent=(-L, L, -L, L), norm=norm, cmap="inferno")
    fig.colorbar(im, ax=ax, label=label(quantity, plane, mode))
    if horizon is not None:
        centre, radius = horizon
        i, j = "xyz".index(a), "xyz".index(b)
        ax.add_patch(plt.Circle((centre[i], centre[j]), radius, fill=False, color="cyan",
                                lw=1.5, label="apparent horizon"))
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel(f"{a} [Msun]")
    ax.set_ylabel(f"{b} [Msun]")
    where = f"{PLANES[plane][2]} = 0" if mode == "slice" else "column"
    ax.set_title(f"t = {time:.1f} M = {units.code_to_ms(time):.3f} ms, {plane} {where}")
    return fig


def color_limits(images, log):
    """(low, high) over all images; for a log scale the positive values, at most 6 decades."""
    values = np.concatenate([np.ravel(i) for i in images])
    if log:
        values = values[values > 0.0]
        if values.size == 0:
            raise UserInputError("the rendered field has no positive value for --log")
        hi = float(values.max())
        return max(float(values.min()), 1e-6 * hi), hi
    lo, hi = float(values.min()), float(values.max())
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def snapshots(run, times=None):
    """The snapshot files of a run (or the one file given), those nearest to `times` (code
    units; inf: the last) if given, in time order without repeats."""
    run = Path(run)
    files = [run] if run.is_file() else sorted(run.glob("snap_*.h5"))
    if not files:
        raise UserInputError(f"{run} holds no particle snapshots (snap_*.h5)")
    if times is None:
        return files
    at = np.array([snapshot_time(f) for f in files])
    picks = sorted({int(np.argmin(np.abs(at - np.clip(t, at.min(), at.max())))) for t in times})
    return [files[i] for i in picks]


def render_run(run, quantity, plane="xy", mode="slice", times=None, out=None, movie=None,
               log=False, horizon=False, pixels=400, half_width=None):
    """Images (out: one PNG per snapshot, NAME_<snapshot>.png when there are several) and/or a
    movie (mp4 or gif) of the snapshots; returns the paths written."""
    if out is None and movie is None:
        raise UserInputError("give --out image.png or --movie movie.mp4 (or .gif)")
    if movie is not None and Path(movie).suffix.lower() not in (".mp4", ".gif"):
        raise UserInputError(f"--movie must end in .mp4 or .gif (got {movie})")
    need("sarracen.interpolate", "viz", "rendering")  # before any snapshot is read
    if movie is not None:
        need("imageio.v2", "viz", "a movie")
    record = None
    if horizon:
        base = Path(run) if Path(run).is_dir() else Path(run).parent
        record = read_horizon_record(base)
        if record is None:
            raise UserInputError(f"{base} holds no horizon record (diagnostics.nc, group "
                                 f"horizons) for --horizon")
    files = snapshots(run, times)
    L = half_width if half_width is not None else \
        max(default_half_width(read_frame(f), plane) for f in files)  # one extent for all
    frames = []
    for f in files:
        sdf = read_frame(f)
        frames.append((f, sdf.params["time"], image(sdf, quantity, plane, mode, L, pixels)[0]))
    limits = color_limits([fr[2] for fr in frames], log)
    written, movie_frames = [], []
    for f, t, img in frames:
        fig = figure(img, L, quantity, plane, mode, t, log, limits,
                     horizon_near(record, t) if record is not None else None)
        if out is not None:
            path = Path(out) if len(frames) == 1 else \
                Path(out).with_name(f"{Path(out).stem}_{f.stem}{Path(out).suffix}")
            save_figure(fig, path)
            written.append(path)
        if movie is not None:
            movie_frames.append(_pixels(fig))
        plt.close(fig)
    if movie is not None:
        save_movie(movie_frames, movie, FPS)
        written.append(Path(movie))
    return written


def _pixels(fig):
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
