// Map & rules: view a specification; fleet managers draw, move and delete rules, save versions,
// compare two versions and revert.

import { describe } from "./api.js";
import { pointInRing, RULE_COLOURS, ringOf } from "./mapview.js";

const KINDS = ["one_way_road", "two_way_road", "speed_limit_zone", "avoid_zone"];
const h = (tag, attrs = {}, ...kids) => {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else if (v !== false && v !== null && v !== undefined) el.setAttribute(k, v === true ? "" : v);
  }
  for (const kid of kids.flat()) el.append(kid instanceof Node ? kid : document.createTextNode(String(kid)));
  return el;
};
export { h };

export class RulesView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.canEdit = app.may("spec.write");
    this.spec = null; // the version shown: {spec_id, version, map_hash, geojson, ...}
    this.features = [];
    this.selected = null;
    this.errors = new Map(); // feature index -> server message
    this.mode = "select";
    this.draft = null;
    this.dirty = false;
    this.newKind = "one_way_road";
  }

  async show(specId) {
    const specs = await this.app.api.get("/specs");
    const id = specId || this.spec?.spec_id || specs[0]?.spec_id;
    this.specs = specs;
    if (id) await this.load(id);
    else this.render();
    this.app.map.tool = this.canEdit ? this.tool() : null;
    this.layers();
  }

  async load(specId, version) {
    const path = version ? `/specs/${specId}/versions/${version}` : `/specs/${specId}`;
    this.spec = await this.app.api.get(path);
    this.features = structuredClone(this.spec.geojson.features);
    this.selected = null;
    this.errors.clear();
    this.dirty = false;
    this.history = await this.app.api.get(`/specs/${specId}/versions`);
    await this.app.showMap(this.spec.map_hash);
    this.render();
    this.layers();
  }

  layers() {
    const m = this.app.map;
    m.layers = { rules: this.features, pois: m.grid?.points_of_interest || [], tasks: [], paths: [], draft: this.draft };
    m.highlight = { rules: new Set(), colour: "#7a1fa2", selected: this.selected, errors: new Set(this.errors.keys()) };
    m.redraw();
  }

  tool() {
    return {
      down: (pt, ev) => {
        if (this.mode === "draw") {
          this.addVertex(pt);
          return true;
        }
        const i = this.hit(pt);
        this.select(i);
        if (i === null) return false;
        this.moving = { from: pt, ring: structuredClone(ringOf(this.features[i])) };
        return true;
      },
      move: (pt) => {
        if (!this.moving || this.selected === null) return;
        const [dx, dy] = [pt[0] - this.moving.from[0], pt[1] - this.moving.from[1]];
        this.features[this.selected].geometry.coordinates[0] = this.moving.ring.map(([x, y]) => [
          +(x + dx).toFixed(3),
          +(y + dy).toFixed(3),
        ]);
        this.changed(false);
      },
      up: () => {
        if (this.moving) this.changed();
        this.moving = null;
      },
      dblclick: () => {
        if (this.mode === "draw") this.finishDraft();
      },
    };
  }

  hit(pt) {
    for (let i = this.features.length - 1; i >= 0; i--) if (pointInRing(pt, ringOf(this.features[i]))) return i;
    return null;
  }

  select(i) {
    this.selected = i;
    this.render();
    this.layers();
  }

  changed(rerender = true) {
    this.dirty = true;
    if (rerender) this.render();
    this.layers();
  }

  addVertex(pt) {
    const p = [+pt[0].toFixed(2), +pt[1].toFixed(2)];
    if (this.draft?.length >= 3) {
      const [sx, sy] = this.app.map.toScreen(this.draft[0]);
      const [qx, qy] = this.app.map.toScreen(p);
      if (Math.hypot(sx - qx, sy - qy) < 8) return this.finishDraft();
    }
    this.draft = [...(this.draft || []), p];
    this.layers();
  }

  finishDraft() {
    const pts = (this.draft || []).filter((p, i, a) => i === 0 || p[0] !== a[i - 1][0] || p[1] !== a[i - 1][1]);
    this.draft = null;
    this.mode = "select";
    if (pts.length < 3) {
      this.app.showError("A rule needs at least three corners; click them on the map, then double-click.");
      return this.render();
    }
    const kind = this.newKind;
    const used = new Set(this.features.map((f) => String(f.id)));
    let n = this.features.length + 1;
    while (used.has(`rule-${n}`)) n++;
    const props = { kind, name: "" };
    if (kind.endsWith("road")) props.direction = [1, 0];
    if (kind === "speed_limit_zone") props.max_speed = 0.5;
    this.features.push({
      type: "Feature",
      id: `rule-${n}`,
      geometry: { type: "Polygon", coordinates: [[...pts, pts[0]]] },
      properties: props,
    });
    this.selected = this.features.length - 1;
    this.changed();
  }

  cancelDraft() {
    this.draft = null;
    this.mode = "select";
    this.render();
    this.layers();
  }

  startDraw() {
    this.mode = "draw";
    this.draft = [];
    this.render();
  }

  remove(i) {
    this.features.splice(i, 1);
    const errors = new Map();
    for (const [k, v] of this.errors) if (k !== i) errors.set(k > i ? k - 1 : k, v);
    this.errors = errors;
    this.selected = null;
    this.changed();
  }

  async save() {
    const message = this.panel.querySelector("#save-message").value.trim() || "edited in the terminal";
    const geojson = { ...this.spec.geojson, features: this.features };
    try {
      const v = await this.app.api.post(`/specs/${this.spec.spec_id}/versions`, {
        base_version: this.spec.version,
        geojson,
        message,
      });
      await this.load(v.spec_id);
      this.app.notice(`Saved ${v.spec_id} version ${v.version}.`);
    } catch (err) {
      const m = /^features\[(\d+)\]/.exec(err.field || "");
      if (err.status === 422 && m) {
        this.errors = new Map([[Number(m[1]), `${err.field}: ${err.message}`]]);
        this.selected = Number(m[1]);
        this.render();
        this.layers();
      } else this.app.showError(describe(err));
    }
  }

  async revert(version) {
    try {
      const v = await this.app.api.post(`/specs/${this.spec.spec_id}/revert`, { to_version: version });
      await this.load(v.spec_id);
      this.app.notice(`Version ${v.version} restores version ${version}.`);
    } catch (err) {
      this.app.showError(describe(err));
    }
  }

  async diff() {
    const a = this.panel.querySelector("#diff-a").value;
    const b = this.panel.querySelector("#diff-b").value;
    const out = this.panel.querySelector("#diff-out");
    try {
      const d = await this.app.api.get(`/specs/${this.spec.spec_id}/diff?a=${a}&b=${b}`);
      const list = (title, items) => h("div", {}, h("b", {}, `${title}: `), items.length ? items.join(", ") : "none");
      const ids = (xs) => xs.map((x) => (typeof x === "string" ? x : x.rule_id || x.id || JSON.stringify(x)));
      out.replaceChildren(
        list("Added", ids(d.added || [])),
        list("Removed", ids(d.removed || [])),
        list("Changed", ids(d.changed || [])),
      );
    } catch (err) {
      this.app.showError(describe(err));
    }
  }

  propsEditor(i) {
    const f = this.features[i];
    const p = f.properties;
    const set = (fn) => (e) => {
      fn(e.target.value);
      this.errors.delete(i);
      this.changed();
    };
    const deg = Math.round((Math.atan2(p.direction?.[1] ?? 0, p.direction?.[0] ?? 1) * 180) / Math.PI);
    return h(
      "div",
      { class: "props", "data-testid": "rule-props" },
      h("label", {}, "Id ", h("input", { id: "prop-id", value: f.id, onchange: set((v) => (f.id = v)) })),
      h("label", {}, "Name ", h("input", { id: "prop-name", value: p.name || "", onchange: set((v) => (p.name = v)) })),
      h(
        "label",
        {},
        "Kind ",
        h(
          "select",
          {
            id: "prop-kind",
            onchange: set((v) => {
              p.kind = v;
              if (v.endsWith("road")) p.direction = p.direction || [1, 0];
              else delete p.direction;
              if (v === "speed_limit_zone") p.max_speed = p.max_speed || 0.5;
              else delete p.max_speed;
            }),
          },
          KINDS.map((k) => h("option", { value: k, selected: k === p.kind }, k.replaceAll("_", " "))),
        ),
      ),
      p.kind.endsWith("road")
        ? h(
            "label",
            {},
            "Direction (degrees, 0 = +x) ",
            h("input", {
              id: "prop-direction",
              type: "number",
              value: deg,
              onchange: set((v) => {
                const r = (Number(v) * Math.PI) / 180;
                p.direction = [+Math.cos(r).toFixed(6), +Math.sin(r).toFixed(6)];
              }),
            }),
          )
        : "",
      p.kind === "speed_limit_zone"
        ? h(
            "label",
            {},
            "Speed limit (m/s) ",
            h("input", {
              id: "prop-speed",
              type: "number",
              step: "0.1",
              value: p.max_speed,
              onchange: set((v) => (p.max_speed = Number(v))),
            }),
          )
        : "",
      h("button", { id: "delete-rule", class: "danger", onclick: () => this.remove(i) }, "Delete rule"),
    );
  }

  render() {
    const specPick = h(
      "select",
      { id: "spec-pick", onchange: (e) => this.load(e.target.value) },
      (this.specs || []).map((s) =>
        h("option", { value: s.spec_id, selected: s.spec_id === this.spec?.spec_id }, `${s.spec_id} (v${s.version})`),
      ),
    );
    const kids = [h("h2", {}, "Specification"), specPick];
    if (!this.spec) {
      this.panel.replaceChildren(...kids, h("p", {}, "No specification yet."));
      return;
    }
    const lat = this.spec.lattice;
    const graph =
      lat.kind === "roadmap"
        ? `roadmap, ${lat.step_m} m step, ${lat.connectivity} neighbours`
        : `lattice, ${lat.step_m} m step, ${lat.headings} headings, speeds ${lat.speeds_mps.join("/")} m/s`;
    kids.push(
      h("p", { class: "muted" }, `Version ${this.spec.version} by ${this.spec.author}: ${this.spec.message}`),
      h(
        "p",
        { class: "muted", id: "lattice" },
        `Planned on a ${graph}, robot radius ${lat.footprint_radius_m} m; violations measured in ${lat.features}.`,
      ),
    );
    if (this.canEdit) {
      kids.push(
        h(
          "div",
          { class: "toolbar", id: "editor" },
          h(
            "select",
            { id: "new-kind", onchange: (e) => (this.newKind = e.target.value) },
            KINDS.map((k) => h("option", { value: k, selected: k === this.newKind }, k.replaceAll("_", " "))),
          ),
          this.mode === "draw"
            ? h("button", { id: "cancel-draw", onclick: () => this.cancelDraft() }, "Cancel drawing (Esc)")
            : h("button", { id: "draw-rule", onclick: () => this.startDraw() }, "Draw rule"),
        ),
        this.mode === "draw"
          ? h("p", { class: "hint" }, "Click the corners on the map; double-click or click the first corner to close.")
          : h("p", { class: "hint" }, "Click a rule to select it; drag it to move it."),
      );
    }
    const rows = this.features.map((f, i) =>
      h(
        "li",
        { class: i === this.selected ? "rule selected" : "rule", "data-rule": f.id, onclick: () => this.select(i) },
        h("span", { class: "swatch", style: `background: rgb(${RULE_COLOURS[f.properties.kind] || [90, 90, 90]})` }),
        `${f.id}`,
        h("span", { class: "muted" }, ` ${String(f.properties.kind).replaceAll("_", " ")} ${f.properties.name || ""}`),
        this.errors.has(i) ? h("div", { class: "rule-error", role: "alert" }, this.errors.get(i)) : "",
      ),
    );
    kids.push(h("h3", {}, `Rules (${this.features.length})`), h("ul", { class: "rules", id: "rule-list" }, rows));
    if (this.canEdit && this.selected !== null && this.features[this.selected]) {
      kids.push(this.propsEditor(this.selected));
    }
    if (this.canEdit) {
      kids.push(
        h(
          "div",
          { class: "toolbar" },
          h("input", { id: "save-message", placeholder: "What changed (version message)" }),
          h("button", { id: "save-spec", class: "primary", disabled: !this.dirty }, "Save as new version"),
        ),
      );
    }
    const versions = (this.history || []).map((v) => v.version);
    const opts = (sel) => versions.map((n) => h("option", { value: n, selected: n === sel }, `v${n}`));
    kids.push(
      h("h3", {}, "Version history"),
      h(
        "ol",
        { class: "history", id: "history" },
        (this.history || [])
          .slice()
          .reverse()
          .map((v) =>
            h(
              "li",
              { "data-version": v.version },
              h("b", {}, `v${v.version}`),
              ` ${v.author}: ${v.message} `,
              h("button", { class: "link", onclick: () => this.load(v.spec_id, v.version) }, "view"),
              this.canEdit && v.version !== this.spec.version
                ? h("button", { class: "link", onclick: () => this.revert(v.version) }, "revert to")
                : "",
            ),
          ),
      ),
      h(
        "div",
        { class: "toolbar" },
        "Compare ",
        h("select", { id: "diff-a" }, opts(Math.max(1, this.spec.version - 1))),
        " with ",
        h("select", { id: "diff-b" }, opts(this.spec.version)),
        h("button", { id: "diff-run", onclick: () => this.diff() }, "Diff"),
      ),
      h("div", { id: "diff-out", class: "diff" }),
    );
    this.panel.replaceChildren(...kids);
    this.panel.querySelector("#save-spec")?.addEventListener("click", () => this.save());
  }

  key(e) {
    if (e.key === "Escape" && this.mode === "draw") this.cancelDraft();
    if (e.key === "Enter" && this.mode === "draw") this.finishDraft();
  }
}
