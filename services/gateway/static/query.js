// The query view (thesis Figure 5.5): the task, paths A and B with their durations and the
// rules each breaks by name; the picked path's rules are highlighted on the map. Both paths
// stay visible where they overlap: B is dashed and drawn a few pixels aside.
//
// The map has modes: "compare" (look at the paths; the keys A, B, S answer). A "correct" mode
// (drawing via-points on the shown path) plugs in here as another entry of MODES with its own
// map tool and panel controls.

import { h, seconds, signed } from "./dom.js";
import { ruleOf } from "./sessions.js";
import { constraintWords } from "./wording.js";

export const COLOUR = { a: "#1565c0", b: "#c43e00" };

const MODES = {
  compare: { label: "Compare", tool: () => null },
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
  const delta = p.travel_time - other.travel_time;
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
      { type: "button", class: "candidate-pick", "aria-pressed": view.picked === which ? "true" : "false", onclick: () => ((view.picked = which), renderQuery(view)) },
      h("span", { class: "candidate-title", style: `color: ${COLOUR[which]}` }, `Path ${which.toUpperCase()}`),
      h("span", { class: "hint" }, which === "a" ? " current best, solid" : " new candidate, dashed"),
    ),
    h("p", { class: "duration" }, seconds(p.travel_time), h("span", { class: "hint" }, ` (${signed(delta)})`)),
    h("p", {}, p.violations.length ? "Breaks:" : "Breaks no rule"),
    h(
      "ul",
      { class: "violations" },
      p.violations.map((v) => h("li", { "data-constraint": v }, violationText(v, cons))),
    ),
  );
}

export function renderQuery(view) {
  const s = view.status;
  const q = s.pending;
  view.queryMode ??= "compare";
  const a = q.a.poses.map((p) => [p[0], p[1]]);
  const b = q.b.poses.map((p) => [p[0], p[1]]);
  const picked = view.picked;
  const m = view.app.map;
  m.clear();
  m.layers.rules = view.features || [];
  m.layers.pois = m.grid?.points_of_interest || [];
  m.layers.paths = [
    { points: a, colour: COLOUR.a, width: picked === "a" ? 4.5 : 3, halo: true, label: "A", labelAt: 0.4 },
    { points: b, colour: COLOUR.b, width: picked === "b" ? 4.5 : 3, dash: [9, 6], offset: 4, halo: true, label: "B", labelAt: 0.6 },
  ];
  m.layers.tasks = [{ start: a[0], goal: a[a.length - 1], label: q.task_id }];
  m.highlight.rules = new Set(q[picked].violations.map((v) => ruleOf(v)));
  m.highlight.colour = COLOUR[picked];
  m.tool = MODES[view.queryMode].tool(view);
  m.redraw();
  const buttons = view.canAnswer
    ? h(
        "div",
        { class: "answers" },
        h("button", { type: "button", class: "answer primary", id: "prefer-a", onclick: () => view.answer("a") }, "Prefer A (A)"),
        h("button", { type: "button", class: "answer primary", id: "prefer-b", onclick: () => view.answer("b") }, "Prefer B (B)"),
        h("button", { type: "button", class: "answer", id: "same", onclick: () => view.answer("same") }, "About the same (S)"),
      )
    : h("p", { class: "muted" }, "Your role can watch this session but not answer.");
  view.panel.replaceChildren(
    h("a", { href: "/ui/sessions", class: "back", onclick: (e) => (e.preventDefault(), view.app.navigate("/ui/sessions")) }, "← all sessions"),
    h("h2", {}, `Session ${s.session_id}`),
    h("p", { class: "muted" }, `${view.strategyLabel(s)} on ${s.spec_id} v${s.spec_version}`),
    progress(view),
    h("p", { id: "query-task" }, `Query ${q.iteration}: task ${q.task_id} — which path should the robot drive?`),
    q.why ? h("p", { class: "notice", id: "query-why", role: "status" }, `Asked again: ${q.why}.`) : null,
    buttons,
    h("div", { class: "candidates" }, card(view, "a", q), card(view, "b", q)),
    h("p", { class: "hint" }, "Pick a path to see the rules it breaks highlighted on the map. Keys: A, B, S."),
  );
}

export function progress(view) {
  const s = view.status;
  const r = view.mode === "result" ? view.report : null;
  return h(
    "p",
    { id: "progress" },
    `Iteration ${Math.min(s.iteration + (s.pending ? 1 : 0), s.budget)} of ${s.budget}`,
    r ? ` · tasks converged ${r.tasks_converged} of ${r.tasks.length}` : "",
    h("span", { class: "hint" }, " (a task has converged when the learned weights pick its approved path)"),
  );
}
