"""A session's robots and its end: which robots each session holds, accepting a session and closing it.

A session holds the robots it names from its creation until it is accepted or closed
(:attr:`~shared.learning.state.SessionState.holds_robots`), done or not: no other session may name
them meanwhile, a fleet document may put them only on their session task, and nothing but the
session sends them a path (a new spec version, a new fleet document or another session's accept
skips them and says so, else the session's answers and the fleet would send them paths in turn).
Fleet paths are sent under :meth:`SessionLifecycle.sending`, so a session taking a robot and a
fleet path for it never cross. Accepting writes the revision as a new spec version, sends every
affected robot its previewed path and releases the session's robots; closing releases them too.
The release puts a robot the fleet document assigns on its fleet task under its spec's latest
version; the others keep the accepted path of their session task (accepted) or are told to stop
(closed), the reason naming the session. A robot that something else moved since (its last path
is not the session's) is left alone. Both ends are logged events, so a restarted learner rebuilds
them (:func:`~shared.learning.lifecycle.mark_accepted`, ``mark_closed``), and so is the release
once it was sent and stored (``released``): a learner stopped between the end and the release
sends the release when it starts again (:meth:`SessionLifecycle.resume`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import TYPE_CHECKING, NamedTuple

from shared.contracts.learner import Acceptance, Closure, SessionView
from shared.contracts.log import AcceptedEvent, CloseEvent, ReleasedEvent
from shared.contracts.revision import AcceptPreview
from shared.contracts.store import AssignmentMsg, FleetDoc, SpecVersionMsg
from shared.errors import Conflict, Forbidden, InvalidInput, NotFound, PrefleetError, Unavailable
from shared.learning import session as ls
from shared.planning.task import PlanResult, Task
from shared.roles import ACTIONS, DESCRIPTIONS, may
from shared.sessions.accept import affected_robots, preview_of, revision_of, written_weights
from shared.sessions.fleet import plan_fleet, send_planned, version_weights

if TYPE_CHECKING:
    from shared.sessions.service import Runtime, SessionService

log = logging.getLogger(__name__)


def utc_now() -> str:
    """The time now as spec_store writes it: ISO 8601, UTC, milliseconds."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def accepted_by(session_id: str) -> str:
    """How the version an accept writes begins its message (``... after 12 answer(s)``)."""
    return f"revised by learning session {session_id} after"


def learned_by(session_id: str) -> str:
    """How the version a corrections session's accept writes begins its message."""
    return f"learned by session {session_id} from"


class Holder(NamedTuple):
    """The session holding a robot, and the task of its spec it drives there."""

    session_id: str
    spec_id: str
    task: Task


def holders(runtimes: Iterable[Runtime]) -> dict[str, Holder]:
    """Every robot a session holds (an open or done one), with the session and its task."""
    out: dict[str, Holder] = {}
    for rt in runtimes:
        s = rt.state
        if not s.holds_robots:
            continue
        tasks = {t.task_id: t for t in s.config.tasks}
        for task_id, robots in s.config.robots.items():
            for robot in robots:
                out.setdefault(robot, Holder(s.config.session_id, s.config.spec_id, tasks[task_id]))
    return out


def check_free(cfg: ls.SessionConfig, held: dict[str, Holder]) -> None:
    """Refuse a session that names a robot another session holds.

    Raises
    ------
    Conflict
        Naming ``robots.<task>[k]`` and the session holding that robot.
    """
    for task_id, names in cfg.robots.items():
        for k, robot in enumerate(names):
            h = held.get(robot)
            if h is not None and h.session_id != cfg.session_id:
                field = f"robots.{task_id}[{k}]"
                raise Conflict(
                    f"{field}: robot {robot} is held by session {h.session_id} (task {h.task.task_id}) until that"
                    " session is accepted or closed; close it or name another robot",
                    field,
                )


def check_assignments(assignments: list[AssignmentMsg], held: dict[str, Holder]) -> None:
    """Refuse a fleet document that puts a robot a session holds on another task or spec's.

    Raises
    ------
    Conflict
        Naming ``assignments[i].robot_id`` and the session holding that robot.
    """
    for i, a in enumerate(assignments):
        h = held.get(a.robot_id)
        if h is None:
            continue
        t = a.task.task()
        if a.spec_id != h.spec_id or (t.start, t.goal) != (h.task.start, h.task.goal):
            field = f"assignments[{i}].robot_id"
            raise Conflict(
                f"{field}: robot {a.robot_id} is held by session {h.session_id}, which drives it on task"
                f" {h.task.task_id} of spec {h.spec_id}, until that session is accepted or closed",
                field,
            )


class SessionLifecycle:
    """Accepting and closing the sessions of one :class:`SessionService`, and the robots they hold."""

    def __init__(self, service: SessionService) -> None:
        self.s = service
        self.gate = threading.Lock()  # taken to send fleet paths, and by a session taking robots

    def held(self) -> dict[str, Holder]:
        """Every robot a session holds now."""
        with self.s._guard:
            runtimes = list(self.s._sessions.values())
        return holders(runtimes)

    @contextmanager
    def sending(self) -> Iterator[dict[str, str]]:
        """The robots sessions hold (robot id: session id), for a block that sends robots paths
        other than a session's own: no session takes a robot until the block ends, so a path sent
        in it never follows the first path a session sends a robot it has just taken."""
        with self.gate:
            yield {robot: h.session_id for robot, h in self.held().items()}

    # -- accept -----------------------------------------------------------------------------
    def _refuse_accept(self, rt: Runtime) -> None:
        s, sid = rt.state, rt.state.config.session_id
        if s.accepted is not None:
            a = s.accepted
            raise Conflict(
                f"session {sid} was accepted already: {s.config.spec_id} version {a.version} (by {a.by} at {a.at})"
            )
        if s.closure is not None:
            raise Conflict(f"session {sid} is closed ({ls.ended(s)}): a closed session cannot be accepted")

    def _legacy_accept(
        self, rt: Runtime, seen: dict[tuple[str, int], SpecVersionMsg | None] | None = None
    ) -> SpecVersionMsg | None:
        """The version an accept wrote for this session before accepts were logged, if there is one:
        the version after the session's, its message the accept's. ``seen`` keeps the versions
        looked up (None: none there) for the sessions that follow."""
        cfg = rt.state.config
        key, seen = (cfg.spec_id, cfg.spec_version + 1), {} if seen is None else seen
        if key not in seen:
            try:
                seen[key] = self.s.specs.version(*key)
            except NotFound:
                seen[key] = None
        found, marks = seen[key], (accepted_by(cfg.session_id), learned_by(cfg.session_id))
        if found is None or found.parent != cfg.spec_version or not found.message.startswith(marks):
            return None
        return found

    def _preview(self, rt: Runtime) -> tuple[AcceptPreview, list[tuple[str, PlanResult]]]:
        cfg = rt.state.config
        self._refuse_accept(rt)
        if cfg.cells_m is not None:
            raise InvalidInput(
                "session_id",
                "a session that learns rule weights: accepting a corrections session writes new rules (see its"
                " revised specification), and robots are planned on them once they are written",
                cfg.session_id,
            )
        s = self.s
        revision = revision_of(rt.state, s._constraints(cfg), s._learned(rt, True), s._query_planner(cfg))
        version = s.specs.version(cfg.spec_id)
        if version.version != cfg.spec_version:
            raise Conflict(
                f"spec {cfg.spec_id} is at version {version.version}; session {cfg.session_id} learned on "
                f"version {cfg.spec_version}, so its revision can no longer be accepted"
            )
        held = {r: h.session_id for r, h in self.held().items() if h.session_id != cfg.session_id}
        assignments = s.specs.assignments()
        robots = affected_robots(rt.state, assignments, held)
        skipped = {a.robot_id: held[a.robot_id] for a in assignments if a.spec_id == cfg.spec_id and a.robot_id in held}
        return preview_of(revision, version, s._planner(cfg), robots, skipped)

    def preview(self, session_id: str) -> AcceptPreview:
        """What :meth:`accept` would write and send, without doing it."""
        rt = self.s._runtime(session_id)
        with rt.lock:
            return self._preview(rt)[0]

    def accept(self, session_id: str, author: str, iteration: int | None = None) -> SpecVersionMsg:
        """Write the revision as a new version, send every affected robot its previewed path, and
        release the session's robots (the session ends and takes no more answers).

        ``iteration``, when given, is the iteration the caller previewed: a session that has
        changed since is a conflict, so what is accepted is what was shown.
        """
        rt = self.s._runtime(session_id)
        with rt.lock:
            cfg = rt.state.config
            self._refuse_accept(rt)
            legacy = self._legacy_accept(rt)
            if legacy is not None:  # accepted before accepts were logged: log it now, and say so
                self.record(rt, legacy)
                self._refuse_accept(rt)
            if iteration is not None and iteration != rt.state.answers:
                raise Conflict(
                    f"session {session_id} has {rt.state.answers} answer(s) now, not the {iteration} previewed;"
                    " preview it again"
                )
            if cfg.cells_m is not None:
                version = self.s.corrections.accept(rt, author)
                self.record(rt, version, author)
                try:  # written and logged: the accept stands, and a learner starting again sends the release
                    self.release(rt)
                except PrefleetError as exc:
                    log.warning("session %s accepted; its robots' release waits: %s", session_id, exc.message)
                self.s.settled.settle(rt)
                self.s._notice(rt, "accepted", version=version.version)
                return version
            preview, sends = self._preview(rt)
            learned = self.s._learned_weights(cfg.spec_id, cfg.spec_version)
            version = self.s.specs.revise(
                cfg.spec_id,
                cfg.spec_version,  # a rule edited meanwhile makes this a conflict, not a loss
                written_weights(preview.revision.weights, self.s._constraints(cfg), learned),
                author=author,
                message=f"{accepted_by(session_id)} {rt.state.answers} answer(s)",
            )
            self.record(rt, version, author)
            fleet = {a.robot_id for a in self.s.specs.assignments()}
            with self.s.order.specs([cfg.spec_id]):  # a fleet robot re-planned on a newer version keeps it
                newer = self.s.order.newest(cfg.spec_id) > version.version
                with self.sending() as held:  # a robot another session took meanwhile is its
                    for robot, path in sends:
                        if robot not in held and not (newer and robot in fleet):
                            by = None if robot in fleet else session_id  # a fleet task's path is the fleet's
                            why = f"accepted session {session_id}"
                            self.s.robots.publish(
                                robot, cfg.spec_id, version.version, path, why, session=by, style=cfg.style
                            )
                self.s.order.sent(cfg.spec_id, version.version)
            self.release(rt, sent=True)
            self.s.settled.settle(rt)
            self.s._notice(rt, "accepted", version=version.version)
            return version

    def record(self, rt: Runtime, version: SpecVersionMsg, by: str | None = None) -> None:
        """Log that ``version`` is the session's accept, by ``by`` (default: the version's author, as
        spec_store recorded it) at the version's time."""
        event = AcceptedEvent(version=version.version, author=by or version.author, at=version.created_at)
        self.s._append(rt.state.config.session_id, "accepted", "accepted", event)
        rt.state = ls.mark_accepted(rt.state, Acceptance(version=event.version, by=event.author, at=event.at))

    def settle(self, rt: Runtime, seen: dict[tuple[str, int], SpecVersionMsg | None] | None = None) -> None:
        """After a replay: a session whose accept was written before accepts were logged is marked
        accepted (its log gets the event), so that it holds its robots no longer and takes no more
        answers. ``seen``: as for :meth:`_legacy_accept` (one look-up per spec version replayed)."""
        if rt.state.accepted is not None or rt.state.closure is not None:
            return
        legacy = self._legacy_accept(rt, seen)
        if legacy is not None:
            self.record(rt, legacy)

    # -- close ------------------------------------------------------------------------------
    def close(self, session_id: str, author: str, role: str, reason: str = "") -> SessionView:
        """Close a session without accepting it: it takes no more answers and releases its robots.

        A session that names robots is closed only by a role that may assign robots (closing moves
        them). Closing a closed session again sends the release to those of its robots still on its
        paths (a retry after a close whose release was cut short) and changes nothing else; an
        accepted session is a conflict.
        """
        if not may(role, "session.close"):
            raise Forbidden(role, DESCRIPTIONS["session.close"], ACTIONS["session.close"])
        rt = self.s._runtime(session_id)
        with rt.lock:
            state = rt.state
            if any(state.config.robots.values()) and not may(role, "fleet.assign"):
                raise Forbidden(role, "close a session that names robots (it moves them)", ACTIONS["fleet.assign"])
            if state.accepted is not None:
                raise Conflict(f"session {session_id} is accepted ({ls.ended(state)}): it can no longer be closed")
            if state.closure is None:
                closure = Closure(by=author, at=self.s.now(), reason=reason)
                closed = ls.mark_closed(state, closure)  # checked before it is logged
                event = CloseEvent(author=closure.by, at=closure.at, reason=closure.reason)
                self.s._append(session_id, "close", "close", event)
                rt.state = closed
            self.release(rt)
            self.s.settled.settle(rt)
            return self.s._notice(rt, "closed")

    # -- release ----------------------------------------------------------------------------
    def release(self, rt: Runtime, sent: bool = False) -> None:
        """Send the robots of an accepted or closed session their release, then log it (``released``).

        A robot still driving the session's path (the last one it was sent is the session's)
        goes back to its fleet task under the spec's latest version, if the fleet document has one
        for it; otherwise an accepted session's robot keeps (or, ``sent`` False, gets) the path of
        its session task under the accepted version, and a closed session's robot is told to stop.
        A robot that something else moved since, or that another session holds, is left alone.
        """
        state = rt.state
        cfg, a, c = state.config, state.accepted, state.closure
        assert a is not None or c is not None, "only an ended session releases its robots"
        sid = cfg.session_id
        named = list(dict.fromkeys(r for robots in cfg.robots.values() for r in robots))
        if not named:
            return
        mine = [r for r in named if self.s.robots.sent_by(r) == sid]
        why = f"session {sid} was closed by {c.by}" if c is not None else f"session {sid} was accepted"
        # an accept not sent from here (a learner killed after logging it) may have missed its version's announcement
        replan_spec = a is not None and not sent and bool(mine)
        fleet = {x.robot_id: x for x in self.s.specs.assignments()} if mine else {}
        back = [fleet[r] for r in mine if r in fleet]
        others = [x for x in fleet.values() if x.spec_id == cfg.spec_id and x.robot_id not in named]
        others = others if replan_spec else []  # as the accepted version's announcement re-plans them
        rest = [r for r in mine if r not in fleet]
        kept = self._accepted_paths(rt, rest) if a is not None and not sent else []
        specs = list(dict.fromkeys([x.spec_id for x in back] + ([cfg.spec_id] if others else [])))
        # under the specs' locks: a re-plan of a newer version waits, and then sends its paths after these
        with self.s.order.specs(specs):
            latest = {spec_id: self.s.specs.version(spec_id) for spec_id in specs}
            planned = [
                plan_fleet(FleetDoc(assignments=[x for x in back if x.spec_id == v.spec_id]), v, self.s.planners)
                for v in latest.values()
                if any(x.spec_id == v.spec_id for x in back)
            ]
            planned_others = (
                plan_fleet(FleetDoc(assignments=others), latest[cfg.spec_id], self.s.planners) if others else None
            )
            with self.sending() as held:
                for p in planned:
                    send_planned(p, self.s.robots, f"{why}: back to its fleet task", held)
                if planned_others is not None:
                    send_planned(planned_others, self.s.robots, held=held)
                for robot, version, path in kept:
                    if robot not in held:
                        said = f"accepted session {sid}"
                        self.s.robots.publish(robot, cfg.spec_id, version, path, said, session=sid, style=cfg.style)
                if c is not None:
                    for robot in rest:
                        if robot not in held:
                            self.s.robots.withdraw(robot, cfg.spec_id, cfg.spec_version, f"{why}: no task in the fleet")
            for v in latest.values():
                self.s.order.sent(v.spec_id, v.version)
        self.s.robots.flush()  # stored: a robot asking after a restart is told its release
        if not state.released:
            self.s._append(sid, "released", "released", ReleasedEvent(robots=named))
            rt.state = ls.mark_released(rt.state)

    def _accepted_paths(self, rt: Runtime, robots: list[str]) -> list[tuple[str, int, PlanResult]]:
        """The path of each robot's session task under the version its session's accept wrote."""
        cfg, a = rt.state.config, rt.state.accepted
        if not robots or a is None:
            return []
        version = self.s.specs.version(cfg.spec_id, a.version)
        planner = self.s.planners.planner(cfg.spec_id, a.version, cfg.style)
        w = version_weights(version, planner.constraints().constraints)
        task_of = {r: t for t in cfg.tasks for r in cfg.robots.get(t.task_id, ())}
        [paths] = planner.plan_batch([task_of[r] for r in robots], w[None, :])
        return [(r, a.version, p) for r, p in zip(robots, paths, strict=True)]

    def resume(self) -> int:
        """Send the release of every accepted or closed session whose release was not logged (a
        learner stopped between the end and the release; after a replay); returns how many.

        Raises
        ------
        Unavailable
            The planners or the store did not answer: the releases not sent yet wait for a retry.
        """
        with self.s._guard:
            runtimes = list(self.s._sessions.values())
        done = 0
        for rt in runtimes:
            with rt.lock:
                if not rt.state.releasing:
                    continue
                try:
                    self.release(rt)
                except Unavailable:
                    raise
                except PrefleetError as exc:  # its robots stay where they are; the log says why
                    log.error("session %s: its robots' release could not be sent: %s", rt.state.config.session_id, exc)
                    continue
                self.s.settled.settle(rt)
                done += 1
        return done
