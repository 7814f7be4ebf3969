"""Server push: bus notices fanned out to every open ``GET /events`` stream (Server-Sent Events).

Zenoh callbacks run on Zenoh's threads; they only hand the decoded notice to each stream's
asyncio queue with ``call_soon_threadsafe``. A stream that falls behind by more than
``max_queue`` notices loses the oldest ones and gets a ``resync`` event telling the page to
fetch the current state again. A stream is its token's: when the gateway's token file is
reloaded (:meth:`EventHub.recheck`), a stream whose token was removed or given another role gets
a ``revoked`` event and ends, so what it was allowed to see stops at once; the page connects
again and is refused, or greeted with its new role.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from typing import Any

from services.gateway.config import Principal

KEEPALIVE_S = 15.0
REVOKED = "revoked"


@dataclass(eq=False)
class _Stream:
    loop: asyncio.AbstractEventLoop
    queue: asyncio.Queue[tuple[str, Any]]
    token: str
    principal: Principal
    ended: bool = field(default=False)


class EventHub:
    def __init__(self, max_queue: int = 256) -> None:
        self.max_queue = max_queue
        self._streams: set[_Stream] = set()
        self._guard = threading.Lock()

    def __len__(self) -> int:
        return len(self._streams)

    def publish(self, kind: str, body: Any) -> None:
        """Thread-safe: queue ``(kind, body)`` on every open stream."""
        with self._guard:
            streams = list(self._streams)
        for st in streams:
            try:
                st.loop.call_soon_threadsafe(self._offer, st.queue, kind, body)
            except RuntimeError:  # the stream's loop closed meanwhile
                continue

    def recheck(self, lookup: Callable[[str], Principal | None]) -> int:
        """Thread-safe: end every stream whose token ``lookup`` no longer gives its principal (the
        token file was reloaded), with a ``revoked`` event saying why; the count of streams ended."""
        with self._guard:
            gone = [st for st in self._streams if not st.ended and lookup(st.token) != st.principal]
            for st in gone:
                st.ended = True
        for st in gone:
            now = lookup(st.token)
            why = "the token is no longer accepted" if now is None else f"the token's role is now {now.role}"
            body = {"reason": f"the gateway's tokens were reloaded: {why}; connect again"}
            try:
                st.loop.call_soon_threadsafe(self._offer, st.queue, REVOKED, body)
            except RuntimeError:
                continue
        return len(gone)

    def _offer(self, queue: asyncio.Queue[tuple[str, Any]], kind: str, body: Any) -> None:
        if kind == REVOKED:  # the last word, whatever is queued
            while not queue.empty():
                queue.get_nowait()
        elif queue.full():
            while not queue.empty():
                queue.get_nowait()
            queue.put_nowait(("resync", {"reason": "events were dropped; fetch the current state"}))
        queue.put_nowait((kind, body))

    async def stream(self, hello: dict[str, Any], token: str, principal: Principal) -> AsyncIterator[str]:
        """One client's stream of SSE frames, starting with a ``hello`` event; ends when it
        disconnects, or after a ``revoked`` event once its token no longer gives ``principal``."""
        queue: asyncio.Queue[tuple[str, Any]] = asyncio.Queue(self.max_queue + 1)
        entry = _Stream(asyncio.get_running_loop(), queue, token, principal)
        with self._guard:
            self._streams.add(entry)
        try:
            yield frame("hello", hello)
            while True:
                try:
                    kind, body = await asyncio.wait_for(queue.get(), KEEPALIVE_S)
                except TimeoutError:
                    yield ": keep-alive\n\n"
                    continue
                yield frame(kind, body)
                if kind == REVOKED:
                    return
        finally:
            with self._guard:
                self._streams.discard(entry)


def frame(kind: str, body: Any) -> str:
    """One SSE frame: ``event: <kind>`` and the body as one line of JSON."""
    return f"event: {kind}\ndata: {json.dumps(body, separators=(',', ':'))}\n\n"
