// Learning sessions: start one, answer its queries (Figure 5.5 of the user study), review the result.

import { describe } from "./api.js";
import { h } from "./rules.js";

const COLOUR = { a: "#1565c0", b: "#ef6c00" };
// The strategy menu from GET /strategies: a strategy with a policy parameter gets one entry per policy.
const strategyOptions = (strategies) =>
  strategies.flatMap((s) => {
    const policy = s.params.find((p) => p.name === "policy");
    const label = `${s.label} (${s.thesis})`;
    return policy ? policy.choices.map((c) => [`${s.name}:${c}`, `${label}, ${c}`]) : [[s.name, label]];
  });
// A constraint label is "<rule id>[/lane<k>]/<kind>"; the rule it belongs to is what the map highlights.
export const ruleOf = (label) => label.replace(/(\/lane\d+)?\/[a-z_]+$/, "");
const fmt = (x, d = 2) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));

export class SessionsView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.canAnswer = app.may("session.answer");
    this.canStart = app.may("session.create");
    this.canAccept = app.may("session.accept");
    this.sessionId = null;
    this.view = null; // the pending-query reply
    this.status = null;
    this.report = null;
    this.picked = "a";
    this.mode = "list";
    this.tasks = [];
    this.busy = false;
  }

  async show() {
    this.mode = this.sessionId ? this.mode : "list";
    if (this.mode === "list") await this.showList();
    else await this.refresh();
  }

  async showList() {
    this.mode = "list";
    this.app.map.tool = null;
    const [sessions, specs] = await Promise.all([this.app.api.get("/sessions"), this.app.api.get("/specs")]);
    this.strategies ??= await this.app.api.get("/strategies");
    this.specs = specs;
    const spec = specs.find((s) => s.spec_id === this.formSpec) || specs[0];
    this.formSpec = spec?.spec_id;
    if (spec) await this.app.showMap(spec.map_hash);
    const pois = this.app.map.grid?.points_of_interest || [];
    this.renderList(sessions, pois);
    this.mapLayers();
  }

  renderList(sessions, pois) {
    const rows = sessions.map((s) =>
      h(
        "li",
        { "data-session": s.session_id },
        h("button", { class: "link", onclick: () => this.open(s.session_id) }, s.session_id),
        ` ${s.spec_id} v${s.spec_version}, ${s.strategy}, ${s.iteration}/${s.budget} answers${s.done ? ", done" : ""}`,
      ),
    );
    const kids = [h("h2", {}, "Learning sessions"), h("ul", { id: "session-list" }, rows.length ? rows : h("li", {}, "none yet"))];
    if (this.canStart && this.specs.length) {
      const poiOpts = (sel) => pois.map((p) => h("option", { value: p.name, selected: p.name === sel }, p.name));
      const taskRows = this.tasks.map((t, i) =>
        h(
          "li",
          { class: "task-row" },
          h("select", { class: "task-from", onchange: (e) => (t.from = e.target.value) }, poiOpts(t.from)),
          " → ",
          h("select", { class: "task-to", onchange: (e) => (t.to = e.target.value) }, poiOpts(t.to)),
          h("input", {
            class: "task-robot",
            placeholder: "robot id (optional)",
            value: t.robot || "",
            onchange: (e) => (t.robot = e.target.value.trim()),
          }),
          h("button", { class: "link", onclick: () => (this.tasks.splice(i, 1), this.renderList(sessions, pois)) }, "×"),
        ),
      );
      kids.push(
        h("h3", {}, "Start a session"),
        h(
          "div",
          { class: "form" },
          h(
            "label",
            {},
            "Specification ",
            h(
              "select",
              {
                id: "session-spec",
                onchange: (e) => {
                  this.formSpec = e.target.value;
                  this.tasks = [];
                  this.showList();
                },
              },
              this.specs.map((s) => h("option", { value: s.spec_id, selected: s.spec_id === this.formSpec }, s.spec_id)),
            ),
          ),
          h(
            "label",
            {},
            "Strategy ",
            h(
              "select",
              { id: "session-strategy" },
              strategyOptions(this.strategies).map(([v, l]) => h("option", { value: v }, l)),
            ),
          ),
          h("label", {}, "Queries (K) ", h("input", { id: "session-budget", type: "number", min: 1, value: 10 })),
          h("ul", { id: "task-rows" }, taskRows),
          h(
            "button",
            {
              id: "add-task",
              onclick: () => {
                const k = this.tasks.length;
                this.tasks.push({ from: pois[k % pois.length]?.name, to: pois[(k + 1 + Math.floor(pois.length / 2)) % pois.length]?.name });
                this.renderList(sessions, pois);
              },
            },
            "Add task",
          ),
          h("button", { id: "start-session", class: "primary", onclick: () => this.start() }, "Start session"),
        ),
      );
    }
    this.panel.replaceChildren(...kids);
  }

  async start() {
    const [strategy, policy] = this.panel.querySelector("#session-strategy").value.split(":");
    const robots = {};
    const tasks = this.tasks.map((t, i) => {
      const id = `${t.from}->${t.to}#${i + 1}`;
      if (t.robot) robots[id] = [t.robot];
      return { task_id: id, from: t.from, to: t.to };
    });
    const body = {
      spec_id: this.panel.querySelector("#session-spec").value,
      strategy,
      budget: Number(this.panel.querySelector("#session-budget").value),
      tasks,
      robots,
    };
    if (policy) body.policy = policy;
    try {
      this.busy = true;
      this.app.notice("Starting the session: planning every task…");
      const s = await this.app.api.post("/sessions", body);
      this.tasks = [];
      this.sessionId = s.session_id;
      await this.show_(s); // the reply is the session with its first query
    } catch (err) {
      this.app.showError(describe(err));
    } finally {
      this.busy = false;
    }
  }

  async open(sessionId) {
    this.app.notice("");
    this.sessionId = sessionId;
    this.mode = "query";
    await this.refresh();
  }

  // Fetch the session's state once (on opening it or after a resync).
  async refresh() {
    await this.show_(await this.app.api.get(`/sessions/${this.sessionId}`));
  }

  // The rules of a spec version, fetched once per version.
  async rulesOf(specId, version) {
    this.specCache ??= new Map();
    const key = `${specId}@${version}`;
    if (!this.specCache.has(key)) this.specCache.set(key, await this.app.api.get(`/specs/${specId}/versions/${version}`));
    return this.specCache.get(key);
  }

  // Show a session state the server sent (a reply or a push); a finished session shows its result.
  async show_(status) {
    const spec = await this.rulesOf(status.spec_id, status.spec_version);
    this.status = status;
    this.features = spec.geojson.features;
    await this.app.showMap(spec.map_hash);
    if (status.done || !status.pending || this.mode === "result") {
      this.mode = "result";
      const sid = status.session_id;
      [this.report, this.revised] = await Promise.all([
        this.app.api.get(`/sessions/${sid}/report`),
        this.app.api.get(`/sessions/${sid}/revised-spec`),
      ]);
      this.renderResult();
    } else {
      this.mode = "query";
      this.picked = "a";
      this.renderQuery();
    }
  }

  // A push notice carries the session's new state: another answer, a new query, an acceptance.
  async onEvent(body) {
    if (body.session_id !== this.sessionId || this.app.current !== "sessions") return;
    if (this.mode === "list") return;
    if (this.mode === "query" && this.status && body.iteration === this.status.iteration && !body.done) return;
    await this.show_(body.view);
  }

  async answer(choice) {
    const q = this.status?.pending;
    if (!q || this.busy || !this.canAnswer) return;
    this.busy = true;
    this.panel.querySelectorAll(".answer").forEach((b) => (b.disabled = true));
    try {
      const next = await this.app.api.post(`/sessions/${this.sessionId}/answers`, { iteration: q.iteration, choice });
      this.app.notice(`Answer ${q.iteration} recorded.`);
      await this.show_(next); // the reply carries the next query
    } catch (err) {
      this.app.showError(describe(err));
      this.panel.querySelectorAll(".answer").forEach((b) => (b.disabled = false));
    } finally {
      this.busy = false;
    }
  }

  pick(which) {
    this.picked = which;
    this.renderQuery();
  }

  mapLayers(paths = [], tasks = [], lit = new Set(), colour = "#7a1fa2") {
    const m = this.app.map;
    m.layers = { rules: this.mode === "list" ? [] : this.features || [], pois: m.grid?.points_of_interest || [], tasks, paths, draft: null };
    m.highlight = { rules: lit, colour, selected: null, errors: new Set() };
    m.redraw();
  }

  progress() {
    const s = this.status;
    const r = this.mode === "result" ? this.report : null;
    return h(
      "p",
      { id: "progress" },
      `Iteration ${Math.min(s.iteration + (s.pending ? 1 : 0), s.budget)} of ${s.budget}`,
      r ? ` · tasks converged ${r.tasks_converged} of ${r.tasks.length}` : "",
      s.closed ? ` · ended: ${s.closed}` : "",
      h("span", { class: "hint" }, " (a task has converged when the learned weights pick its approved path)"),
    );
  }

  renderQuery() {
    const s = this.status;
    const q = s.pending;
    const card = (which) => {
      const p = q[which];
      return h(
        "div",
        {
          class: `candidate ${this.picked === which ? "picked" : ""}`,
          id: `path-${which}`,
          style: `border-color: ${COLOUR[which]}`,
          onclick: () => this.pick(which),
        },
        h("h3", { style: `color: ${COLOUR[which]}` }, `Path ${which.toUpperCase()}`),
        h("p", { class: "duration" }, `${fmt(p.travel_time, 1)} s`),
        h("p", {}, p.violations.length ? "Violates:" : "Violates no rule"),
        h("ul", { class: "violations" }, p.violations.map((v) => h("li", {}, v))),
      );
    };
    const a = q.a.poses.map((p) => [p[0], p[1]]);
    const b = q.b.poses.map((p) => [p[0], p[1]]);
    const other = this.picked === "a" ? "b" : "a";
    this.mapLayers(
      [
        { points: other === "a" ? a : b, colour: COLOUR[other], width: 3, alpha: 0.45, label: other.toUpperCase() },
        { points: this.picked === "a" ? a : b, colour: COLOUR[this.picked], width: 4, label: this.picked.toUpperCase() },
      ],
      [{ start: a[0], goal: a[a.length - 1], label: q.task_id }],
      new Set(q[this.picked].violations.map((v) => ruleOf(v))),
      COLOUR[this.picked],
    );
    this.litLabels = q[this.picked].violations;
    const buttons = this.canAnswer
      ? h(
          "div",
          { class: "answers" },
          h("button", { class: "answer primary", id: "prefer-a", onclick: () => this.answer("a") }, "Prefer A (A)"),
          h("button", { class: "answer primary", id: "prefer-b", onclick: () => this.answer("b") }, "Prefer B (B)"),
          h("button", { class: "answer", id: "same", onclick: () => this.answer("same") }, "About the same (S)"),
        )
      : h("p", { class: "muted" }, "Your role can watch this session but not answer.");
    this.panel.replaceChildren(
      h("button", { class: "link", onclick: () => ((this.sessionId = null), this.showList()) }, "← all sessions"),
      h("h2", {}, `Session ${s.session_id}`),
      h("p", { class: "muted" }, `${this.strategyLabel(s)} on ${s.spec_id} v${s.spec_version}`),
      this.progress(),
      h("p", { id: "query-task" }, `Query ${q.iteration}: task ${q.task_id} — which path should the robot drive?`),
      h("div", { class: "candidates" }, card("a"), card("b")),
      buttons,
      h("p", { class: "hint" }, "Click a path to see the rules it violates on the map. Keys: A, B, S."),
    );
  }

  renderResult() {
    const s = this.status;
    const r = this.report;
    const rev = this.revised;
    const row = (x) =>
      h(
        "tr",
        { "data-constraint": x.label, title: x.words },
        h("td", {}, `${x.rule_name} (${x.kind})`),
        h("td", {}, x.status),
        h("td", { class: "num" }, x.weight === null ? "–" : fmt(x.weight, 3)),
        h(
          "td",
          { class: "num" },
          x.interval
            ? `[${fmt(x.interval[0], 3)}, ${fmt(x.interval[1], 3)}]`
            : x.posterior_std !== null && x.posterior_std !== undefined
              ? `± ${fmt(x.posterior_std, 3)}`
              : "–",
        ),
        h("td", {}, x.words),
      );
    const ratio = (name, v) => h("tr", {}, h("td", {}, name), h("td", { class: "num" }, fmt(v.before, 3)), h("td", { class: "num" }, fmt(v.after, 3)));
    const taskRow = (t) =>
      h(
        "tr",
        {},
        h("td", {}, t.task_id),
        h("td", { class: "num" }, fmt(t.before.travel_time, 1)),
        h("td", { class: "num" }, fmt(t.after.travel_time, 1)),
        h("td", {}, t.changed ? `now breaks ${t.after.violations.join(", ") || "nothing"}` : "unchanged"),
      );
    const paths = r.tasks.flatMap((t) => [
      { points: t.before.poses, colour: "#546e7a", width: 3, dash: [6, 5], alpha: 0.8 },
      { points: t.after.poses, colour: "#2e7d32", width: 3.5 },
    ]);
    const tasks = r.tasks.map((t) => ({ start: t.after.poses[0], goal: t.after.poses[t.after.poses.length - 1], label: t.task_id }));
    const soft = new Set(rev.rules.filter((x) => x.status === "made soft").map((x) => x.rule_id));
    this.mapLayers(paths, tasks, soft, "#2e7d32");
    this.panel.replaceChildren(
      h("button", { class: "link", onclick: () => ((this.sessionId = null), this.showList()) }, "← all sessions"),
      h("h2", {}, `Result of session ${s.session_id}`),
      h("p", { class: "muted" }, `${this.strategyLabel(s)} on ${s.spec_id} v${s.spec_version}`),
      this.progress(),
      s.done ? "" : h("button", { class: "link", onclick: () => ((this.mode = "query"), this.refresh()) }, "back to the query"),
      rev.conflicts?.length ? h("p", { class: "warn" }, `Inconsistent answers dropped: ${rev.conflicts.join(", ")}`) : "",
      s.closed ? h("p", { id: "ended" }, `The session ended: ${s.closed}.`) : "",
      h("h3", {}, "Revised specification"),
      h(
        "table",
        { id: "revised" },
        h(
          "tr",
          {},
          ["rule", "status", "weight", rev.constraints.some((x) => x.interval) ? "interval" : "posterior sd", "what it means"].map(
            (c) => h("th", {}, c),
          ),
        ),
        rev.constraints.map(row),
      ),
      rev.regions?.length
        ? h(
            "div",
            { id: "regions" },
            h("h3", {}, "Most likely paths (equivalence regions)"),
            h(
              "table",
              {},
              h("tr", {}, ["task", "posterior", "duration (s)"].map((c) => h("th", {}, c))),
              rev.regions.map((g) =>
                h("tr", {}, h("td", {}, g.task_id), h("td", { class: "num" }, fmt(g.posterior, 3)), h("td", { class: "num" }, fmt(g.travel_time, 1))),
              ),
            ),
          )
        : "",
      h("h3", {}, "Before and after (thesis 5.2.4)"),
      h("table", { id: "ratios" }, h("tr", {}, ["", "before", "after"].map((c) => h("th", {}, c))), ratio("time ratio", r.time_ratio), ratio("entropy ratio", r.entropy_ratio)),
      h("h3", {}, "Each task's path"),
      h("p", { class: "hint" }, "Dashed grey: every rule obeyed; green: the revised specification."),
      h("table", { id: "task-changes" }, h("tr", {}, ["task", "before (s)", "after (s)", "change"].map((c) => h("th", {}, c))), r.tasks.map(taskRow)),
      this.canAccept
        ? h("button", { id: "accept", class: "primary", onclick: () => this.accept() }, "Accept as a new spec version")
        : h("p", { class: "muted" }, "A fleet manager accepts the revised specification."),
      h("p", { id: "accepted" }, this.accepted || ""),
    );
  }

  strategyLabel(s) {
    return s.params.policy ? `${s.strategy} (${s.params.policy})` : s.strategy;
  }

  async accept() {
    try {
      const v = await this.app.api.post(`/sessions/${this.sessionId}/accept`);
      this.accepted = `Accepted: ${v.spec_id} version ${v.version}. Robots on this specification get their new paths.`;
      this.renderResult();
    } catch (err) {
      this.app.showError(describe(err));
    }
  }

  key(e) {
    if (this.mode !== "query" || !this.status?.pending) return;
    const k = e.key.toLowerCase();
    if (k === "a" || k === "1") this.answer("a");
    else if (k === "b" || k === "2") this.answer("b");
    else if (k === "s" || k === "0" || k === "=") this.answer("same");
  }
}
