"""The one error hierarchy of prefleet.

Core code raises these; service edges translate them (HTTP status, Zenoh ``reply_err``,
CLI exit code). Every error names *what* was wrong (``field``) and *what was expected*.
"""

from __future__ import annotations


class PrefleetError(Exception):
    """Base of every error prefleet raises on purpose."""

    code = "prefleet_error"

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class InvalidInput(PrefleetError):
    """A value given to prefleet is not of the expected form.

    Parameters
    ----------
    field:
        Dotted path of the offending value, e.g. ``features[3].properties.max_speed``.
    expected:
        What would have been accepted.
    got:
        Optional short rendering of what was received.
    """

    code = "invalid_input"

    def __init__(self, field: str, expected: str, got: object = None) -> None:
        detail = f"{field}: expected {expected}"
        if got is not None:
            detail += f", got {got!r}"
        super().__init__(detail)
        self.field = field
        self.expected = expected
        self.got = got


class FormatError(InvalidInput):
    """A file could not be read: names the file, the field or line, and what was expected."""

    code = "format_error"

    def __init__(self, path: str, location: str, expected: str, got: object = None) -> None:
        super().__init__(f"{path}:{location}", expected, got)
        self.path = path
        self.location = location


class NotFound(PrefleetError):
    """A named thing (map, spec version, task, state) does not exist."""

    code = "not_found"

    def __init__(self, kind: str, key: object) -> None:
        super().__init__(f"{kind} {key!r} not found")
        self.kind = kind
        self.key = key


class AlreadyExists(PrefleetError):
    """A thing with this identity exists already."""

    code = "already_exists"

    def __init__(self, kind: str, key: object) -> None:
        super().__init__(f"{kind} {key!r} already exists")
        self.kind = kind
        self.key = key


class PlanningError(PrefleetError):
    """A planning request cannot be answered (start blocked, goal unreachable)."""

    code = "planning_error"


class Unavailable(PrefleetError):
    """A service or the bus did not answer in time; the caller may retry."""

    code = "unavailable"

    def __init__(self, what: str, retry_after_s: float = 1.0) -> None:
        super().__init__(f"{what} is unavailable; retry in {retry_after_s:g} s")
        self.retry_after_s = retry_after_s


class Conflict(PrefleetError):
    """The request contradicts the current state (a stale base version, a reused key)."""

    code = "conflict"
