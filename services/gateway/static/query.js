// The query view (thesis Figure 5.5): the task, paths A and B with their durations and the
// rules each breaks by name; the picked path's rules are highlighted on the map. Both paths
// stay visible where they overlap: B is dashed and drawn a few pixels aside.
//
// A query of the corrections strategy (kind "single") shows path A alone: it is fine, or corrected.
//
// The map has modes: "compare" (look at the paths; the keys A, B, S, F answer, C starts
// correcting) and "correct" (correct.js: via-points on the shown path, snapped and previewed).
// Open proposed rules (proposals.js) are drawn and decided in either mode.

import { closeControl } from "./close.js";
import { correctionLayers, correctionPanel, correctTool, reconcileFix, startCorrecting } from "./correct.js";
import { fill, h, keepFocus, repeated, seconds, signed } from "./dom.js";
import { queryKey } from "./meanwhile.js";
import { modifyBlock, proposalGhosts, proposalsBlock } from "./proposals.js";
import { ruleOf } from "./sessions.js";
import { constraintWords } from "./wording.js";

export const COLOUR = { a: "#1565c0", b: "#c43e00" };

const MODES = {
  compare: { label: "Compare", tool: () => null, layers: compareLayers, panel: comparePanel },
  correct: { label: "Correct", tool: correctTool, layers: correctionLayers, panel: correctionPanel },
};

// "Main road: driving against its direction (lane 2)" for a constraint label.
export function violationText(label, constraints) {
  const c = constraints.find((x) => x.label === label);
  if (!c) return label;
  return `${c.rule_name || c.rule_id}: ${constraintWords(label, c.kind)}`;
}

function card(view, which, q) {
  const p = q[which];
  const other = q[which === "a" ? "b" : "a"];
  const cons = view.status.constraints;
  const delta = other ? p.travel_time - other.travel_time : null;
  return h(
    "div",
    {
      class: `candidate ${view.picked === which ? "picked" : ""}`,
      id: `path-${which}`,
      style: `border-color: ${COLOUR[which]}`,
      onclick: (e) => e.target.closest("button") || ((view.picked = which), renderQuery(view)),
    },
    h(
      "button",
      { type: "button", id: `pick-${which}`, class: "candidate-pick", "aria-pressed": view.picked === which ? "true" : "false", onclick: () => ((view.picked = which), renderQuery(view)) },
      h("span", { class: "candidate-title", style: `color: ${COLOUR[which]}` }, `Path ${which.toUpperCase()}`),
      h("span", { class: "hint" }, !other ? " current best" : which === "a" ? " current best, solid" : " new candidate, dashed"),
    ),
    h("p", { class: "duration" }, seconds(p.travel_time), delta === null ? null : h("span", { class: "hint" }, ` (${signed(delta)})`)),
    h("p", {}, p.violations.length ? "Breaks:" : "Breaks no rule"),
    h(
      "ul",
      { class: "violations" },
      p.violations.map((v) => h("li", { "data-constraint": v }, violationText(v, cons))),
    ),
  );
}

function compareLayers(view, m) {
  const q = view.status.pending;
  const picked = view.picked;
  const a = q.a.poses.map((p) => [p[0], p[1]]);
  m.layers.paths = [{ points: a, colour: COLOUR.a, width: picked === "a" ? 4.5 : 3, halo: true, label: "A", labelAt: 0.4 }];
  if (q.b) {
    const b = q.b.poses.map((p) => [p[0], p[1]]);
    m.layers.paths.push({ points: b, colour: COLOUR.b, width: picked === "b" ? 4.5 : 3, dash: [9, 6], offset: 4, halo: true, label: "B", labelAt: 0.6 });
  }
  m.highlight.rules = new Set(q[picked].violations.map((v) => ruleOf(v)));
  m.highlight.colour = COLOUR[picked];
}

function comparePanel(view) {
  const q = view.status.pending;
  const single = !q.b;
  const answer = (id, choice, label, key, primary = true) =>
    h("button", { type: "button", class: `answer${primary ? " primary" : ""}`, id, "aria-keyshortcuts": key, onclick: (e) => view.answer(choice, e) }, label);
  const correct = h(
    "button",
    { type: "button", class: "answer", id: "correct", "aria-keyshortcuts": "C", onclick: (e) => repeated(e) || startCorrecting(view) },
    single ? "Correct it (C)" : `Correct path ${view.picked.toUpperCase()} (C)`,
  );
  const buttons = !view.canAnswer
    ? h("p", { class: "muted" }, "Your role can watch this session but not answer.")
    : single
      ? h("div", { class: "answers", role: "group", "aria-labelledby": "query-task" }, answer("fine", "fine", "Fine (F)", "F"), correct)
      : h(
          "div",
          { class: "answers", role: "group", "aria-labelledby": "query-task" },
          answer("prefer-a", "a", "Prefer A (A)", "A"),
          answer("prefer-b", "b", "Prefer B (B)", "B"),
          answer("same", "same", "About the same (S)", "S", false),
          correct,
        );
  return [
    h("h3", { id: "query-task", tabindex: "-1" }, `Iteration ${q.iteration}: task ${q.task_id} — ${single ? "is this the path the robot should drive?" : "which path should the robot drive?"}`),
    q.why ? h("p", { class: "notice", id: "query-why", role: "status" }, `Asked again: ${q.why}.`) : null,
    buttons,
    h("div", { class: "candidates" }, card(view, "a", q), single ? null : card(view, "b", q)),
    h(
      "p",
      { class: "hint" },
      !view.canAnswer
        ? single
          ? null
          : "Pick a path to see the rules it breaks highlighted on the map."
        : single
          ? "Keys: F (fine), C (correct: drag the path on the map or click the points it should pass)."
          : "Pick a path to see the rules it breaks highlighted on the map. Keys: A, B, S; C corrects the picked path.",
    ),
  ];
}

export function renderQuery(view) {
  const focused = document.activeElement;
  const inPanel = view.panel.contains(focused);
  const s = view.status;
  const q = s.pending;
  reconcileFix(view);
  view.queryMode ??= "compare";
  if (!q.b) view.picked = "a";
  const mode = MODES[view.queryMode];
  const m = view.app.map;
  m.clear();
  m.layers.rules = view.features || [];
  m.layers.pois = m.grid?.points_of_interest || [];
  mode.layers(view, m);
  m.layers.ghosts = proposalGhosts(s);
  m.layers.tasks = [{ start: q.a.poses[0], goal: q.a.poses.at(-1), label: q.task_id }];
  m.tool = mode.tool(view);
  m.redraw();
  fill(
    view.panel,
    h("a", { href: "/ui/sessions", class: "back", onclick: (e) => (e.preventDefault(), view.app.navigate("/ui/sessions")) }, "← all sessions"),
    h("h2", {}, `Session ${s.session_id}`),
    h("p", { class: "muted", id: "session-what" }, view.sessionLabel(s)),
    progress(view),
    mode.panel(view),
    proposalsBlock(view),
    modifyBlock(view),
    closeControl(view),
  );
  view.markShown(); // drawn while a change of this page's, or the answer to this query, is on its way
  const fresh = view.drawn !== queryKey(s);
  view.drawn = queryKey(s);
  // what had the focus in the panel went with the old query: go on from the new one's question
  if (fresh && inPanel && !focused.isConnected) view.focusTop();
  else keepFocus(view.panel, focused);
}

// Redraw the map layers of the current mode only (while dragging: the panel stays as it is).
export function queryLayers(view) {
  const m = view.app.map;
  const keep = { ghosts: m.layers.ghosts, tasks: m.layers.tasks };
  m.layers.paths = [];
  MODES[view.queryMode].layers(view, m);
  Object.assign(m.layers, keep);
  m.redraw();
}

// "Iteration 4 of 10"; past K, the queries that confirm a doubtful last answer say so
export function iterationWords(n, budget) {
  if (n <= budget) return `Iteration ${n} of ${budget}`;
  return `Iteration ${n}: ${budget === 1 ? "the query is" : `the ${budget} queries are`} asked; this one confirms a doubtful answer`;
}

export function progress(view) {
  const s = view.status;
  const r = view.mode === "result" ? view.report : null;
  return h(
    "p",
    { id: "progress" },
    iterationWords(s.iteration + (s.pending ? 1 : 0), s.budget),
    r ? ` · tasks converged ${r.tasks_converged} of ${r.tasks.length}` : "",
    h("span", { class: "hint" }, " (a task has converged when the learned weights pick its approved path)"),
  );
}
