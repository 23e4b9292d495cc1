"""Errors that carry a one-line, user-facing message.

Every error the CLI reports as "bad input" (exit code 2) derives from :class:`WormoptError`;
anything else is a bug and keeps its traceback.
"""


class WormoptError(Exception):
    """A problem the user can fix: bad override, non-physical parameter, infeasible constraint."""


class ConfigError(WormoptError):
    """An override, key, value or preset that cannot be composed or validated."""


class PhysicsError(WormoptError):
    """Parameters or a time step for which the model has no physical solution."""
