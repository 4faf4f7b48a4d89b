"""The one exception type a user sees: bad input, explained in one sentence.

The command-line front ends print the message and exit with status 2; anything else that
escapes is a bug and keeps its traceback.
"""


class UserInputError(ValueError):
    """Input that cannot be used; str(err) is one sentence that says what to fix."""


class SimulationError(RuntimeError):
    """A run cannot go on (con2prim failure, a particle leaving the mesh, non-finite values);
    the message is one sentence and the last good state is checkpointed."""


class RunStopped(SimulationError):
    """SIGTERM or SIGINT during a run: the step in progress finished and was checkpointed
    (the command line exits with 128 + signum, as a shell does for a signal)."""

    def __init__(self, message, signum):
        super().__init__(message)
        self.signum = signum
