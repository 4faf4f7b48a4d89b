"""Atomic output of matplotlib figures (PNG) and movies (mp4, gif by imageio; the analysis
stage draws, io writes)."""

from pathlib import Path

from stages.io.common import atomic_output


def save_figure(fig, path):
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format=fmt, dpi=120, bbox_inches="tight")


def save_movie(frames, path, fps):
    """frames: equal-sized (height, width, 3) uint8 arrays; mp4 (H.264 by imageio-ffmpeg) or
    gif by the suffix of path."""
    from stages.extras import need

    imageio = need("imageio.v2", "viz", "a movie")
    path = Path(path)
    gif = path.suffix.lower() == ".gif"
    if not gif:
        need("imageio_ffmpeg", "viz", "an mp4 movie")
    with atomic_output(path) as tmp:
        if gif:
            imageio.mimwrite(tmp, frames, format="GIF", duration=1000.0 / fps, loop=0)
        else:
            imageio.mimwrite(tmp, frames, format="FFMPEG", fps=fps, macro_block_size=1)
