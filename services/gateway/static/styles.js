// Driving styles: every robot type's learned style (w_hat, k, t-error, demonstrations) and a
// comparison of the same task planned on the type's full and learned control sets.

import { h, fill } from "./dom.js";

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
  }

  title() {
    return "Driving styles";
  }

  async show() {
    [this.styles, this.specs] = await Promise.all([this.app.api.get("/robot-types"), this.app.api.get("/specs")]);
    this.result = null;
    if (this.specs[0]) await this.app.showMap(this.specs[0].map_hash);
    this.render();
  }

  table() {
    if (!this.styles.length)
      return h("p", {}, "No robot type has a driving style yet. A fleet manager stores one with PUT /robot-types/<type>/style or learns one from demonstrations.");
    const head = ["robot type", "version", "style", "w_hat (time, lon, lat)", "k", "connections", "t-error", "drives"];
    return h(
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
  }

  form() {
    if (!this.app.may("plan") || !this.styles.length || !this.specs.length) return null;
    const spec = h("select", { id: "cmp-spec" }, this.specs.map((s) => h("option", { value: s.spec_id }, `${s.spec_id} v${s.version}`)));
    const type = h("select", { id: "cmp-type" }, this.styles.map((s) => h("option", { value: s.robot_type }, s.robot_type)));
    const pois = this.app.map.grid?.points_of_interest || [];
    const place = (id, k) =>
      h("select", { id }, pois.map((p, i) => h("option", { value: p.name, selected: i === k }, p.name)));
    const from = place("cmp-from", 0);
    const to = place("cmp-to", pois.length - 1);
    const go = h("button", { id: "cmp-go", type: "submit", class: "primary" }, "Compare");
    return h(
      "form",
      {
        id: "compare",
        onsubmit: (e) => {
          e.preventDefault();
          this.compare(spec.value, type.value, from.value, to.value);
        },
      },
      h("h3", {}, "Full and learned control set"),
      h("p", {}, h("label", { for: "cmp-spec" }, "Specification "), spec, " ", h("label", { for: "cmp-type" }, "Robot type "), type),
      h("p", {}, h("label", { for: "cmp-from" }, "From "), from, " ", h("label", { for: "cmp-to" }, "to "), to, " ", go),
    );
  }

  async compare(specId, robotType, from, to) {
    const body = { spec_id: specId, robot_type: robotType, tasks: [{ from, to }] };
    this.result = await this.app.api.post("/plan/compare", body);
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
    m.layers.pois = m.grid?.points_of_interest || [];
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
    fill(this.panel, h("h2", {}, "Driving styles"), this.table(), this.form(), this.outcome());
  }
}
