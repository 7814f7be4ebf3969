// Rules proposed from corrections the specification could not explain (thesis 10.2): drawn on the
// map as dashed outlines; a fleet manager accepts one (a new version of the specification with
// the rule, the session continues under it), edits it first (its name, its kind, a speed limit,
// its bounding rectangle instead of the cells) or rejects it (the correction is kept). A newer
// version of the session's specification (written in Map & rules meanwhile) can be taken up too:
// the session continues under it with every answer kept.

import { fmt, h, kindWords, repeated } from "./dom.js";

export const PROPOSAL_COLOUR = "#6a1b9a";

export const openProposals = (status) => (status.proposals || []).filter((p) => p.status === "open");

export function proposalGhosts(status) {
  return openProposals(status).map((p) => ({ ring: p.rule.geometry.coordinates[0], colour: PROPOSAL_COLOUR, label: `proposed ${p.proposal_id}` }));
}

// The proposal as the edit form says: name, kind (a speed limit with its maximum), shape.
function edited(p, form) {
  const f = new FormData(form);
  const kind = f.get("kind");
  const properties = { kind, name: String(f.get("name") || p.rule.properties.name) };
  if (kind === "speed_limit_zone") properties.max_speed = Number(f.get("max_speed"));
  let geometry = p.rule.geometry;
  if (f.get("shape") === "box") {
    const ring = geometry.coordinates[0];
    const xs = ring.map((q) => q[0]);
    const ys = ring.map((q) => q[1]);
    const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    geometry = { type: "Polygon", coordinates: [[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]] };
  }
  return { type: "Feature", id: p.rule.id, geometry, properties };
}

// The form is made once per edit and kept across redraws (a push redraws the panel whenever
// someone answers), so what the fleet manager typed stays.
function editForm(view, p) {
  if (view.editForm?.id === p.proposal_id) return view.editForm.form;
  const id = (k) => `proposal-${p.proposal_id}-${k}`;
  const form = h(
    "form",
    { class: "form proposal-edit", onsubmit: (e) => (e.preventDefault(), decide(view, p, "edit", e.submitter, edited(p, form))) },
    h("label", { for: id("name") }, "Name"),
    h("input", { id: id("name"), name: "name", value: p.rule.properties.name }),
    h("label", { for: id("kind") }, "Kind"),
    h(
      "select",
      { id: id("kind"), name: "kind" },
      h("option", { value: "avoid_zone", selected: true }, "avoid zone"),
      h("option", { value: "speed_limit_zone" }, "speed limit zone"),
    ),
    h("label", { for: id("speed") }, "Speed limit (m/s, for a speed limit zone)"),
    h("input", { id: id("speed"), name: "max_speed", type: "number", min: 0.1, step: 0.1, value: 0.5 }),
    h("label", { for: id("shape") }, "Shape"),
    h(
      "select",
      { id: id("shape"), name: "shape" },
      h("option", { value: "cells", selected: true }, "the cells as proposed"),
      h("option", { value: "box" }, "their bounding rectangle"),
    ),
    h(
      "div",
      { class: "toolbar" },
      h("button", { type: "submit", class: "primary proposal-save" }, "Accept as edited"),
      h("button", { type: "button", onclick: () => ((view.editing = view.editForm = null), view.rerenderAny()) }, "Cancel"),
    ),
  );
  view.editForm = { id: p.proposal_id, form, touched: false };
  form.addEventListener("input", () => (view.editForm.touched = true));
  return form;
}

async function decide(view, p, decision, button, rule = null) {
  if (view.blocked()) return;
  const doing = decision === "reject" ? `Rejecting proposal ${p.proposal_id}…` : `Accepting proposal ${p.proposal_id}: writing a new version of ${view.status.spec_id}…`;
  const next = await view.act(button, decision === "reject" ? "Rejecting…" : "Accepting…", () => {
    view.app.notice(doing);
    const body = rule ? { decision, rule } : { decision };
    return view.app.api.post(`/sessions/${view.sessionId}/proposals/${p.proposal_id}`, body);
  });
  if (!next) return view.app.notice("");
  view.editing = view.editForm = null;
  view.app.notice(decision === "reject" ? `Proposal ${p.proposal_id} rejected.` : `Proposal ${p.proposal_id} accepted: ${next.spec_id} version ${next.spec_version}; the session continues under it.`);
  await view.present(next);
  view.focusTop();
}

export function proposalsBlock(view) {
  const open = openProposals(view.status);
  if (!open.length) return null;
  const may = view.canAccept;
  return h(
    "section",
    { id: "proposals", "aria-labelledby": "proposals-title" },
    h("h3", { id: "proposals-title" }, "Proposed rules"),
    h("p", { class: "hint" }, "Dashed purple on the map: areas a correction avoided that no rule explains."),
    h(
      "ul",
      {},
      open.map((p) =>
        h(
          "li",
          { "data-proposal": p.proposal_id },
          h("b", {}, `${p.proposal_id}. ${kindWords(p.rule.properties.kind)}`),
          ` from the correction of iteration ${p.iteration}: about ${fmt(p.weight, 2)} s per metre driven in it (${p.cells} cells).`,
          may
            ? h(
                "div",
                { class: "toolbar" },
                h("button", { type: "button", class: "primary proposal-accept", "aria-label": `Accept proposal ${p.proposal_id} as a new spec version`, onclick: (e) => repeated(e) || decide(view, p, "accept", e.currentTarget) }, "Accept"),
                h("button", { type: "button", class: "proposal-edit-open", "aria-label": `Edit proposal ${p.proposal_id}`, "aria-expanded": view.editing === p.proposal_id ? "true" : "false", onclick: () => ((view.editing = p.proposal_id), (view.editForm = null), view.rerenderAny()) }, "Edit…"),
                h("button", { type: "button", class: "proposal-reject", "aria-label": `Reject proposal ${p.proposal_id}`, onclick: (e) => repeated(e) || decide(view, p, "reject", e.currentTarget) }, "Reject"),
              )
            : h("p", { class: "muted" }, "A fleet manager accepts, edits or rejects it."),
          may && view.editing === p.proposal_id ? editForm(view, p) : null,
        ),
      ),
    ),
  );
}

// "Continue under version n" when the specification has moved on (session.modify).
export function modifyBlock(view) {
  const s = view.status;
  const latest = view.latestVersion;
  if (!view.app.may("session.modify") || !latest || latest <= s.spec_version || s.done) return null;
  const go = async (button) => {
    if (view.blocked()) return;
    const next = await view.act(button, "Moving…", () => {
      view.app.notice(`Moving the session to ${s.spec_id} version ${latest}: its queries are planned again…`);
      return view.app.api.post(`/sessions/${view.sessionId}/modifications`, { spec_version: latest });
    });
    if (!next) return view.app.notice("");
    view.app.notice(`The session continues under ${s.spec_id} version ${latest}; every answer is kept.`);
    await view.present(next);
    view.focusTop();
  };
  return h(
    "section",
    { id: "modify", "aria-labelledby": "modify-title" },
    h("h3", { id: "modify-title" }, "Newer specification"),
    h("p", {}, `${s.spec_id} has version ${latest}; this session runs on version ${s.spec_version}.`),
    h("button", { type: "button", id: "modify-go", onclick: (e) => repeated(e) || go(e.currentTarget) }, `Continue under version ${latest}`),
  );
}

// A new version of a specification (a push): the session on it may continue under it (query) or
// may no longer be accepted (result); an open accept preview stays, and its Confirm is refused and says so.
export function newerVersion(view, note) {
  const s = view.status;
  if (view.mode === "list" || !s || note.spec_id !== s.spec_id) return;
  if (view.mode === "query" && view.app.may("session.modify") && note.version > (view.latestVersion ?? 0)) {
    view.latestVersion = note.version;
    view.rerender();
  } else if (view.mode === "result" && !view.preview && note.version > (view.latest ?? 0)) {
    view.latest = note.version;
    view.rerenderAny();
  }
}
