"""What every file of the project shares: atomic writes, provenance, format checks.

A file names its format and format version in root attributes; readers refuse anything else
with one sentence (FileFormatError), never a traceback.
"""

import contextlib
import datetime
import functools
import os
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import h5py

from stages.errors import UserInputError

UNITS = "G = c = Msun = 1 (length 1.476625 km, time 4.925491e-6 s, density 6.176e17 g/cm^3)"


class FileFormatError(UserInputError):
    """A missing, unreadable, truncated or foreign file; the message is one sentence."""


@contextlib.contextmanager
def atomic_output(path):
    """Yield a temporary path in the target's directory; rename it into place on success.

    A killed or failed write never leaves a file under the final name that looks whole.
    """
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise FileFormatError(f"cannot write {path}: the directory {path.parent} does not exist")
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")  # writers that go by
    # the suffix (ffmpeg, imageio) still see it
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def package_version():
    try:
        return metadata.version("sphincs")
    except metadata.PackageNotFoundError:
        return "unknown"


@functools.cache
def git_commit():
    """The commit of the code that runs, read once per process (a run's later files name the code
    it started with, not a checkout made meanwhile), with '+dirty' when the package's sources
    differ from it."""
    here = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=5, check=False).stdout.strip()
        if not head:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--",
                                "stages", "sphincs_cli"], capture_output=True, text=True,
                               timeout=5, check=False).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance():
    return {
        "package_version": package_version(),
        "command_line": shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]),
        "git_commit": git_commit(),
        "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


def write_header(h5, fmt, version):
    h5.attrs["format"] = fmt
    h5.attrs["format_version"] = version
    h5.attrs["units"] = UNITS
    prov = h5.require_group("provenance")
    for k, v in provenance().items():
        prov.attrs[k] = v


def open_checked(path, fmt, versions):
    """Open an HDF5 file for reading after checking it exists, is HDF5 and has format `fmt`."""
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path} does not exist or is not a file")
    try:
        h5 = h5py.File(path, "r")
    except OSError:
        raise FileFormatError(f"{path} is not a readable HDF5 file (truncated or foreign?)") from None
    found = h5.attrs.get("format")
    if isinstance(found, bytes):
        found = found.decode()
    if found != fmt:
        h5.close()
        what = f"format '{found}'" if found is not None else "no 'format' attribute"
        raise FileFormatError(f"{path} is not a {fmt} file (it has {what})")
    version = int(h5.attrs.get("format_version", -1))
    if version not in versions:
        h5.close()
        raise FileFormatError(f"{path} has {fmt} format version {version}; this program reads "
                              f"version(s) {', '.join(map(str, versions))}")
    return h5
