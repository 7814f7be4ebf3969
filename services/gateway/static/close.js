// Closing a session without accepting it (POST /sessions/{id}/close): it takes no more answers,
// cannot be accepted afterwards, and releases its robots (back to their fleet tasks, or told to
// stop). Offered on the query and the result page of an open or done session, to a role that may
// close sessions, and for a session that names robots only to one that may also assign robots.

import { confirmDialog, h, repeated } from "./dom.js";

const robotsOf = (s) => Object.values(s.robots || {}).flat();

export function closeControl(view) {
  const s = view.status;
  if (s.state !== "open" && s.state !== "done") return null;
  if (!view.app.may("session.close") || (robotsOf(s).length && !view.app.may("fleet.assign"))) return null;
  return h(
    "button",
    { id: "close-session", type: "button", class: "danger", onclick: (e) => repeated(e) || view.blocked() || closeSession(view, e.currentTarget) },
    "Close session…",
  );
}

async function closeSession(view, button) {
  const s = view.status;
  const robots = robotsOf(s);
  const reason = h("input", { id: "close-reason", maxlength: 500, autocomplete: "off" });
  const yes = await confirmDialog({
    title: `Close session ${s.session_id}?`,
    body: [
      h("p", {}, "It takes no more answers and can no longer be accepted; what it learned is not written."),
      robots.length ? h("p", {}, `Its robots (${robots.join(", ")}) go back to their fleet tasks, or are told to stop.`) : null,
      h("label", { for: "close-reason" }, "Why (optional, shown with the session)"),
      reason,
    ],
    confirm: "Close session",
    danger: true,
    id: "close-confirm",
  });
  if (!yes) return;
  // one change of the session at a time (view.act): its push is no news from elsewhere
  const next = await view.act(button, "Closing…", () => view.app.api.post(`/sessions/${s.session_id}/close`, { reason: reason.value.trim() }));
  if (!next) return;
  view.preview = null;
  view.app.notice(`Session ${s.session_id} closed.`);
  await view.present(next);
  view.focusTop();
}
