// Learning sessions: the list, the start form (tasks between points of interest or points
// clicked on the map, a heading by dragging), and one session at /ui/sessions/<id>: its query
// (query.js) or, once done, its result (result.js).

import { describe } from "./api.js";
import { h } from "./dom.js";
import { askLeave, startCorrecting, unsentWork } from "./correct.js";
import { newerVersion } from "./proposals.js";
import { queryLayers, renderQuery } from "./query.js";

// "7/10 answers"; answers past K confirmed a doubtful last answer
const answerWords = (n, budget) =>
  n <= budget ? `${n}/${budget} answers` : `${n} answers (K = ${budget}, and ${n - budget} to confirm a doubtful answer)`;
import { renderResult } from "./result.js";
import { pointTool } from "./tools.js";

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
// A constraint label is "<rule id>[/lane<k>]/<kind>"; the rule it belongs to is what the map highlights.
export const ruleOf = (label) => label.replace(/(\/lane\d+)?\/[a-z_]+$/, "");
const HEADINGS = [null, 0, 1, 2, 3, 4, 5, 6, 7];
const headingText = (k) => (k === null || k === undefined ? "any heading" : `${k * 45}°${["  (+x)", "", " (+y)", "", " (−x)", "", " (−y)", ""][k]}`);

export class SessionsView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.canAnswer = app.may("session.answer");
    this.canStart = app.may("session.create");
    this.canAccept = app.may("session.accept");
    this.sessionId = null;
    this.listed = null;
    this.status = null;
    this.mode = "list";
    this.form = { spec: null, strategy: null, budget: 10, tasks: [] };
    // The iteration whose answer (or correction) is on its way. Its push often comes before its
    // reply and shows the next query: that one may be answered at once, only this one not again.
    this.answering = null;
    this.specCache = new Map();
  }

  title() {
    return this.sessionId ? `Session ${this.sessionId}` : "Sessions";
  }

  // A correction drawn and not sent, a proposal being edited: leaving asks (app.guard).
  get unsaved() {
    return unsentWork(this) !== null;
  }

  keeps = (next) => next.view === "sessions" && next.session === this.sessionId;
  askDiscard = () => askLeave(this);
  discard() {
    [this.fix, this.queryMode, this.editing, this.editForm] = [null, "compare", null, null];
  }

  async show(route = {}) {
    if (!route.session) {
      this.sessionId = null;
      return this.showList();
    }
    if (this.sessionId !== route.session) {
      this.preview = null;
      this.editing = this.editForm = null; // another session's proposal edit or correction
      this.fix = null;
      this.queryMode = "compare";
      this.answering = null; // an answer to the other session's query is no answer to this one's
    }
    this.sessionId = route.session;
    const given = this.given?.session_id === route.session ? this.given : null;
    this.given = null;
    await this.present(given || (await this.app.api.get(`/sessions/${route.session}`)));
  }

  // The list and the start form. `listed` is the spec the form was last drawn for, null while it is
  // being drawn: a drawing replaces the form's inputs, so typing waits for it.
  async showList() {
    this.mode = "list";
    this.listed = null;
    const [sessions, specs] = await Promise.all([this.app.api.get("/sessions"), this.app.api.get("/specs")]);
    this.strategies ??= await this.app.api.get("/strategies");
    if (this.app.current !== "sessions") return; // left before it was drawn: the view shown now is drawn, not this one
    this.specs = specs;
    this.sessions = sessions;
    const spec = specs.find((s) => s.spec_id === this.form.spec) || specs[0];
    this.form.spec = spec?.spec_id ?? null;
    this.form.strategy ??= strategyOptions(this.strategies)[0]?.[0];
    if (spec) {
      await this.app.showMap(spec.map_hash);
      if (this.app.current !== "sessions") return;
      this.features = spec.geojson.features;
    }
    this.renderList();
    this.listed = this.form.spec;
  }

  get pois() {
    return this.app.map.grid?.points_of_interest || [];
  }

  // A task end as a pose: a point of interest's position, or the point picked on the map.
  pose(end) {
    if (!end) return null;
    if (end.poi) {
      const p = this.pois.find((q) => q.name === end.poi);
      return p ? { x: p.x, y: p.y, heading: end.heading ?? null } : null;
    }
    return { x: end.x, y: end.y, heading: end.heading ?? null };
  }

  listLayers() {
    const m = this.app.map;
    m.clear();
    m.layers.rules = this.features || [];
    m.layers.pois = this.pois;
    m.layers.tasks = this.form.tasks.map((t, i) => {
      const a = this.pose(t.start);
      const b = this.pose(t.goal);
      return { start: a && [a.x, a.y], goal: b && [b.x, b.y], startHeading: a?.heading, goalHeading: b?.heading, label: `task ${i + 1}` };
    });
    m.redraw();
  }

  renderList() {
    const rows = this.sessions.map((s) =>
      h(
        "li",
        { "data-session": s.session_id },
        h("a", { href: `/ui/sessions/${s.session_id}`, onclick: (e) => (e.preventDefault(), this.app.navigate(`/ui/sessions/${s.session_id}`)) }, s.session_id),
        ` ${s.spec_id} v${s.spec_version}, ${s.strategy}, ${answerWords(s.iteration, s.budget)}${STATE_WORDS[s.state](s)}`,
      ),
    );
    const kids = [h("h2", {}, "Learning sessions"), h("ul", { id: "session-list" }, rows.length ? rows : h("li", {}, "none yet"))];
    if (this.canStart && this.specs.length) kids.push(...this.startForm());
    this.panel.replaceChildren(...kids);
    this.listLayers();
  }

  endControls(t, i, end) {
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
          this.listLayers();
        },
      },
      v && !v.poi ? h("option", { value: "", selected: true }, `map point (${v.x.toFixed(1)}, ${v.y.toFixed(1)})`) : null,
      this.pois.map((p) => h("option", { value: p.name, selected: v?.poi === p.name }, p.name)),
    );
    return h(
      "div",
      { class: "task-end" },
      h("label", { for: id }, label),
      select,
      h("button", { type: "button", class: `pick-${end}`, "aria-label": `Pick task ${i + 1} ${end} on map`, onclick: () => this.pick(i, end) }, "on map"),
      h("label", { for: `${id}-heading`, class: "sr-only" }, `Task ${i + 1} ${end} heading`),
      h(
        "select",
        { id: `${id}-heading`, class: "heading", onchange: (e) => ((t[end] = { ...(t[end] || {}), heading: e.target.value === "" ? null : Number(e.target.value) }), this.listLayers()) },
        HEADINGS.map((k) => h("option", { value: k ?? "", selected: (v?.heading ?? null) === k }, headingText(k))),
      ),
    );
  }

  startForm() {
    const f = this.form;
    const taskRows = f.tasks.map((t, i) =>
      h(
        "li",
        { class: "task-row", "data-task": i },
        h(
          "fieldset",
          {},
          h("legend", {}, `Task ${i + 1}`),
          this.endControls(t, i, "start"),
          this.endControls(t, i, "goal"),
          h(
            "div",
            { class: "task-end" },
            h("label", { for: `task-${i}-robot` }, "Robot"),
            h("input", { id: `task-${i}-robot`, class: "task-robot", placeholder: "optional", value: t.robot || "", oninput: (e) => (t.robot = e.target.value.trim()) }),
            h("button", { type: "button", class: "link", "aria-label": `Remove task ${i + 1}`, onclick: () => (f.tasks.splice(i, 1), this.renderList()) }, "remove"),
          ),
        ),
      ),
    );
    const pois = this.pois;
    return [
      h("h3", {}, "Start a session"),
      h(
        "div",
        { class: "form" },
        h("label", { for: "session-spec" }, "Specification"),
        h(
          "select",
          { id: "session-spec", onchange: (e) => ((f.spec = e.target.value), (f.tasks = []), this.showList()) },
          this.specs.map((s) => h("option", { value: s.spec_id, selected: s.spec_id === f.spec }, s.spec_id)),
        ),
        h("label", { for: "session-strategy" }, "Strategy"),
        h(
          "select",
          { id: "session-strategy", onchange: (e) => (f.strategy = e.target.value) },
          strategyOptions(this.strategies).map(([v, l]) => h("option", { value: v, selected: v === f.strategy }, l)),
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
                this.renderList();
                if (!pois.length) this.pick(k, "start");
              },
            },
            "Add task",
          ),
          h("button", { id: "start-session", type: "button", class: "primary", onclick: () => this.start() }, "Start session"),
        ),
        h("p", { class: "hint" }, pois.length ? "Pick each end from the points of interest, or “on map”: click (drag to give the heading)." : "This map has no points of interest: click each task's start and goal on the map (drag to give the heading)."),
      ),
    ];
  }

  // Pick a task's start or goal on the map: click (drag for the heading) or arrows + Enter.
  pick(i, end) {
    const m = this.app.map;
    const back = () => {
      m.tool = null;
      this.renderList();
      this.panel.querySelector(`[data-task="${i}"] .pick-${end}`)?.focus();
    };
    m.tool = pointTool(
      m,
      ([x, y], heading) => {
        const t = this.form.tasks[i];
        t[end] = { x: +x.toFixed(2), y: +y.toFixed(2), heading: heading ?? t[end]?.heading ?? null };
        this.app.announce(`task ${i + 1} ${end} at ${x.toFixed(1)}, ${y.toFixed(1)}${heading !== null ? `, heading ${heading * 45}°` : ""}`);
        if (end === "start" && !t.goal) return this.pick(i, "goal");
        back();
      },
      back,
    );
    this.app.notice(`Click task ${i + 1}'s ${end} on the map (drag to give the heading), or focus the map, move with the arrows and press Enter. Esc cancels.`);
    m.canvas.focus();
  }

  async start() {
    const f = this.form;
    const [strategy, policy] = (f.strategy || "deterministic").split(":");
    const robots = {};
    const tasks = [];
    for (const [i, t] of f.tasks.entries()) {
      if (!t.start || !t.goal) return this.app.showError(`Task ${i + 1} needs a start and a goal.`);
      let task;
      if (t.start.poi && t.goal.poi && t.start.heading == null && t.goal.heading == null) {
        task = { task_id: `${t.start.poi}->${t.goal.poi}#${i + 1}`, from: t.start.poi, to: t.goal.poi };
      } else {
        const pose = (p) => (p.heading === null || p.heading === undefined ? { x: p.x, y: p.y } : { x: p.x, y: p.y, heading: p.heading });
        task = { task_id: `task-${i + 1}`, start: pose(this.pose(t.start)), goal: pose(this.pose(t.goal)) };
      }
      if (t.robot) robots[task.task_id] = [t.robot];
      tasks.push(task);
    }
    if (!tasks.length) return this.app.showError("Add at least one task.");
    const body = { spec_id: f.spec, strategy, budget: f.budget, tasks, robots };
    if (policy) body.policy = policy;
    try {
      this.app.notice("Starting the session: planning every task…");
      const s = await this.app.api.post("/sessions", body);
      f.tasks = [];
      this.given = s; // the reply is the session with its first query
      await this.app.navigate(`/ui/sessions/${s.session_id}`);
    } catch (err) {
      this.app.notice(""); // it is not starting any more
      this.app.showError(describe(err));
    }
  }

  // The rules of a spec version, fetched once per version.
  async rulesOf(specId, version) {
    const key = `${specId}@${version}`;
    if (!this.specCache.has(key)) this.specCache.set(key, await this.app.api.get(`/specs/${specId}/versions/${version}`));
    return this.specCache.get(key);
  }

  // Show a session state the server sent (a reply or a push); a finished session shows its result.
  // Answer replies and push notices can overlap, and presenting a state waits for the server
  // (rules, map, report): a state older than one already asked for is dropped, and a
  // presentation overtaken by a newer one stops at its next wait instead of drawing stale data.
  async present(status) {
    const rank = 2 * status.iteration + (status.done ? 1 : 0);
    const newest = this.newest?.sid === status.session_id ? this.newest.rank : -1;
    if (rank < newest) return;
    const turn = (this.turn = (this.turn ?? 0) + 1);
    this.newest = { sid: status.session_id, rank };
    const stale = () => turn !== this.turn || this.app.current !== "sessions"; // overtaken, or another view shown
    const spec = await this.rulesOf(status.spec_id, status.spec_version);
    if (stale()) return;
    this.status = status;
    this.features = spec.geojson.features;
    await this.app.showMap(spec.map_hash);
    if (stale()) return;
    if (status.done || !status.pending) {
      this.mode = "result";
      const sid = status.session_id;
      const [report, revised] = await Promise.all([this.app.api.get(`/sessions/${sid}/report`), this.app.api.get(`/sessions/${sid}/revised-spec`)]);
      if (stale()) return;
      [this.report, this.revised] = [report, revised];
      await renderResult(this);
    } else {
      this.mode = "query";
      this.picked ??= "a";
      if (this.app.may("session.modify")) {
        const latest = (await this.app.api.get(`/specs/${status.spec_id}/versions`)).at(-1)?.version;
        if (stale()) return;
        this.latestVersion = latest;
      }
      renderQuery(this);
    }
    document.title = `Session ${status.session_id} — prefleet`;
  }

  // A push notice carries the session's new state: another answer, a new query, an accept, a close.
  async onEvent(body) {
    if (body.session_id !== this.sessionId || this.app.current !== "sessions" || this.mode === "list") return;
    if (this.status && body.iteration < this.status.iteration) return; // an older state, arrived late
    const v = body.view;
    const same = this.status && body.iteration === this.status.iteration && v?.spec_version === this.status.spec_version && JSON.stringify(v?.proposals) === JSON.stringify(this.status.proposals);
    if (this.mode === "query" && same && !body.done) return; // nothing new: another answer to this query's state
    if (this.mode === "result" && this.preview) return; // do not pull the preview away from under the manager
    this.app.notice(body.what === "answered" && body.done ? "The last query was answered." : "");
    await this.present(body.view);
  }

  onSpec(note) {
    newerVersion(this, note);
  }

  async answer(choice) {
    const q = this.status?.pending;
    if (!q || this.answering === q.iteration || !this.canAnswer) return;
    this.answering = q.iteration;
    this.panel.querySelectorAll(".answer").forEach((b) => (b.disabled = true));
    try {
      const next = await this.app.api.post(`/sessions/${this.sessionId}/answers`, { iteration: q.iteration, choice });
      this.app.notice(`Answer ${q.iteration} recorded.`);
      this.picked = "a";
      await this.present(next); // the reply carries the next query
    } catch (err) {
      this.app.showError(describe(err));
      if (this.status?.pending?.iteration === q.iteration) this.panel.querySelectorAll(".answer").forEach((b) => (b.disabled = false));
    } finally {
      if (this.answering === q.iteration) this.answering = null;
    }
  }

  rerender() {
    if (this.mode === "query" && this.status?.pending) renderQuery(this);
  }

  // The current page again (a query or a result), as it is.
  rerenderAny() {
    if (this.mode === "result") return renderResult(this);
    this.rerender();
  }

  layers() {
    if (this.mode === "query" && this.status?.pending) queryLayers(this);
  }

  strategyLabel(s) {
    return s.params.policy ? `${s.strategy} (${s.params.policy})` : s.strategy;
  }

  key(e) {
    if (this.mode !== "query" || !this.status?.pending) return;
    const k = e.key.toLowerCase();
    if (this.queryMode === "correct") {
      if (e.key === "Escape") this.app.map.tool?.key?.(e);
      else if (e.key === "Enter" && e.target === document.body) this.app.map.tool?.enter?.(e);
      return;
    }
    const single = !this.status.pending.b;
    if (k === "c" && this.canAnswer) {
      e.preventDefault();
      startCorrecting(this);
    } else if (single) {
      if (k === "f") this.answer("fine");
    } else if (k === "a" || k === "1") this.answer("a");
    else if (k === "b" || k === "2") this.answer("b");
    else if (k === "s" || k === "0" || k === "=") this.answer("same");
  }
}
