"""Optional extras (pyproject.toml): the core pipeline runs without them, and a command that
needs one says in one sentence which extra to install."""

import importlib

from stages.errors import UserInputError


def need(module, extra, what):
    """The imported module, or one sentence naming the extra that brings it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise UserInputError(f"{what} needs the package {module.split('.')[0]}, which the "
                             f"optional extra '{extra}' installs: pip install -e '.[{extra}]'"
                             ) from None
