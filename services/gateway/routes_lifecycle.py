"""How a session ends: its revised specification, what accepting would do, accepting it, closing it."""

from __future__ import annotations

from fastapi import APIRouter, Request

from services.gateway.auth import Accepter, Closer, Reader, roles_doc
from services.gateway.models import AcceptIn, CloseIn
from services.gateway.params import SessionIdPath
from shared.contracts import learner as ln
from shared.contracts import ops
from shared.contracts import revision as rv
from shared.contracts import store as st

router = APIRouter()


@router.get(
    "/sessions/{session_id}/revised-spec",
    tags=["sessions"],
    summary="The revised specification: each rule learned, kept hard or made soft, in units and in words",
    description=roles_doc("read"),
    response_model=rv.Revision,
)
def revised_spec(request: Request, session_id: SessionIdPath, user: Reader) -> rv.Revision:
    return request.app.state.bus.learner(ops.SESSION_REVISION, ln.SessionRef(session_id=session_id))  # type: ignore[no-any-return]


@router.get(
    "/sessions/{session_id}/accept-preview",
    tags=["sessions"],
    summary="What accepting would do: the revision and every affected robot's path before and after",
    description=roles_doc("read") + " Accepting sends each robot exactly the path shown here.",
    response_model=rv.AcceptPreview,
)
def accept_preview(request: Request, session_id: SessionIdPath, user: Reader) -> rv.AcceptPreview:
    return request.app.state.bus.learner(ops.SESSION_PREVIEW, rv.SessionPreview(session_id=session_id))  # type: ignore[no-any-return]


@router.post(
    "/sessions/{session_id}/accept",
    tags=["sessions"],
    status_code=201,
    summary="Accept the revised specification as a new spec version; robots get the previewed paths",
    description=roles_doc("session.accept")
    + " With `iteration` (the previewed one), a session that changed since the preview is a 409. The"
    " session ends (state `accepted`: no more answers) and releases its robots.",
    response_model=st.SpecVersionMsg,
)
def accept(
    request: Request, session_id: SessionIdPath, user: Accepter, body: AcceptIn | None = None
) -> st.SpecVersionMsg:
    iteration = body.iteration if body else None
    req = ln.SessionAccept(session_id=session_id, author=user.name, iteration=iteration, role=user.role)
    return request.app.state.bus.learner(ops.SESSION_ACCEPT, req).version  # type: ignore[no-any-return]


@router.post(
    "/sessions/{session_id}/close",
    tags=["sessions"],
    summary="Close a session without accepting it: it takes no more answers and releases its robots",
    description=roles_doc("session.close")
    + " A session that names robots needs fleet.assign too (admin, fleet-manager): its robots go back to"
    " their fleet tasks, or are told to stop. Closing a closed session again releases its robots again;"
    " an accepted session is a 409.",
    response_model=ln.SessionView,
)
def close_session(
    request: Request, session_id: SessionIdPath, user: Closer, body: CloseIn | None = None
) -> ln.SessionView:
    req = ln.SessionClose(
        session_id=session_id, author=user.name, role=user.role, reason=body.reason if body is not None else ""
    )
    return request.app.state.bus.learner(ops.SESSION_CLOSE, req)  # type: ignore[no-any-return]
