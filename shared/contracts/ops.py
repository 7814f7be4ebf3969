"""Every bus operation and published event, with its request and reply type: the one list.

:mod:`shared.keys` builds the key expressions from these names, the services serve exactly
these operations, and the contract tests walk all of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, Literal, TypeVar

from shared.contracts import events as ev
from shared.contracts import learner as ln
from shared.contracts import planner as pl
from shared.contracts import revision as rv
from shared.contracts import store as st
from shared.contracts.base import Contract
from shared.contracts.events import RobotNotice, RobotPathMsg, RobotStatus, SessionNotice, SpecAnnouncement

Req = TypeVar("Req", bound=Contract)
Rep = TypeVar("Rep", bound=Contract)
Service = Literal["store", "planner", "learner"]


@dataclass(frozen=True)
class Op(Generic[Req, Rep]):
    """One request/reply operation of a service; ``writes``: it may change stored state.

    ``subject`` says what the last segment of the operation's key names (:mod:`shared.keys`):
    the bus user who calls a write (``caller``: ``.../<op>/by/<user>``, so that the router's
    access rules authenticate it), or the id a read is about (``robot_id``: ``.../<op>/<id>``).
    """

    service: Service
    name: str
    request: type[Req]
    reply: type[Rep]
    writes: bool = False
    keyed_by: str | None = None

    @property
    def subject(self) -> str | None:
        return "caller" if self.writes else self.keyed_by


MAP_PUT = Op("store", "map/put", st.MapPut, st.MapPutReply, writes=True)
MAP_GET = Op("store", "map/get", st.MapGet, st.MapGetReply)
MAP_POIS = Op("store", "map/pois", st.MapPoisPut, st.MapPoisReply, writes=True)
SPEC_CREATE = Op("store", "spec/create", st.SpecCreate, st.SpecVersionMsg, writes=True)
SPEC_UPDATE = Op("store", "spec/update", st.SpecUpdate, st.SpecVersionMsg, writes=True)
SPEC_GET = Op("store", "spec/get", st.SpecGet, st.SpecVersionMsg)
SPEC_LIST = Op("store", "spec/list", st.SpecList, st.SpecListReply)
SPEC_DIFF = Op("store", "spec/diff", st.SpecDiff, st.SpecDiffReply)
SPEC_REVERT = Op("store", "spec/revert", st.SpecRevert, st.SpecVersionMsg, writes=True)
LOG_APPEND = Op("store", "log/append", st.LogAppend, st.LogAppendReply, writes=True)
LOG_READ = Op("store", "log/read", st.LogRead, st.LogReadReply)
LOG_SESSIONS = Op("store", "log/sessions", st.LogSessions, st.LogSessionsReply)
FLEET_PUT = Op("store", "fleet/put", st.FleetPut, st.Ok, writes=True)
FLEET_GET = Op("store", "fleet/get", st.FleetGet, st.FleetGetReply)
ROBOT_PATHS_PUT = Op("store", "robots/put", st.RobotPathsPut, st.Ok, writes=True)
ROBOT_PATHS_GET = Op("store", "robots/get", st.RobotPathsGet, st.RobotPathsGetReply)
STYLE_PUT = Op("store", "style/put", st.StylePut, st.StyleVersionMsg, writes=True)
STYLE_GET = Op("store", "style/get", st.StyleGet, st.StyleVersionMsg)
STYLE_LIST = Op("store", "style/list", st.StyleList, st.StyleListReply)

PLAN = Op("planner", "plan", pl.PlanBatch, pl.PlanBatchReply)
CONSTRAINTS = Op("planner", "constraints", pl.ConstraintsGet, pl.ConstraintsReply)
EVALUATE = Op("planner", "evaluate", pl.Evaluate, pl.EvaluateReply)
ENTROPY = Op("planner", "entropy", pl.Entropy, pl.EntropyReply)
LEARN_STYLE = Op("planner", "learn-style", pl.StyleLearn, pl.StyleLearnReply)
SNAP = Op("planner", "snap", pl.Snap, pl.SnapReply)
COST_MAP = Op("planner", "cost-map", pl.CostMapGet, pl.CostMapMsg)

SESSION_CREATE = Op("learner", "session/create", ln.SessionCreate, ln.SessionView, writes=True)
SESSION_STATUS = Op("learner", "session/status", ln.SessionStatus, ln.SessionView)
SESSION_ANSWER = Op("learner", "session/answer", ln.SessionAnswer, ln.SessionView, writes=True)
SESSION_CORRECT = Op("learner", "session/correct", ln.SessionCorrect, ln.SessionView, writes=True)
SESSION_CORRECTION_PREVIEW = Op("learner", "session/correction-preview", ln.SessionCorrect, ln.CorrectionPreview)
SESSION_MODIFY = Op("learner", "session/modify", ln.SessionModify, ln.SessionView, writes=True)
SESSION_PROPOSAL = Op("learner", "session/proposal", ln.ProposalDecide, ln.SessionView, writes=True)
SESSION_ACCEPT = Op("learner", "session/accept", ln.SessionAccept, ln.SessionAcceptReply, writes=True)
SESSION_CLOSE = Op("learner", "session/close", ln.SessionClose, ln.SessionView, writes=True)
SESSION_REPORT = Op("learner", "session/report", ln.SessionRef, rv.SessionReport)
SESSION_REVISION = Op("learner", "session/revision", ln.SessionRef, rv.Revision)
SESSION_PREVIEW = Op("learner", "session/preview", rv.SessionPreview, rv.AcceptPreview)
SESSION_LIST = Op("learner", "session/list", ln.SessionList, ln.SessionListReply)
STRATEGIES = Op("learner", "strategies", ln.StrategyList, ln.StrategyListReply)
ROBOTS_REFRESH = Op("learner", "robots/refresh", ln.RobotsRefresh, ln.RobotsRefreshReply, writes=True)
ROBOTS_PATHS = Op("learner", "robots/paths", ln.RobotPaths, ln.RobotPathsReply)
ROBOTS_ASSIGN = Op("learner", "robots/assign", ln.RobotsAssign, ln.RobotsRefreshReply, writes=True)
ROBOT_CURRENT = Op("learner", "robots/current", ev.RobotCurrent, ev.RobotCurrentReply, keyed_by="robot_id")

OPS: tuple[Op[Contract, Contract], ...] = (
    MAP_PUT,
    MAP_GET,
    MAP_POIS,
    SPEC_CREATE,
    SPEC_UPDATE,
    SPEC_GET,
    SPEC_LIST,
    SPEC_DIFF,
    SPEC_REVERT,
    LOG_APPEND,
    LOG_READ,
    LOG_SESSIONS,
    FLEET_PUT,
    FLEET_GET,
    ROBOT_PATHS_PUT,
    ROBOT_PATHS_GET,
    STYLE_PUT,
    STYLE_GET,
    STYLE_LIST,
    PLAN,
    CONSTRAINTS,
    EVALUATE,
    ENTROPY,
    LEARN_STYLE,
    SNAP,
    COST_MAP,
    SESSION_CREATE,
    SESSION_STATUS,
    SESSION_ANSWER,
    SESSION_CORRECT,
    SESSION_CORRECTION_PREVIEW,
    SESSION_MODIFY,
    SESSION_PROPOSAL,
    SESSION_ACCEPT,
    SESSION_CLOSE,
    SESSION_REPORT,
    SESSION_REVISION,
    SESSION_PREVIEW,
    SESSION_LIST,
    STRATEGIES,
    ROBOTS_REFRESH,
    ROBOTS_PATHS,
    ROBOTS_ASSIGN,
    ROBOT_CURRENT,
)  # type: ignore[assignment]


def op_names(service: Service) -> tuple[str, ...]:
    return tuple(op.name for op in OPS if op.service == service)


def op_named(service: Service, name: str) -> Op[Contract, Contract]:
    return next(op for op in OPS if op.service == service and op.name == name)


EVENTS: dict[str, type[Contract]] = {
    "spec": SpecAnnouncement,
    "robot-path": RobotPathMsg,
    "session-notice": SessionNotice,
    "robot-notice": RobotNotice,
    "robot-status": RobotStatus,
}
