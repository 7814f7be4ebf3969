"""Server push: bus notices fanned out to every open ``GET /events`` stream (Server-Sent Events).

Zenoh callbacks run on Zenoh's threads; they only hand the decoded notice to each stream's
asyncio queue with ``call_soon_threadsafe``. A stream that falls behind by more than
``max_queue`` notices loses the oldest ones and gets a ``resync`` event telling the page to
fetch the current state again.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import AsyncIterator
from typing import Any

KEEPALIVE_S = 15.0


class EventHub:
    def __init__(self, max_queue: int = 256) -> None:
        self.max_queue = max_queue
        self._streams: set[tuple[asyncio.AbstractEventLoop, asyncio.Queue[tuple[str, Any]]]] = set()
        self._guard = threading.Lock()

    def __len__(self) -> int:
        return len(self._streams)

    def publish(self, kind: str, body: Any) -> None:
        """Thread-safe: queue ``(kind, body)`` on every open stream."""
        with self._guard:
            streams = list(self._streams)
        for loop, queue in streams:
            try:
                loop.call_soon_threadsafe(self._offer, queue, kind, body)
            except RuntimeError:  # the stream's loop closed meanwhile
                continue

    def _offer(self, queue: asyncio.Queue[tuple[str, Any]], kind: str, body: Any) -> None:
        if queue.full():
            while not queue.empty():
                queue.get_nowait()
            queue.put_nowait(("resync", {"reason": "events were dropped; fetch the current state"}))
        queue.put_nowait((kind, body))

    async def stream(self, hello: dict[str, Any]) -> AsyncIterator[str]:
        """One client's stream of SSE frames, starting with a ``hello`` event; ends when it disconnects."""
        queue: asyncio.Queue[tuple[str, Any]] = asyncio.Queue(self.max_queue + 1)
        entry = (asyncio.get_running_loop(), queue)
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
        finally:
            with self._guard:
                self._streams.discard(entry)


def frame(kind: str, body: Any) -> str:
    """One SSE frame: ``event: <kind>`` and the body as one line of JSON."""
    return f"event: {kind}\ndata: {json.dumps(body, separators=(',', ':'))}\n\n"
