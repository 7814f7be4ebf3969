// The sessions list and the start form (sessions.js): tasks between points of interest or points
// clicked on the map (a heading by dragging), the strategy and K; starting opens the new session.

import { describe } from "./api.js";
import { h, markBusy } from "./dom.js";
import { pointTool } from "./tools.js";

// "7/10 answers"; answers past K confirmed a doubtful last answer
const answerWords = (n, budget) =>
  n <= budget ? `${n}/${budget} answers` : `${n} answers (K = ${budget}, and ${n - budget} to confirm a doubtful answer)`;

// A session's state in the list: open ones say nothing more
const STATE_WORDS = {
  open: () => "",
  done: () => ", done",
  accepted: (s) => `, accepted (version ${s.accepted_version})`,
  closed: () => ", closed",
};

// The strategy menu from GET /strategies: a strategy with a policy parameter gets one entry per policy.
const strategyOptions = (strategies) =>
  strategies.flatMap((s) => {
    const policy = s.params.find((p) => p.name === "policy");
    const label = `${s.label} (${s.thesis})`;
    return policy ? policy.choices.map((c) => [`${s.name}:${c}`, `${label}, ${c}`]) : [[s.name, label]];
  });
const HEADINGS = [null, 0, 1, 2, 3, 4, 5, 6, 7];
const headingText = (k) => (k === null || k === undefined ? "any heading" : `${k * 45}°${["  (+x)", "", " (+y)", "", " (−x)", "", " (−y)", ""][k]}`);

// Sessions listed a page at a time (GET /sessions pages by session id): "More sessions" asks for
// the page after the last one listed. `view.sessionsPage` (rows a page) is SESSIONS_PAGE unless set.
export const SESSIONS_PAGE = 50;
const pageRows = (view) => view.sessionsPage ?? SESSIONS_PAGE;
const sessionsPage = (view, after) =>
  view.app.api.get(`/sessions?limit=${pageRows(view)}${after ? `&after=${encodeURIComponent(after)}` : ""}`);

async function moreSessions(view, button) {
  const done = markBusy([button]);
  try {
    const page = await sessionsPage(view, view.sessions.at(-1)?.session_id);
    if (view.app.current !== "sessions" || view.mode !== "list") return;
    view.sessions = view.sessions.concat(page);
    view.moreSessions = page.length === pageRows(view);
  } finally {
    done();
  }
  renderList(view);
}

// The list and the start form. `listed` is the spec the form was last drawn for, null while it is
// being drawn: a drawing replaces the form's inputs, so typing waits for it.
export async function showList(view) {
  view.mode = "list";
  view.listed = null;
  const [sessions, specs] = await Promise.all([sessionsPage(view, null), view.app.api.get("/specs")]);
  view.strategies ??= await view.app.api.get("/strategies");
  if (view.app.current !== "sessions") return; // left before it was drawn: the view shown now is drawn, not this one
  view.specs = specs;
  view.sessions = sessions;
  view.moreSessions = sessions.length === pageRows(view); // a full page: there may be more
  const spec = specs.find((s) => s.spec_id === view.form.spec) || specs[0];
  view.form.spec = spec?.spec_id ?? null;
  view.form.strategy ??= strategyOptions(view.strategies)[0]?.[0];
  if (spec) {
    await view.app.showMap(spec.map_hash);
    if (view.app.current !== "sessions") return;
    view.features = spec.geojson.features;
  }
  renderList(view);
  view.listed = view.form.spec;
}

function poisOf(view) {
  return view.app.map.grid?.points_of_interest || [];
}

// A task end as a pose: a point of interest's position, or the point picked on the map.
function pose(view, end) {
  if (!end) return null;
  if (end.poi) {
    const p = poisOf(view).find((q) => q.name === end.poi);
    return p ? { x: p.x, y: p.y, heading: end.heading ?? null } : null;
  }
  return { x: end.x, y: end.y, heading: end.heading ?? null };
}

function listLayers(view) {
  const m = view.app.map;
  m.clear();
  m.layers.rules = view.features || [];
  m.layers.pois = poisOf(view);
  m.layers.tasks = view.form.tasks.map((t, i) => {
    const a = pose(view, t.start);
    const b = pose(view, t.goal);
    return { start: a && [a.x, a.y], goal: b && [b.x, b.y], startHeading: a?.heading, goalHeading: b?.heading, label: `task ${i + 1}` };
  });
  m.redraw();
}

export function renderList(view) {
  const rows = view.sessions.map((s) =>
    h(
      "li",
      { "data-session": s.session_id },
      h("a", { href: `/ui/sessions/${s.session_id}`, onclick: (e) => (e.preventDefault(), view.app.navigate(`/ui/sessions/${s.session_id}`)) }, s.session_id),
      ` ${s.spec_id} v${s.spec_version}, ${s.strategy}, ${answerWords(s.iteration, s.budget)}${STATE_WORDS[s.state](s)}`,
    ),
  );
  const kids = [h("h2", {}, "Learning sessions"), h("ul", { id: "session-list" }, rows.length ? rows : h("li", {}, "none yet"))];
  if (view.moreSessions) {
    const more = h("button", { type: "button", id: "more-sessions", onclick: () => moreSessions(view, more) }, "More sessions");
    kids.push(more);
  }
  if (view.canStart && view.specs.length) kids.push(...startForm(view));
  view.panel.replaceChildren(...kids);
  listLayers(view);
}

function endControls(view, t, i, end) {
  const label = end === "start" ? "Start" : "Goal";
  const v = t[end];
  const id = `task-${i}-${end}`;
  const select = h(
    "select",
    {
      id,
      class: end === "start" ? "task-from" : "task-to",
      onchange: (e) => {
        t[end] = e.target.value === "" ? v : { poi: e.target.value, heading: v?.heading ?? null };
        listLayers(view);
      },
    },
    v && !v.poi ? h("option", { value: "", selected: true }, `map point (${v.x.toFixed(1)}, ${v.y.toFixed(1)})`) : null,
    poisOf(view).map((p) => h("option", { value: p.name, selected: v?.poi === p.name }, p.name)),
  );
  return h(
    "div",
    { class: "task-end" },
    h("label", { for: id }, label),
    select,
    h("button", { type: "button", class: `pick-${end}`, "aria-label": `Pick task ${i + 1} ${end} on map`, onclick: () => pick(view, i, end) }, "on map"),
    h("label", { for: `${id}-heading`, class: "sr-only" }, `Task ${i + 1} ${end} heading`),
    h(
      "select",
      { id: `${id}-heading`, class: "heading", onchange: (e) => ((t[end] = { ...(t[end] || {}), heading: e.target.value === "" ? null : Number(e.target.value) }), listLayers(view)) },
      HEADINGS.map((k) => h("option", { value: k ?? "", selected: (v?.heading ?? null) === k }, headingText(k))),
    ),
  );
}

function startForm(view) {
  const f = view.form;
  const robots = view.app.may("fleet.assign");
  const taskRows = f.tasks.map((t, i) =>
    h(
      "li",
      { class: "task-row", "data-task": i },
      h(
        "fieldset",
        {},
        h("legend", {}, `Task ${i + 1}`),
        endControls(view, t, i, "start"),
        endControls(view, t, i, "goal"),
        h(
          "div",
          { class: "task-end" },
          // naming a robot (it then drives the approved paths) needs fleet.assign: others are not offered it
          robots ? h("label", { for: `task-${i}-robot` }, "Robot") : null,
          robots ? h("input", { id: `task-${i}-robot`, class: "task-robot", placeholder: "optional", value: t.robot || "", oninput: (e) => (t.robot = e.target.value.trim()) }) : null,
          h("button", { type: "button", class: "link", "aria-label": `Remove task ${i + 1}`, onclick: () => (f.tasks.splice(i, 1), renderList(view)) }, "remove"),
        ),
      ),
    ),
  );
  const pois = poisOf(view);
  return [
    h("h3", {}, "Start a session"),
    h(
      "div",
      { class: "form" },
      h("label", { for: "session-spec" }, "Specification"),
      h(
        "select",
        { id: "session-spec", onchange: (e) => ((f.spec = e.target.value), (f.tasks = []), showList(view)) },
        view.specs.map((s) => h("option", { value: s.spec_id, selected: s.spec_id === f.spec }, s.spec_id)),
      ),
      h("label", { for: "session-strategy" }, "Strategy"),
      h(
        "select",
        { id: "session-strategy", onchange: (e) => (f.strategy = e.target.value) },
        strategyOptions(view.strategies).map(([v, l]) => h("option", { value: v, selected: v === f.strategy }, l)),
      ),
      h("label", { for: "session-budget" }, "Queries (K)"),
      h("input", { id: "session-budget", type: "number", min: 1, value: f.budget, oninput: (e) => (f.budget = Number(e.target.value)) }),
      h("ul", { id: "task-rows" }, taskRows),
      h(
        "div",
        { class: "toolbar" },
        h(
          "button",
          {
            id: "add-task",
            type: "button",
            onclick: () => {
              const k = f.tasks.length;
              const at = (j) => (pois.length ? { poi: pois[j % pois.length].name, heading: null } : null);
              f.tasks.push({ start: at(k), goal: at(k + 1 + Math.floor(pois.length / 2)), robot: "" });
              renderList(view);
              if (!pois.length) pick(view, k, "start");
            },
          },
          "Add task",
        ),
        h("button", { id: "start-session", type: "button", class: "primary", onclick: () => start(view) }, "Start session"),
      ),
      h("p", { class: "hint" }, pois.length ? "Pick each end from the points of interest, or “on map”: click (drag to give the heading)." : "This map has no points of interest: click each task's start and goal on the map (drag to give the heading)."),
    ),
  ];
}

// Pick a task's start or goal on the map: click (drag for the heading) or arrows + Enter.
function pick(view, i, end) {
  const m = view.app.map;
  const back = () => {
    m.tool = null;
    renderList(view);
    view.panel.querySelector(`[data-task="${i}"] .pick-${end}`)?.focus();
  };
  m.tool = pointTool(
    m,
    ([x, y], heading) => {
      const t = view.form.tasks[i];
      t[end] = { x: +x.toFixed(2), y: +y.toFixed(2), heading: heading ?? t[end]?.heading ?? null };
      view.app.announce(`task ${i + 1} ${end} at ${x.toFixed(1)}, ${y.toFixed(1)}${heading !== null ? `, heading ${heading * 45}°` : ""}`);
      if (end === "start" && !t.goal) return pick(view, i, "goal");
      back();
    },
    back,
  );
  view.app.notice(`Click task ${i + 1}'s ${end} on the map (drag to give the heading), or focus the map, move with the arrows and press Enter. Esc cancels.`);
  m.canvas.focus();
}

// One start at a time: a second press (a double click, Enter twice) while the first is planning
// would start a second session.
async function start(view) {
  if (view.starting) return;
  const f = view.form;
  const [strategy, policy] = (f.strategy || "deterministic").split(":");
  const robots = {};
  const tasks = [];
  for (const [i, t] of f.tasks.entries()) {
    if (!t.start || !t.goal) return view.app.showError(`Task ${i + 1} needs a start and a goal.`);
    let task;
    if (t.start.poi && t.goal.poi && t.start.heading == null && t.goal.heading == null) {
      task = { task_id: `${t.start.poi}->${t.goal.poi}#${i + 1}`, from: t.start.poi, to: t.goal.poi };
    } else {
      const asPose = (p) => (p.heading === null || p.heading === undefined ? { x: p.x, y: p.y } : { x: p.x, y: p.y, heading: p.heading });
      task = { task_id: `task-${i + 1}`, start: asPose(pose(view, t.start)), goal: asPose(pose(view, t.goal)) };
    }
    if (t.robot && view.app.may("fleet.assign")) robots[task.task_id] = [t.robot];
    tasks.push(task);
  }
  if (!tasks.length) return view.app.showError("Add at least one task.");
  const body = { spec_id: f.spec, strategy, budget: f.budget, tasks, robots };
  if (policy) body.policy = policy;
  const button = view.panel.querySelector("#start-session");
  const restore = markBusy([button], button, "Starting…");
  try {
    view.starting = true; // not view.busy: that marks the new session's buttons busy as it opens
    view.app.notice("Starting the session: planning every task…");
    const s = await view.app.api.post("/sessions", body);
    f.tasks = [];
    view.given = s; // the reply is the session with its first query
    await view.app.navigate(`/ui/sessions/${s.session_id}`);
  } catch (err) {
    view.app.notice(""); // it is not starting any more
    view.app.showError(describe(err));
  } finally {
    view.starting = false;
    restore();
  }
}
