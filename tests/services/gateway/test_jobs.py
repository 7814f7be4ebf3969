"""Background style jobs: queued, run, polled; one unfinished job per robot type; failures kept as errors."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor

import pytest

from services.gateway import jobs as jobs_module
from services.gateway.jobs import StyleJobs
from shared.contracts import store as st
from shared.errors import Conflict, InvalidInput, NotFound, Unavailable


def stored(version: int) -> st.StyleVersionMsg:
    return st.StyleVersionMsg.model_construct(robot_type="tugger", version=version)


def gated(
    result: Callable[[], st.StyleVersionMsg],
) -> tuple[threading.Event, threading.Event, Callable[[], st.StyleVersionMsg]]:
    """Work that reports when it starts and waits for ``release`` before it returns ``result()``."""
    started, release = threading.Event(), threading.Event()

    def work() -> st.StyleVersionMsg:
        started.set()
        release.wait(10)
        return result()

    return started, release, work


@pytest.fixture
def jobs() -> Iterator[StyleJobs]:
    registry = StyleJobs(running=1)
    yield registry
    registry.close()


def test_a_job_is_queued_runs_and_names_the_version_it_stored(jobs: StyleJobs) -> None:
    started, release, work = gated(lambda: stored(3))
    job = jobs.submit("tugger", "ann", 2, work)
    assert (job.status, job.version, job.drives, job.author) == ("queued", None, 2, "ann")
    assert started.wait(10)
    assert jobs.get(job.job_id).status == "running"
    assert jobs.get(job.job_id, wait_s=0.01).status == "running"  # waiting ends after wait_s when unfinished
    release.set()
    done = jobs.get(job.job_id, wait_s=10)
    assert (done.status, done.version, done.error) == ("done", 3, None)
    assert done.submitted_at <= (done.started_at or "") <= (done.finished_at or "")


def test_one_unfinished_job_per_robot_type_and_a_waiting_queue(jobs: StyleJobs) -> None:
    started, release, work = gated(lambda: stored(1))
    first = jobs.submit("tugger", "ann", 2, work)
    assert started.wait(10)
    with pytest.raises(Conflict, match=first.job_id):
        jobs.submit("tugger", "bob", 2, work)
    other = jobs.submit("forklift", "bob", 1, lambda: stored(1))  # waits for the one running slot
    assert jobs.get(other.job_id).status == "queued"
    release.set()
    assert jobs.get(other.job_id, wait_s=10).status == "done"
    assert jobs.get(first.job_id).status == "done"
    again = jobs.submit("tugger", "bob", 2, lambda: stored(2))  # finished: the type may learn again
    assert jobs.get(again.job_id, wait_s=10).version == 2
    assert [j.job_id for j in jobs.list()] == [again.job_id, other.job_id, first.job_id]  # newest first


def test_the_queue_is_bounded(jobs: StyleJobs, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(jobs_module, "QUEUED", 2)
    _, release, work = gated(lambda: stored(1))
    jobs.submit("a", "ann", 1, work)
    jobs.submit("b", "ann", 1, work)
    with pytest.raises(Unavailable, match="2 jobs unfinished"):
        jobs.submit("c", "ann", 1, work)
    release.set()


def test_a_failure_keeps_the_error_the_request_would_have_answered(jobs: StyleJobs) -> None:
    def bad_drive() -> st.StyleVersionMsg:
        raise InvalidInput("demonstrations[0].poses", "at least 2 poses", 1)

    def crash() -> st.StyleVersionMsg:
        raise RuntimeError("a bug")

    failed = jobs.get(jobs.submit("tugger", "ann", 1, bad_drive).job_id, wait_s=10)
    assert failed.status == "failed" and failed.version is None and failed.error is not None
    assert (failed.error.code, failed.error.field) == ("invalid_input", "demonstrations[0].poses")
    assert "at least 2 poses" in failed.error.message
    crashed = jobs.get(jobs.submit("tugger", "ann", 1, crash).job_id, wait_s=10)
    assert crashed.error is not None and crashed.error.code == "internal"
    assert "a bug" not in crashed.error.message  # the details stay in the log


def test_unknown_and_forgotten_jobs_are_not_found(jobs: StyleJobs, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(jobs_module, "KEPT", 2)
    with pytest.raises(NotFound, match="style job"):
        jobs.get("nope")
    ids = [jobs.submit(f"t{i}", "ann", 1, lambda: stored(1)).job_id for i in range(3)]
    for job_id in ids[1:]:
        jobs.get(job_id, wait_s=10)
    assert [j.job_id for j in jobs.list()] == ids[:0:-1]  # the oldest finished job is forgotten
    with pytest.raises(NotFound):
        jobs.get(ids[0])


def test_a_wait_given_the_status_known_ends_when_the_job_has_another(jobs: StyleJobs) -> None:
    first_started, first_release, first = gated(lambda: stored(1))
    second_started, second_release, second = gated(lambda: stored(2))
    jobs.submit("tugger", "ann", 1, first)
    assert first_started.wait(10)
    queued = jobs.submit("forklift", "ann", 1, second)  # waits for the one running slot
    with ThreadPoolExecutor(2) as pool:
        started = pool.submit(jobs.get, queued.job_id, 30, "queued")
        ended = pool.submit(jobs.get, queued.job_id, 30)  # without it: once it has ended
        first_release.set()
        assert started.result(timeout=10).status == "running"  # a page says "running" once it is
        assert second_started.wait(10) and not ended.done()
        second_release.set()
        assert ended.result(timeout=10).status == "done"


def test_a_gateway_that_stops_answers_every_wait_at_once(jobs: StyleJobs) -> None:
    started, release, work = gated(lambda: stored(1))
    job = jobs.submit("tugger", "ann", 1, work)
    assert started.wait(10)
    with ThreadPoolExecutor(2) as pool:
        waiting = pool.submit(jobs.get, job.job_id, 60)
        jobs.stop_waiting()  # before the server gives up on the request: it would answer 500 then
        assert waiting.result(timeout=10).status == "running"
        assert pool.submit(jobs.get, job.job_id, 60).result(timeout=10).status == "running"  # and later ones
    release.set()


def test_an_awaited_wait_ends_when_the_job_changes_and_holds_no_thread(jobs: StyleJobs) -> None:
    started, release, work = gated(lambda: stored(4))
    job = jobs.submit("tugger", "ann", 1, work)
    assert started.wait(10)

    async def follow() -> list[str]:
        threads = threading.active_count()
        waits = [asyncio.ensure_future(jobs.wait(job.job_id, 30)) for _ in range(500)]
        timed_out = await jobs.wait(job.job_id, 0.01)  # unfinished: it ends after wait_s
        assert timed_out.status == "running" and not any(w.done() for w in waits)
        assert threading.active_count() == threads  # 500 waits, not one thread more
        release.set()
        return [j.status for j in await asyncio.gather(*waits)]

    assert asyncio.run(follow()) == ["done"] * 500
    with pytest.raises(NotFound):
        asyncio.run(jobs.wait("nope", 1))


def test_an_awaited_wait_ends_when_the_gateway_stops(jobs: StyleJobs) -> None:
    started, release, work = gated(lambda: stored(1))
    job = jobs.submit("tugger", "ann", 1, work)
    assert started.wait(10)

    async def stop() -> str:
        waiting = asyncio.ensure_future(jobs.wait(job.job_id, 60, "running"))
        await asyncio.sleep(0)  # it is waiting now
        await asyncio.to_thread(jobs.stop_waiting)  # from another thread, as the server's shutdown does
        return (await asyncio.wait_for(waiting, 10)).status

    assert asyncio.run(stop()) == "running"
    release.set()
