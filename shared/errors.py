"""The one error hierarchy of prefleet.

Core code raises these; service edges translate them (HTTP status, Zenoh ``reply_err``,
CLI exit code). Every error names *what* was wrong (``field``) and *what was expected*.

An error crosses the bus as its ``code``, its ``message`` and its :meth:`details`; the other
side rebuilds the same class with :func:`rebuild`, so the message is never formatted twice.
A ``got`` value is kept as a short excerpt (:func:`excerpt`): raw input never travels whole.
"""

from __future__ import annotations

import reprlib
from typing import Any, ClassVar, Self

EXCERPT_CHARS = 60
_REPR = reprlib.Repr()  # bounded: a huge or deeply nested value is never rendered whole
for _name in ("maxlist", "maxtuple", "maxdict", "maxset", "maxfrozenset", "maxdeque", "maxarray"):
    setattr(_REPR, _name, 6)
_REPR.maxlevel, _REPR.maxstring, _REPR.maxlong, _REPR.maxother = 3, 2 * EXCERPT_CHARS, 40, 2 * EXCERPT_CHARS


class Excerpt(str):
    """A value already rendered by :func:`excerpt` (not rendered again)."""

    __slots__ = ()


def excerpt(value: object) -> Excerpt:
    """``repr(value)``, cut to :data:`EXCERPT_CHARS` characters with an ellipsis.

    The rendering itself is bounded (:mod:`reprlib`: a few items per level, three levels), so
    that an excerpt of a huge value costs no more than one of a small value.
    """
    if isinstance(value, Excerpt):
        return value
    try:
        text = _REPR.repr(value)
    except Exception:  # a value whose repr fails is still reported
        text = f"<{type(value).__name__}>"
    text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return Excerpt(text if len(text) <= EXCERPT_CHARS else text[: EXCERPT_CHARS - 1] + "…")


class PrefleetError(Exception):
    """Base of every error prefleet raises on purpose."""

    code: ClassVar[str] = "prefleet_error"
    _details: ClassVar[tuple[str, ...]] = ()

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def details(self) -> dict[str, Any]:
        """The structured parts of the error (field, expected, got, kind, key, ...)."""
        return {name: getattr(self, name, None) for name in self._details}

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its class, message and details (its ``__init__`` takes the details, not the
        message), so an error raised in a worker process reaches the caller as itself."""
        return (_rebuilt, (type(self), self.message, self.details()))

    @classmethod
    def rebuild(cls, message: str, details: dict[str, Any]) -> Self:
        """The same error from its message and details, without formatting the message again."""
        err = cls.__new__(cls)
        Exception.__init__(err, message)
        err.message = message
        for name in cls._details:
            value = details.get(name)
            setattr(err, name, Excerpt(value) if name == "got" and isinstance(value, str) else value)
        return err


def _rebuilt(cls: type[PrefleetError], message: str, details: dict[str, Any]) -> PrefleetError:
    """Unpickle a :class:`PrefleetError` (:meth:`PrefleetError.__reduce__`)."""
    return cls.rebuild(message, details)


class InvalidInput(PrefleetError):
    """A value given to prefleet is not of the expected form.

    Parameters
    ----------
    field:
        Dotted path of the offending value, e.g. ``features[3].properties.max_speed``.
    expected:
        What would have been accepted.
    got:
        Optional rendering of what was received (kept as a short excerpt).
    """

    code = "invalid_input"
    _details: ClassVar[tuple[str, ...]] = ("field", "expected", "got")

    def __init__(self, field: str, expected: str, got: object = None) -> None:
        shown = None if got is None else excerpt(got)
        detail = f"{field}: expected {expected}"
        if shown is not None:
            detail += f", got {shown}"
        super().__init__(detail)
        self.field: str | None = field
        self.expected: str | None = expected
        self.got: str | None = shown


class TooLarge(InvalidInput):
    """A value is larger than prefleet accepts (a body, a file, a map, a count): HTTP 413."""

    code = "too_large"


class FormatError(InvalidInput):
    """A file could not be read: names the file, the field or line, and what was expected."""

    code = "format_error"
    _details = ("field", "expected", "got", "path", "location")

    def __init__(self, path: str, location: str, expected: str, got: object = None) -> None:
        super().__init__(f"{path}:{location}", expected, got)
        self.path: str | None = path
        self.location: str | None = location


class NotFound(PrefleetError):
    """A named thing (map, spec version, task, state) does not exist.

    ``field`` names where the request named it (``assignments[2].spec_id``), when an edge that
    knows the request sets it.
    """

    code = "not_found"
    _details = ("kind", "key", "field")

    def __init__(self, kind: str, key: object, field: str | None = None) -> None:
        super().__init__(f"{kind} {excerpt(key)} not found")
        self.kind: str | None = kind
        self.key: str | None = str(key)
        self.field: str | None = field


class AlreadyExists(PrefleetError):
    """A thing with this identity exists already."""

    code = "already_exists"
    _details = ("kind", "key")

    def __init__(self, kind: str, key: object) -> None:
        super().__init__(f"{kind} {excerpt(key)} already exists")
        self.kind: str | None = kind
        self.key: str | None = str(key)


class PlanningError(PrefleetError):
    """A planning request cannot be answered (start blocked, goal unreachable).

    ``task_id`` and ``end`` (``start`` or ``goal``) say which task and which of its ends, when one
    is to blame; an edge that knows the request names the field (``tasks[2].start``) in ``field``.
    """

    code = "planning_error"
    _details = ("task_id", "end", "field")

    def __init__(self, message: str, *, task_id: str | None = None, end: str | None = None) -> None:
        super().__init__(message)
        self.task_id: str | None = task_id
        self.end: str | None = end
        self.field: str | None = None


class Unavailable(PrefleetError):
    """A service or the bus did not answer in time; the caller may retry."""

    code = "unavailable"
    _details: ClassVar[tuple[str, ...]] = ("retry_after_s",)

    def __init__(self, what: str, retry_after_s: float = 1.0) -> None:
        super().__init__(f"{what} is unavailable; retry in {retry_after_s:g} s")
        self.retry_after_s: float | None = retry_after_s


class BadReply(Unavailable):
    """A service answered, but its reply could not be read: not one msgpack document, or not of the
    operation's reply form (garbled on the way, a service of another version). The caller may
    retry, as when the service did not answer; ``field``, ``expected`` and ``got`` say what of the
    reply was wrong. It crosses the bus as ``unavailable``.

    Parameters
    ----------
    source:
        Who sent the reply and to which operation, e.g. ``planner worker w1 (constraints)``.
    problem:
        What the reply's decoding found (the payload's envelope or a field of the reply).
    """

    _details: ClassVar[tuple[str, ...]] = ("retry_after_s", "field", "expected", "got")

    def __init__(self, source: str, problem: InvalidInput, retry_after_s: float = 1.0) -> None:
        PrefleetError.__init__(
            self, f"the reply of {source} could not be read ({problem.message}); retry in {retry_after_s:g} s"
        )
        self.retry_after_s = retry_after_s
        self.field: str | None = problem.field
        self.expected: str | None = problem.expected
        self.got: str | None = problem.got


class Conflict(PrefleetError):
    """The request contradicts the current state (a stale base version, a reused key); ``field``
    names the request's value that does (``base_version``), where one does."""

    code = "conflict"
    _details = ("field",)

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field: str | None = field


class Forbidden(PrefleetError):
    """The caller's role may not do this."""

    code = "forbidden"
    _details = ("role", "action")

    def __init__(self, role: str, action: str, allowed: tuple[str, ...]) -> None:
        super().__init__(f"role {role} may not {action}; allowed: {', '.join(allowed)}")
        self.role: str | None = role
        self.action: str | None = action


class Cancelled(PrefleetError):
    """Work was stopped before its end because whoever asked for it is gone (a style job whose
    gateway stopped); nobody waits for its answer, so nothing of it is kept."""

    code = "cancelled"

    def __init__(self, what: str, why: str) -> None:
        super().__init__(f"{what} was cancelled: {why}")


class Internal(PrefleetError):
    """A failure prefleet did not anticipate; the details stay in the log of the service."""

    code = "internal"


ERRORS: dict[str, type[PrefleetError]] = {
    e.code: e
    for e in (
        InvalidInput,
        TooLarge,
        FormatError,
        NotFound,
        AlreadyExists,
        PlanningError,
        Unavailable,
        Conflict,
        Forbidden,
        Cancelled,
        Internal,
    )
}


def rebuild(code: str, message: str, details: dict[str, Any]) -> PrefleetError:
    """The error of ``code`` as the sender raised it (unknown codes become :class:`Internal`)."""
    return ERRORS.get(code, Internal).rebuild(message, details)
