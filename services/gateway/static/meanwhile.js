// What someone else did to the session shown (a push notice from another operator's answer, a
// fleet manager's modification or decision), in words for the notice line: the page changes under
// the reader's eyes, and an answer key meant for the query that went away would answer the new one.

const pathOf = (p) => JSON.stringify(p?.poses ?? null);

// The query a session state asks, as the page shows it: its number, task and paths.
export function queryKey(status) {
  const q = status?.pending;
  return q ? `${q.iteration}|${q.task_id}|${status.spec_version}|${pathOf(q.a)}|${pathOf(q.b)}` : null;
}

// What a push can change of a session state: the answers so far, done, its state (open, done,
// accepted, closed), the spec version and the proposals (null: no state).
export function stateKey(status) {
  return status ? `${status.iteration}|${status.done}|${status.state}|${status.spec_version}|${JSON.stringify(status.proposals)}` : null;
}

function decided(before, after) {
  const was = new Map((before?.proposals || []).map((p) => [p.proposal_id, p.status]));
  return (after.proposals || []).find((p) => was.get(p.proposal_id) === "open" && p.status !== "open") || null;
}

function next(view) {
  const q = view.pending;
  return view.done || !q ? "The session is done: here is its result." : `This is iteration ${q.iteration}.`;
}

// The sentence for `notice` (a SessionNotice) arriving over `before` (the state shown), or null.
export function elsewhere(before, notice) {
  const v = notice.view;
  const asked = before?.pending?.iteration ?? notice.iteration;
  const moved = before && v.spec_version !== before.spec_version ? `: the session continues under ${v.spec_id} version ${v.spec_version}` : "";
  switch (notice.what) {
    case "answered":
      return `Iteration ${asked} was answered elsewhere. ${next(v)}`;
    case "corrected":
      return `Iteration ${asked} was answered elsewhere, with a correction. ${next(v)}`;
    case "modified":
      return `The session was moved to ${v.spec_id} version ${v.spec_version} elsewhere; every answer is kept${v.pending ? ` and iteration ${v.pending.iteration} was planned again` : ""}.`;
    case "decided": {
      const p = decided(before, v);
      const what = p ? `Proposed rule ${p.proposal_id} was ${p.status === "rejected" ? "rejected" : "accepted"}` : "A proposed rule was decided";
      return `${what} elsewhere${moved}.`;
    }
    case "accepted":
      return notice.version ? `The result was accepted elsewhere: ${v.spec_id} version ${notice.version}.` : null;
    case "closed":
      return `The session was closed elsewhere${v.ended_because ? `: ${v.ended_because}` : ""}.`;
    default:
      return null;
  }
}
