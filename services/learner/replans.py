"""The learner's re-plans of the fleet's robots, retried while no planner (or the store) answers.

A re-plan runs after a spec version's announcement, and a catch-up (:meth:`FleetOrder.catch_up`:
the versions the learner missed) on start and whenever its router is back after a loss. One
that fails because nobody answers (:class:`~shared.errors.Unavailable`) is tried again after
``first_s``, then twice as long each time up to ``cap_s``, until it goes through or a newer
version's re-plan has sent the spec's robots paths already (it supersedes the waiting one). An
outage is logged once when it starts and once when it ends, never once per try; the gauge
``prefleet_learner_replans_waiting`` counts the re-plans waiting meanwhile.
"""

from __future__ import annotations

import logging
import threading

from prometheus_client import CollectorRegistry, Gauge

from shared.errors import Unavailable
from shared.sessions.order import FleetOrder

log = logging.getLogger(__name__)
FIRST_S = 1.0  # the first retry of a re-plan nobody answered
CAP_S = 30.0  # the longest wait between two tries
CATCH_UP = ""  # the key of the catch-up among the specs' re-plans


def what(key: str, version: int) -> str:
    return "catching up on missed spec versions" if key == CATCH_UP else f"re-planning spec {key} version {version}"


class Replans:
    """Re-plans and catch-ups of one learner, each retried with bounded backoff until ``stop``."""

    def __init__(
        self,
        order: FleetOrder,
        stop: threading.Event,
        registry: CollectorRegistry | None = None,
        *,
        first_s: float = FIRST_S,
        cap_s: float = CAP_S,
    ) -> None:
        self.order, self.stop, self.first_s, self.cap_s = order, stop, first_s, cap_s
        self._waiting: dict[str, int] = {}  # key (a spec id, or CATCH_UP) to the version waiting (0: latest)
        self._guard = threading.Lock()
        self.threads: dict[str, threading.Thread] = {}  # the retries started, by key (tests join them)
        self._gauge = (
            Gauge("prefleet_learner_replans_waiting", "Re-plans of robots waiting for a planner", registry=registry)
            if registry is not None
            else None
        )
        if self._gauge is not None:
            self._gauge.set(0)

    @property
    def waiting(self) -> dict[str, int]:
        """The re-plans waiting for a retry: spec id (``""``: the catch-up) to its version."""
        with self._guard:
            return dict(self._waiting)

    def announced(self, spec_id: str, version: int) -> None:
        """Re-plan ``spec_id``'s robots on ``version`` (a thread of its own: call from a callback)."""
        threading.Thread(target=self.run, args=(spec_id, version), name=f"replan-{spec_id}", daemon=True).start()

    def catch_up(self) -> None:
        """Re-plan the robots on versions the learner missed (a thread of its own)."""
        threading.Thread(target=self.run, args=(CATCH_UP, 0), name="catch-up", daemon=True).start()

    def _attempt(self, key: str, version: int) -> None:
        if key == CATCH_UP:
            self.order.catch_up()
        else:
            self.order.replan(key, version)

    def run(self, key: str, version: int) -> bool:
        """One try now; if nobody answered, the re-plan waits for retries (True: it went through)."""
        try:
            self._attempt(key, version)
            return True
        except Unavailable as exc:
            with self._guard:
                retrying = key in self._waiting
                self._waiting[key] = max(version, self._waiting.get(key, 0))
                self._count()
            if not retrying:
                log.warning(
                    "%s: %s; trying again, at most %g s apart, until it answers",
                    what(key, version),
                    exc.message,
                    self.cap_s,
                )
                retry = self.threads[key] = threading.Thread(target=self._retry, args=(key,), daemon=True)
                retry.start()
        except Exception:
            log.exception("%s failed", what(key, version))
        return False

    def _count(self) -> None:
        if self._gauge is not None:
            self._gauge.set(len(self._waiting))

    def _retry(self, key: str) -> None:
        delay, tries = self.first_s, 1
        while not self.stop.wait(delay):
            with self._guard:
                version = self._waiting[key]
                if key != CATCH_UP and self.order.newest(key) > version:  # a newer version went out
                    log.info("%s: superseded by version %d, sent meanwhile", what(key, version), self.order.newest(key))
                    del self._waiting[key]
                    self._count()
                    return
            tries += 1
            try:
                self._attempt(key, version)
            except Unavailable as exc:
                log.debug("%s: try %d: %s", what(key, version), tries, exc.message)
                delay = min(self.cap_s, delay * 2)
                continue
            except Exception:  # not an outage: given up, as a first try that fails so
                log.exception("%s failed", what(key, version))
                with self._guard:
                    del self._waiting[key]
                    self._count()
                return
            with self._guard:
                if self._waiting[key] != version:  # a newer one waits meanwhile: at once
                    delay = 0.0
                    continue
                del self._waiting[key]
                self._count()
            log.info("%s went through after %d tries", what(key, version), tries)
            return
