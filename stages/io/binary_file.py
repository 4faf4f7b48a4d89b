"""The background record of a binary's run (HDF5, format 'sphincs-binary'): binary.h5 in the run
directory, what star.h5 is to a single star's run (stages.evolve.binary_start).

Layout (code units, G = c = Msun = 1):
    /            attrs format, format_version, units
    /provenance  attrs package_version, command_line, git_commit, created_utc
    /eos         attrs name, kind, parameters (JSON) of the cold EOS the particles were made with
    /binary      attrs M_adm, J_adm, omega, separation, f_gw_initial_Hz, M_b1, M_b2 (LORENE's),
                 star1_particles (ids below it belong to star 1), matter_radius, lorene_resu
"""

import h5py

from stages.io.common import FileFormatError, atomic_output, open_checked, write_header

FORMAT = "sphincs-binary"
VERSION = 1
TEXT_KEYS = ("lorene_resu",)


def write_binary(path, record):
    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            write_header(h5, FORMAT, VERSION)
            for group in ("eos", "binary"):
                g = h5.create_group(group)
                for k, v in record[group].items():
                    g.attrs[k] = v


def read_binary(path):
    with open_checked(path, FORMAT, (VERSION,)) as h5:
        try:
            record = {group: {k: _value(k, v) for k, v in h5[group].attrs.items()}
                      for group in ("eos", "binary")}
        except KeyError as err:
            raise FileFormatError(f"{path} is a damaged binary file (missing {err})") from None
    return record


def _value(key, v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, str) or key in TEXT_KEYS:
        return str(v)
    return v.item() if hasattr(v, "item") else v
