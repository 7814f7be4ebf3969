"""How a session ends for good: accepted (its revision written as a spec version) or closed by a
user without accepting it. Either way it takes no more answers and releases the robots it names
(:attr:`~shared.learning.state.SessionState.holds_robots`); a session whose queries ran out is
only *done*, and still holds them until it is accepted or closed.
"""

from __future__ import annotations

from dataclasses import replace

from shared.contracts.learner import Acceptance, Closure
from shared.errors import Conflict, InvalidInput
from shared.learning.state import SessionState


def ended(state: SessionState) -> str | None:
    """How the session ended for good, when it was accepted or closed: by whom, when, and the
    version written or the reason given (None for an open or done session)."""
    a, c = state.accepted, state.closure
    if a is not None:
        return f"accepted as {state.config.spec_id} version {a.version} by {a.by} at {a.at}"
    if c is not None:
        return f"closed by {c.by} at {c.at}" + (f": {c.reason}" if c.reason else "")
    return None


def refuse_if_ended(state: SessionState, what: str) -> None:
    """Raise the :class:`Conflict` of ``what`` (``answers``, ``modifications``...) for a session
    that was accepted or closed, naming its state; nothing for an open or done one."""
    why = ended(state)
    if why is not None:
        raise Conflict(f"session {state.config.session_id} is {state.lifecycle} ({why}): it takes no more {what}")


def mark_accepted(state: SessionState, acceptance: Acceptance) -> SessionState:
    """The session accepted (its revision written as ``acceptance.version``): it ends, if its
    queries had not, takes no more answers and releases its robots.

    Raises
    ------
    Conflict
        The session was accepted or closed already.
    """
    refuse_if_ended(state, "accepts")
    reason = (
        state.ended_because or f"accepted as {state.config.spec_id} version {acceptance.version} by {acceptance.by}"
    )
    return replace(state, ended_because=reason, pending=None, accepted=acceptance)


def mark_closed(state: SessionState, closure: Closure) -> SessionState:
    """The session closed by a user without accepting it: it takes no more answers and releases
    its robots (``ended_because`` keeps why its queries ended, if they had).

    Raises
    ------
    Conflict
        The session was accepted or closed already.
    """
    refuse_if_ended(state, "closing")
    reason = state.ended_because or f"closed by {closure.by}" + (f": {closure.reason}" if closure.reason else "")
    return replace(state, ended_because=reason, pending=None, closure=closure)


def mark_released(state: SessionState) -> SessionState:
    """The release of an accepted or closed session's robots was sent (logged as ``released``).

    Raises
    ------
    InvalidInput
        Naming ``released``: the session holds its robots still (it was neither accepted nor closed).
    """
    if state.holds_robots:
        raise InvalidInput("released", "an event after the session's 'accepted' or 'close' event", "before either")
    return replace(state, released=True)
