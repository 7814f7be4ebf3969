"""Settled sessions: those over for good, kept as their summaries instead of folded in memory.

A session is over for good once it is accepted or closed and the release of the robots it names,
if any, was sent (:attr:`~shared.learning.state.SessionState.releasing` is False). Its log then
ends with its summary (a ``settled`` event, :class:`~shared.contracts.log.SettledEvent`); a
replay keeps only that summary, the session is folded from its log when it is first asked for,
and goes back to its summary once :data:`SETTLED_KEEP` other settled sessions were asked for
since. So a learner's start and memory grow with the sessions still open, not with the site's
whole history.
"""

from __future__ import annotations

import bisect
import logging
from collections import OrderedDict
from typing import TYPE_CHECKING

from shared.contracts.base import decode
from shared.contracts.learner import SessionSummary
from shared.contracts.log import SETTLED, SettledEvent
from shared.errors import PrefleetError
from shared.learning import session as ls
from shared.sessions.views import session_summary

if TYPE_CHECKING:
    from shared.sessions.service import Runtime, SessionService

log = logging.getLogger(__name__)

SETTLED_KEEP = 64
"""Settled sessions kept folded after they were asked for (their reports, revisions, views); the
one asked for longest ago goes back to its summary when another is folded."""


class SettledSessions:
    """The settled sessions of one :class:`SessionService` (under its ``_guard``)."""

    def __init__(self, service: SessionService) -> None:
        self.s = service
        self.dormant: dict[str, SessionSummary] = {}  # the settled sessions not folded: their summaries
        self.woken: OrderedDict[str, None] = OrderedDict()  # the settled sessions folded, least recent first

    def find(self, session_id: str) -> Runtime | None:
        """The session, folded from its log if it is settled and was not folded (None: no such session).

        Raises
        ------
        PrefleetError
            The settled session's log cannot be folded (or the store does not answer).
        """
        s = self.s
        with s._guard:
            rt = s._sessions.get(session_id)
            if rt is not None and session_id in self.woken:
                self.woken.move_to_end(session_id)
            if rt is not None or session_id not in self.dormant:
                return rt
        try:
            state = ls.replay(ls.parse_event(kind, body) for kind, body in s.events.read(session_id))
            woken = s._settled_runtime(state)
        except PrefleetError as exc:
            log.error("session %s: its log cannot be folded: %s", session_id, exc.message)
            raise
        with s._guard:
            rt = s._sessions.get(session_id)
            if rt is None:  # not folded by another request meanwhile
                rt = s._sessions[session_id] = woken
                self.dormant.pop(session_id, None)
                self._keep(session_id)
            return rt

    def taken(self, session_id: str) -> bool:
        """Whether a settled session has this id (under ``_guard``)."""
        return session_id in self.dormant

    def _keep(self, session_id: str) -> None:
        """Count a settled session as folded (under ``_guard``); the least recently asked for beyond
        :data:`SETTLED_KEEP` goes back to its summary."""
        self.woken[session_id] = None
        self.woken.move_to_end(session_id)
        while len(self.woken) > SETTLED_KEEP:
            old, _ = self.woken.popitem(last=False)
            rt = self.s._sessions.pop(old, None)
            if rt is not None:
                self.dormant[old] = session_summary(rt.state)

    def settle(self, rt: Runtime) -> bool:
        """Log the summary of a session over for good, under its lock; returns whether it is
        settled. A store that does not answer leaves it unsettled: the next replay settles it."""
        state = rt.state
        if rt.settled:
            return True
        if state.holds_robots or state.releasing:
            return False
        sid = state.config.session_id
        try:
            self.s._append(sid, SETTLED, SETTLED, SettledEvent(summary=session_summary(state)))
        except PrefleetError as exc:
            log.warning("session %s is over; its summary waits for the next start: %s", sid, exc.message)
            return False
        rt.settled = True
        with self.s._guard:
            if self.s._sessions.get(sid) is rt:
                self._keep(sid)
        return True

    def admit(self, session_id: str, body: bytes) -> bool:
        """Take back a settled session from the summary its log ends with (False: the summary cannot
        be read, and the log is to be folded instead)."""
        try:
            summary = decode(body, SettledEvent).summary
        except PrefleetError as exc:
            log.warning("session %s: its summary cannot be read (%s); folding its log", session_id, exc.message)
            return False
        with self.s._guard:
            self.dormant[session_id] = summary
        return True

    def retire(self, rt: Runtime) -> int:
        """Settle a session just replayed if it is over for good, and keep only its summary (as the
        next start will); returns 1 if it was settled now."""
        if rt.settled or not self.settle(rt):
            return 0
        sid = rt.state.config.session_id
        with self.s._guard:
            self.woken.pop(sid, None)
            self.s._sessions.pop(sid, None)
            self.dormant[sid] = session_summary(rt.state)
        return 1

    def listing(self, after: str | None, limit: int | None) -> list[SessionSummary]:
        """Summaries in session id order: after the id ``after`` (None: from the first), at most
        ``limit`` (None: every one); a settled session's from its summary."""
        with self.s._guard:
            live, dormant = dict(self.s._sessions), dict(self.dormant)
        ids = sorted([*live, *dormant])
        ids = ids[bisect.bisect_right(ids, after) :] if after is not None else ids
        ids = ids[:limit] if limit is not None else ids
        return [dormant[sid] if sid in dormant else session_summary(live[sid].state) for sid in ids]
