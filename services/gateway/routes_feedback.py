"""Corrections previewed, specifications modified mid-session, proposed rules decided (thesis 10.2)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from services.gateway.auth import Accepter, Modifier, PlanUser, roles_doc
from services.gateway.bus import GatewayBus
from services.gateway.models import ModificationIn, PreviewIn, ProposalDecisionIn
from services.gateway.params import ProposalIdPath, SessionIdPath
from services.gateway.routes_sessions import correction_msg
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import store as st
from shared.errors import Forbidden, InvalidInput
from shared.roles import ACTIONS, DESCRIPTIONS, may
from shared.rules.constraints import constraints_of
from shared.rules.geojson import spec_from_geojson
from shared.sessions.feedback import check_rules

router = APIRouter()


@router.post(
    "/sessions/{session_id}/corrections/preview",
    tags=["sessions"],
    summary="Snap a correction of the pending query to the lattice and preview it (nothing is sent)",
    description=roles_doc("plan")
    + " The reply has the snapped path (duration, rules it breaks, poses), its `edges` (send them back as"
    " `correction.edges` to send this very path) and whether the specification can explain it.",
    response_model=ln.CorrectionPreview,
)
def preview(request: Request, session_id: SessionIdPath, body: PreviewIn, user: PlanUser) -> ln.CorrectionPreview:
    req = ln.SessionCorrect(session_id=session_id, iteration=body.iteration, correction=correction_msg(body.correction))
    return request.app.state.bus.learner(ops.SESSION_CORRECTION_PREVIEW, req)  # type: ignore[no-any-return]


@router.post(
    "/sessions/{session_id}/modifications",
    tags=["sessions"],
    summary="Continue the session under another version of its specification (every answer is kept)",
    description=roles_doc("session.modify")
    + " Either `spec_version` (written already) or `base_version` with `geojson` (written now, by you: that"
    " also needs spec.write, admin or fleet-manager). The version must be on the session's map and lattice."
    " The reply is the session, re-evaluated.",
    response_model=ln.SessionView,
)
def modify(request: Request, session_id: SessionIdPath, body: ModificationIn, user: Modifier) -> ln.SessionView:
    bus: GatewayBus = request.app.state.bus
    if (body.spec_version is None) == (body.geojson is None) or (body.geojson is None) != (body.base_version is None):
        raise InvalidInput("spec_version", "either spec_version, or base_version with geojson")
    version = body.spec_version
    if body.geojson is not None and not may(user.role, "spec.write"):  # a new version moves every robot on it
        raise Forbidden(user.role, DESCRIPTIONS["spec.write"], ACTIONS["spec.write"])
    if body.geojson is not None and body.base_version is not None:
        s: ln.SessionView = bus.learner(ops.SESSION_STATUS, ln.SessionStatus(session_id=session_id))
        # what the session would refuse of the new version is refused before it is written
        rules = constraints_of(spec_from_geojson(body.geojson, limits=request.app.state.limits))
        base = bus.version(s.spec_id)  # spec_store refuses a base_version other than this latest one
        check_rules(rules, base, cells_session="cell_m" in s.params, field="geojson", got=f"{len(rules)} constraints")
        written = bus.call(
            ops.SPEC_UPDATE,
            st.SpecUpdate(
                spec_id=s.spec_id,
                base_version=body.base_version,
                geojson=body.geojson,
                author=user.name,
                message=body.message or f"modified in learning session {session_id}",
            ),
        )
        version = written.version
    assert version is not None
    req = ln.SessionModify(session_id=session_id, spec_version=version, author=user.name, role=user.role)
    return bus.learner(ops.SESSION_MODIFY, req)


@router.post(
    "/sessions/{session_id}/proposals/{proposal_id}",
    tags=["sessions"],
    summary="Accept, edit or reject a rule proposed from a correction",
    description=roles_doc("session.accept")
    + " accept / edit: a new version of the session's specification with the rule (as proposed, or `rule` as"
    " edited) and the session continues under it; reject: the proposal is closed, the correction kept.",
    response_model=ln.SessionView,
)
def decide(
    request: Request, session_id: SessionIdPath, proposal_id: ProposalIdPath, body: ProposalDecisionIn, user: Accepter
) -> ln.SessionView:
    req = ln.ProposalDecide(
        session_id=session_id,
        proposal_id=proposal_id,
        decision=body.decision,
        rule=body.rule,
        author=user.name,
        role=user.role,
    )
    return request.app.state.bus.learner(ops.SESSION_PROPOSAL, req)  # type: ignore[no-any-return]
