// Driving styles: every robot type's learned style (w_hat, k, t-error, demonstrations), its control
// set drawn (controlset.js), the styles being learned (stylejobs.js) and a comparison of the same task planned on the type's full and
// learned control sets.

import { describe } from "./api.js";
import { ControlSet } from "./controlset.js";
import { demoForm } from "./demos.js";
import { fill, h, keepFocus } from "./dom.js";
import { StyleJobs } from "./stylejobs.js";
import { pointTool } from "./tools.js";

const FULL = "#6a1b9a";
const LEARNED = "#c43e00";
const fmt = (x, digits = 2) => (x === null || x === undefined ? "∞" : Number(x).toFixed(digits));

export class StylesView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.styles = [];
    this.specs = [];
    this.result = null;
    this.jobs = new StyleJobs(this);
    this.controlSet = new ControlSet(this);
  }

  title() {
    return "Driving styles";
  }

  async show() {
    [this.styles, this.specs] = await Promise.all([this.app.api.get("/robot-types"), this.app.api.get("/specs")]);
    await this.jobs.load(); // after the styles: a job forgotten by a restart may have stored one
    await this.controlSet.load(this.styles);
    this.result = null;
    this.demoForm = null; // drawn anew, with the specifications of now
    const c = (this.choice ??= { spec: null, type: null, from: null, to: null });
    if (!this.specs.some((s) => s.spec_id === c.spec)) this.choice = { spec: this.specs[0]?.spec_id ?? null, type: c.type, from: null, to: null };
    await this.showSpec();
    if (this.app.current === "styles") this.render(); // else left before it was drawn
  }

  get spec() {
    return this.specs.find((s) => s.spec_id === this.choice.spec) || null;
  }

  get pois() {
    return this.app.map.grid?.points_of_interest || [];
  }

  // The map of the chosen specification, and ends on it: its first and last point of interest.
  async showSpec() {
    const spec = this.spec;
    const c = this.choice;
    if (!spec) return;
    await this.app.showMap(spec.map_hash);
    if (this.choice !== c) return; // another specification was chosen meanwhile
    const pois = this.pois;
    c.from ??= pois.length ? { poi: pois[0].name } : null;
    c.to ??= pois.length ? { poi: pois.at(-1).name } : null;
  }

  async chooseSpec(specId) {
    this.choice = { ...this.choice, spec: specId, from: null, to: null };
    this.result = null; // paths on another map
    await this.showSpec();
    if (this.choice.spec === specId) this.render(); // else a later choice draws
  }

  // Pick an end on the map: a click (or the arrows and Enter on the focused map).
  pick(end) {
    const m = this.app.map;
    const back = () => {
      m.tool = null;
      this.app.notice("");
      this.render();
      this.panel.querySelector(`#cmp-${end}-pick`)?.focus();
    };
    m.tool = pointTool(
      m,
      ([x, y]) => {
        this.choice[end] = { x: +x.toFixed(2), y: +y.toFixed(2) };
        this.result = null;
        back();
      },
      back,
    );
    this.app.notice(`Click the ${end === "from" ? "start" : "goal"} on the map, or focus the map, move with the arrows and press Enter. Esc cancels.`);
    m.canvas.focus();
  }

  table() {
    if (!this.styles.length)
      return h("p", { id: "no-styles" }, this.app.may("style.write") ? "No robot type has a driving style yet: learn one from demonstrations below." : "No robot type has a driving style yet. A fleet manager learns one from demonstrated drives.");
    const head = ["robot type", "version", "style", "w_hat (time, lon, lat)", "k", "connections", "t-error", "drives"];
    const table = h(
      "table",
      { id: "styles" },
      h("tr", {}, head.map((c) => h("th", { scope: "col" }, c))),
      this.styles.map((s) =>
        h(
          "tr",
          { "data-type": s.robot_type },
          h("td", {}, s.robot_type),
          h("td", { class: "num" }, `v${s.version}`),
          h("td", {}, s.name),
          h("td", { class: "num" }, s.weights.map((w) => fmt(w)).join(", ")),
          h("td", { class: "num" }, s.k),
          h("td", { class: "num" }, s.connections),
          h("td", { class: "num" }, fmt(s.t_error, 3)),
          h("td", { class: "num" }, s.demonstrations),
        ),
      ),
    );
    return h("div", { class: "scroll-x", tabindex: 0, role: "region", "aria-label": "driving styles" }, table); // eight columns: on a phone it scrolls, the page does not
  }

  // One end of the task: a point of interest, or the point picked on the map.
  end(key, label) {
    const v = this.choice[key];
    const id = `cmp-${key}`;
    const select = h(
      "select",
      { id, onchange: (e) => ((this.choice[key] = e.target.value ? { poi: e.target.value } : v), (this.result = null), this.render()) },
      v && !v.poi ? h("option", { value: "", selected: true }, `map point (${v.x.toFixed(1)}, ${v.y.toFixed(1)})`) : null,
      !v ? h("option", { value: "", selected: true }, "– pick it on the map –") : null,
      this.pois.map((p) => h("option", { value: p.name, selected: v?.poi === p.name }, p.name)),
    );
    return [
      h("label", { for: id }, label),
      " ",
      select,
      " ",
      h("button", { type: "button", id: `${id}-pick`, "aria-label": `Pick the ${key === "from" ? "start" : "goal"} on map`, onclick: () => this.pick(key) }, "on map"),
    ];
  }

  form() {
    if (!this.app.may("plan") || !this.styles.length || !this.specs.length) return null;
    const c = this.choice;
    c.type = this.styles.some((s) => s.robot_type === c.type) ? c.type : this.styles[0].robot_type;
    const spec = h(
      "select",
      { id: "cmp-spec", onchange: (e) => this.chooseSpec(e.target.value) },
      this.specs.map((s) => h("option", { value: s.spec_id, selected: s.spec_id === c.spec }, `${s.spec_id} v${s.version}`)),
    );
    const type = h(
      "select",
      { id: "cmp-type", onchange: (e) => ((c.type = e.target.value), (this.result = null), this.render()) },
      this.styles.map((s) => h("option", { value: s.robot_type, selected: s.robot_type === c.type }, s.robot_type)),
    );
    const go = h("button", { id: "cmp-go", type: "submit", class: "primary", disabled: !c.from || !c.to }, "Compare");
    return h(
      "form",
      {
        id: "compare",
        onsubmit: (e) => {
          e.preventDefault();
          this.compare();
        },
      },
      h("h3", {}, "Full and learned control set"),
      h("p", {}, h("label", { for: "cmp-spec" }, "Specification "), spec, " ", h("label", { for: "cmp-type" }, "Robot type "), type),
      h("p", {}, ...this.end("from", "From")),
      h("p", {}, ...this.end("to", "To")),
      this.pois.length ? null : h("p", { class: "hint" }, "This map has no points of interest: pick the start and the goal on the map."),
      h("p", {}, go),
    );
  }

  async compare() {
    const c = this.choice;
    const at = (v) => (v.poi ? this.pois.find((p) => p.name === v.poi) : v);
    const task = c.from.poi && c.to.poi ? { from: c.from.poi, to: c.to.poi } : { start: { x: at(c.from).x, y: at(c.from).y }, goal: { x: at(c.to).x, y: at(c.to).y } };
    const body = { spec_id: c.spec, robot_type: c.type, tasks: [task] };
    try {
      this.result = await this.app.api.post("/plan/compare", body);
    } catch (err) {
      this.result = null;
      this.app.showError(describe(err));
      return this.render();
    }
    this.render();
    const [full, learned] = this.result.sets;
    this.app.announce(`Learned set ${fmt(learned.total_travel_time, 1)} s against full set ${fmt(full.total_travel_time, 1)} s.`);
  }

  outcome() {
    const r = this.result;
    if (!r) return null;
    const rows = r.sets.map((s) =>
      h(
        "tr",
        { "data-set": s.control_set },
        h("td", { style: `color: ${s.control_set === "full" ? FULL : LEARNED}; font-weight: 600` }, s.control_set),
        h("td", { class: "num" }, s.edges.toLocaleString()),
        h("td", { class: "num duration" }, `${fmt(s.total_travel_time, 1)} s`),
        h("td", { class: "num" }, fmt(s.paths[0]?.cost, 1)),
      ),
    );
    return h(
      "div",
      { id: "compare-result" },
      h("table", {}, h("tr", {}, ["control set", "edges", "duration", "cost"].map((c) => h("th", { scope: "col" }, c))), rows),
      h("p", { class: "muted" }, `Learned / full duration: ${r.time_ratio.map((x) => fmt(x, 3)).join(", ")}; t-error of the set ${fmt(r.t_error, 3)} (worst case on its neighbourhood).`),
    );
  }

  render() {
    const m = this.app.map;
    m.clear();
    m.layers.pois = this.pois;
    const at = (v) => (v?.poi ? this.pois.find((p) => p.name === v.poi) : v);
    const [a, b] = [at(this.choice?.from), at(this.choice?.to)];
    m.layers.tasks = a || b ? [{ start: a && [a.x, a.y], goal: b && [b.x, b.y], label: "task" }] : [];
    if (this.result)
      m.layers.paths = this.result.sets.map((s, i) => ({
        points: s.paths[0]?.poses || [],
        colour: s.control_set === "full" ? FULL : LEARNED,
        width: 3.5,
        halo: true,
        offset: i * 3,
        label: s.control_set,
      }));
    m.redraw();
    const focused = document.activeElement;
    fill(this.panel, h("h2", {}, "Driving styles"), this.table(), this.controlSet.el, this.jobs.el, this.form(), this.outcome(), demoForm(this));
    keepFocus(this.panel, focused);
  }
}
