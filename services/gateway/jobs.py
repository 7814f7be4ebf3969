"""Style learning as background jobs: a request is checked at once, learned later and polled.

Learning a driving style takes minutes on a real map (thesis 8.2.5: the estimate and the MKSCS),
longer than a client should hold a connection. ``POST .../style/demonstrations?background=true``
checks the request, queues it here and answers 202 with the job; ``GET /style-jobs/{id}`` tells
its state (``queued`` -> ``running`` -> ``done`` with the stored style version, or ``failed``
with the error the synchronous request would have answered), and ``?wait_s=`` waits for it to
end (with ``&status=queued``, to start). At most ``limits.style_jobs`` jobs run at once
(each occupies a planner worker for its whole length), one job per robot type is unfinished at
a time (the next would only conflict with its base version), and at most :data:`QUEUED` wait.
Jobs live in the gateway's memory: the newest :data:`KEPT` finished ones are kept, and a gateway
restart forgets them (the styles they stored stay in spec_store), and its workers stop learning
them (the token each request holds, :func:`shared.keys.style_job`, is gone). A gateway that stops answers
every wait at once with the job as it is (:meth:`StyleJobs.stop_waiting`), before its server
gives up on open requests. Every role may wait (any number of pages follow a job), so a request's
wait holds no worker thread of the gateway (:meth:`StyleJobs.wait` is awaited on the event loop):
waits on a long job would otherwise take every thread and stall every other route.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import secrets
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from typing import Literal

from pydantic import BaseModel, Field

from shared.contracts import store as st
from shared.errors import Conflict, NotFound, PrefleetError, Unavailable

log = logging.getLogger(__name__)
QUEUED = 20  # unfinished jobs at most (running and waiting)
KEPT = 100  # finished jobs kept for polling
Status = Literal["queued", "running", "done", "failed"]


class JobError(BaseModel):
    code: str
    message: str
    field: str | None = None


class StyleJob(BaseModel):
    """One background style learning job, as ``GET /style-jobs/{job_id}`` shows it."""

    job_id: str
    robot_type: str
    author: str
    drives: int = Field(description="demonstrations uploaded")
    status: Status
    submitted_at: str
    started_at: str | None = None
    finished_at: str | None = None
    version: int | None = Field(default=None, description="the style version stored, once done")
    error: JobError | None = Field(default=None, description="why it failed: the synchronous request's error")


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


class StyleJobs:
    """The gateway's style learning jobs: a bounded queue on ``running`` threads."""

    def __init__(self, running: int) -> None:
        self._pool = ThreadPoolExecutor(max_workers=running, thread_name_prefix="style-job")
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)  # a job changed state, or waiting stopped
        self._jobs: dict[str, StyleJob] = {}
        self._stopping = False
        self._waiters: set[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = set()  # awaiting a change

    def submit(self, robot_type: str, author: str, drives: int, work: Callable[[], st.StyleVersionMsg]) -> StyleJob:
        """Queue ``work`` (learn and store one style); refused while the robot type has a job unfinished."""
        with self._lock:
            unfinished = [j for j in self._jobs.values() if j.status in ("queued", "running")]
            for j in unfinished:
                if j.robot_type == robot_type:
                    busy = f"robot type {robot_type} is already learning a style in job {j.job_id}"
                    raise Conflict(f"{busy} ({j.status})")
            if len(unfinished) >= QUEUED:
                raise Unavailable(f"style learning ({len(unfinished)} jobs unfinished)", retry_after_s=60.0)
            job = StyleJob(
                job_id=secrets.token_hex(8),
                robot_type=robot_type,
                author=author,
                drives=drives,
                status="queued",
                submitted_at=_now(),
            )
            self._jobs[job.job_id] = job
        self._pool.submit(self._run, job.job_id, work)
        return job

    def _update(self, job_id: str, **changes: object) -> None:
        with self._changed:
            self._jobs[job_id] = self._jobs[job_id].model_copy(update=changes)
            self._notify()

    def _notify(self) -> None:
        """Wake every wait, threads and coroutines (with the lock held): something changed."""
        self._changed.notify_all()
        for loop, woken in self._waiters:
            with contextlib.suppress(RuntimeError):  # its loop was closed: nobody waits there any more
                loop.call_soon_threadsafe(woken.set)

    def _waited(self, job_id: str, known: Status | None) -> bool:
        """Whether a wait on ``job_id`` ends now (with the lock held): module docstring, :meth:`get`."""
        now = self._jobs.get(job_id)
        if self._stopping or now is None:
            return True
        return now.status != known if known is not None else now.status in ("done", "failed")

    def _run(self, job_id: str, work: Callable[[], st.StyleVersionMsg]) -> None:
        self._update(job_id, status="running", started_at=_now())
        try:
            stored = work()
        except PrefleetError as exc:
            failure = JobError(code=exc.code, message=exc.message, field=getattr(exc, "field", None))
            self._update(job_id, status="failed", finished_at=_now(), error=failure)
        except Exception:
            log.exception("style job %s failed", job_id)
            failure = JobError(code="internal", message="the job failed; the gateway's log says why")
            self._update(job_id, status="failed", finished_at=_now(), error=failure)
        else:
            self._update(job_id, status="done", finished_at=_now(), version=stored.version)
        self._forget_old()

    def _forget_old(self) -> None:
        with self._changed:
            done = [j.job_id for j in self._jobs.values() if j.status in ("done", "failed")]
            for job_id in done[: max(0, len(done) - KEPT)]:  # dicts keep submission order: oldest first
                del self._jobs[job_id]
            self._notify()

    def get(self, job_id: str, wait_s: float = 0.0, known: Status | None = None) -> StyleJob:
        """The job; with ``wait_s`` > 0, once it has ended (or, given the status ``known`` to the
        caller, once it has another: a queued job has started), waiting stops (:meth:`stop_waiting`)
        or ``wait_s`` seconds have passed, whichever is first; the calling thread waits (a request
        waits with :meth:`wait`)."""
        with self._changed:
            if job_id not in self._jobs:
                raise NotFound("style job", job_id)
            if wait_s > 0:
                self._changed.wait_for(lambda: self._waited(job_id, known), wait_s)
            job = self._jobs.get(job_id)
        if job is None:  # forgotten while waiting
            raise NotFound("style job", job_id)
        return job

    async def wait(self, job_id: str, wait_s: float = 0.0, known: Status | None = None) -> StyleJob:
        """:meth:`get` awaited on the running event loop: the wait holds no thread."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + wait_s
        while True:
            woken = asyncio.Event()
            with self._lock:
                job = self._jobs.get(job_id)
                if job is None:  # unknown, or forgotten while waiting
                    raise NotFound("style job", job_id)
                left = deadline - loop.time()
                if left <= 0 or self._waited(job_id, known):
                    return job
                waiter = (loop, woken)
                self._waiters.add(waiter)
            try:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(woken.wait(), left)
            finally:
                with self._lock:
                    self._waiters.discard(waiter)

    def list(self) -> list[StyleJob]:
        """Every job kept, newest first."""
        with self._lock:
            return list(reversed(self._jobs.values()))

    def stop_waiting(self) -> None:
        """Answer every wait now and every later one at once: the gateway is stopping, and a request
        still waiting when its server gives up on it would be answered with an internal error."""
        with self._changed:
            self._stopping = True
            self._notify()

    def close(self) -> None:
        """Stop taking jobs and waiting; queued ones are dropped, running ones end with the process."""
        self.stop_waiting()
        self._pool.shutdown(wait=False, cancel_futures=True)
