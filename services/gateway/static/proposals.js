// Rules proposed from corrections the specification could not explain (thesis 10.2): drawn on the
// map as dashed outlines; a fleet manager accepts one (a new version of the specification with
// the rule, the session continues under it) or rejects it (the correction is kept).

import { describe } from "./api.js";
import { fmt, h, kindWords } from "./dom.js";

export const PROPOSAL_COLOUR = "#6a1b9a";

export const openProposals = (status) => (status.proposals || []).filter((p) => p.status === "open");

export function proposalGhosts(status) {
  return openProposals(status).map((p) => ({ ring: p.rule.geometry.coordinates[0], colour: PROPOSAL_COLOUR, label: `proposed ${p.proposal_id}` }));
}

async function decide(view, p, decision, button) {
  button.disabled = true;
  try {
    const next = await view.app.api.post(`/sessions/${view.sessionId}/proposals/${p.proposal_id}`, { decision });
    view.app.notice(decision === "reject" ? `Proposal ${p.proposal_id} rejected.` : `Proposal ${p.proposal_id} accepted: ${next.spec_id} version ${next.spec_version}; the session continues under it.`);
    await view.present(next);
  } catch (err) {
    view.app.showError(describe(err));
    button.disabled = false;
  }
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
          ` from the correction of query ${p.iteration}: about ${fmt(p.weight, 2)} s per metre driven in it (${p.cells} cells).`,
          may
            ? h(
                "div",
                { class: "toolbar" },
                h("button", { type: "button", class: "primary proposal-accept", "aria-label": `Accept proposal ${p.proposal_id} as a new spec version`, onclick: (e) => decide(view, p, "accept", e.target) }, "Accept"),
                h("button", { type: "button", class: "proposal-reject", "aria-label": `Reject proposal ${p.proposal_id}`, onclick: (e) => decide(view, p, "reject", e.target) }, "Reject"),
              )
            : h("p", { class: "muted" }, "A fleet manager accepts or rejects it."),
        ),
      ),
    ),
  );
}
