"""What every evolution loop shares: output schedules and the restart check."""

import math

from stages.errors import UserInputError


def next_multiple(t, every):
    """The first multiple of `every` after t (output times land on multiples)."""
    return (math.floor(t / every + 1e-9) + 1) * every


def check_same_physics(scene, old, path, tables):
    """A restart must continue the same physics: the tables of the resolved scene `old` that
    wrote the checkpoint must equal the scene's, but for t_end and the name."""
    for table in tables:
        a = {k: v for k, v in old.get(table, {}).items() if k not in ("t_end", "name")}
        b = {k: v for k, v in scene.get(table, {}).items() if k not in ("t_end", "name")}
        if a != b:
            raise UserInputError(f"the checkpoint {path} was written by a different scene "
                                 f"([{table}] differs); restart with the scene that made it")
