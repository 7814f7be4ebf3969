// Map & rules: view a specification version; fleet managers draw rules, move them and their
// corners, edit points of interest, undo and redo, and save a new version. An old version is
// read-only until "Edit from this version". Versions, revert and the diff are in history.js.

import { describe } from "./api.js";
import { confirmDialog, fmt, h, kindWords } from "./dom.js";
import { RuleDocument, verticesOf } from "./editor.js";
import { historySection } from "./history.js";
import { RULE_COLOURS } from "./mapview.js";
import { confirmDelete, KINDS, poiDetails, ruleDetails } from "./props.js";
import { editTool } from "./tools.js";

export { h };

export class RulesView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.mayWrite = app.may("spec.write");
    this.canEditPois = app.may("map.write");
    this.spec = null; // the version shown
    this.doc = null;
    this.errors = new Map(); // rule index -> server message
    this.mode = "select"; // select | draw | poi
    this.draft = null;
    this.newKind = "one_way_road";
    this.snapStep = 0.5;
    this.editFrom = null; // an old version being edited on top of the latest
    this.marks = new Map();
    this.ghosts = [];
  }

  get dirty() {
    return Boolean(this.doc?.dirty);
  }

  // Edits or a rule being drawn: leaving loses them, so leaving asks.
  get unsaved() {
    return this.dirty || Boolean(this.draft?.points.length);
  }

  get latest() {
    return this.history?.at(-1)?.version ?? this.spec?.version;
  }

  get readOnly() {
    return this.spec && this.spec.version !== this.latest && this.editFrom === null;
  }

  get canEdit() {
    return this.mayWrite && !this.readOnly;
  }

  unsavedText() {
    const labels = [...new Set(this.doc.undoStack.map((s) => s.label))].slice(0, 4).join(", ");
    const n = this.draft?.points.length || 0;
    const drawing = n ? `A rule being drawn (${n} corner${n === 1 ? "" : "s"}), not finished. ` : "";
    if (!this.doc.edits) return drawing.trim();
    return `${drawing}${this.doc.edits} unsaved edit${this.doc.edits === 1 ? "" : "s"} to ${this.spec.spec_id} (${labels}).`;
  }

  // route: {spec, version} from the URL (both optional).
  async show(route = {}) {
    this.specs = await this.app.api.get("/specs");
    const id = route.spec || this.spec?.spec_id || this.specs[0]?.spec_id;
    if (!id) {
      this.spec = null;
      this.doc = null;
      this.render();
      return;
    }
    const version = route.version ?? null;
    const same =
      this.doc && this.spec?.spec_id === id && (version ? this.spec.version === version && !this.editFrom : this.spec.version === this.latest);
    if (same && this.unsaved) this.render();
    else await this.load(id, version);
    this.app.map.tool = editTool(this);
  }

  async load(specId, version = null) {
    const [spec, history] = await Promise.all([
      this.app.api.get(version ? `/specs/${specId}/versions/${version}` : `/specs/${specId}`),
      this.app.api.get(`/specs/${specId}/versions`),
    ]);
    await this.app.showMap(spec.map_hash);
    this.spec = spec; // set with the rest, once the map is there: the view is whole or old
    this.history = history;
    this.editFrom = null;
    this.startDoc(spec.geojson.features);
    this.marks = new Map();
    this.ghosts = [];
    this.render();
  }

  startDoc(features) {
    const known = this.history.flatMap((v) => v.geojson.features.map((f) => String(f.id)));
    this.doc = new RuleDocument(features, this.app.map.grid?.points_of_interest || [], known);
    this.doc.onChange = () => this.layers();
    this.errors.clear();
    this.mode = "select";
    this.draft = null;
  }

  // Edit an old version's rules on top of the latest version (the banner's button).
  async editFromHere() {
    const from = this.spec.version;
    const latest = this.history.at(-1);
    this.spec = latest;
    this.editFrom = from;
    this.startDoc(this.history.find((v) => v.version === from).geojson.features);
    this.doc.begin(`rules of version ${from}`);
    this.app.setUrl(`/ui/specs/${latest.spec_id}`, true);
    this.render();
    this.app.notice(`Editing version ${from}'s rules; saving makes version ${latest.version + 1}.`);
  }

  layers() {
    const m = this.app.map;
    const d = this.doc;
    m.layers = { rules: d?.features || [], pois: d?.pois || m.grid?.points_of_interest || [], tasks: [], paths: [], draft: this.draft, ghosts: this.ghosts };
    m.highlight = {
      rules: new Set(),
      colour: "#7a1fa2",
      selected: d?.selected ?? null,
      vertex: d?.vertex ?? null,
      errors: new Set(this.errors.keys()),
      marks: this.marks,
      poi: d?.poi ?? null,
    };
    m.redraw();
  }

  // Something changed: announce it, refresh the panel (the property editor only when asked).
  changed(text = "", { props = true } = {}) {
    if (text) this.say(text);
    this.update({ props });
  }

  say(text) {
    this.app.announce(text);
  }

  // -- drawing and editing ---------------------------------------------------------------------
  startDraw() {
    this.mode = "draw";
    this.draft = { points: [], next: null };
    this.update();
    this.app.map.canvas.focus();
    this.say("Drawing: click the corners, or move the cursor with the arrow keys and press Enter; F or double-click finishes.");
  }

  addCorner(p) {
    const pts = this.draft.points;
    if (pts.length >= 3) {
      const [sx, sy] = this.app.map.toScreen(pts[0]);
      const [qx, qy] = this.app.map.toScreen(p);
      if (Math.hypot(sx - qx, sy - qy) < 8) return this.finishDraft();
    }
    pts.push([+p[0].toFixed(3), +p[1].toFixed(3)]);
    this.say(`corner ${pts.length} at ${p[0].toFixed(2)}, ${p[1].toFixed(2)}`);
    this.update({ props: false });
  }

  finishDraft() {
    const pts = (this.draft?.points || []).filter((p, i, a) => i === 0 || p[0] !== a[i - 1][0] || p[1] !== a[i - 1][1]);
    this.draft = null;
    this.mode = "select";
    if (pts.length < 3) {
      this.app.showError("A rule needs at least three corners: click them on the map, then double-click or press F.");
      return this.update();
    }
    const f = this.doc.addRule(this.newKind, pts);
    this.changed(`rule ${f.id} drawn`);
  }

  cancelMode() {
    this.draft = null;
    this.mode = "select";
    this.update();
  }

  startPoi() {
    this.mode = "poi";
    this.update();
    this.app.map.canvas.focus();
    this.say("Click the map where the point is, or move the cursor with the arrow keys and press Enter.");
  }

  placePoi(pt) {
    this.mode = "select";
    const p = this.doc.addPoi(pt);
    this.changed(`point ${p.name} added`);
    this.panel.querySelector("#poi-name")?.focus();
  }

  async deleteRule(i) {
    const f = this.doc.features[i];
    if (!(await confirmDelete(`rule ${f.id}`, `${f.properties.name || f.id} (${kindWords(f.properties.kind)}) is removed from the rules; Undo brings it back until you save.`))) return;
    this.errors.delete(i);
    this.doc.deleteRule(i);
    this.changed(`rule ${f.id} deleted`);
  }

  removeCorner(k) {
    if (!this.doc.removeVertex(this.doc.selected, k)) return this.app.showError("A rule keeps at least three corners.");
    this.changed("corner removed");
  }

  async deletePoi(name) {
    if (!(await confirmDelete(`point ${name}`, "Tasks can no longer start or end at it by name."))) return;
    this.doc.deletePoi(name);
    this.changed(`point ${name} deleted`);
  }

  undo() {
    if (this.doc?.undo()) this.changed(`undone`);
  }

  redo() {
    if (this.doc?.redo()) this.changed(`redone`);
  }

  async save() {
    const d = this.doc;
    const message = this.panel.querySelector("#save-message")?.value.trim() || (this.editFrom ? `rules of version ${this.editFrom}` : "edited in the terminal");
    try {
      if (d.poisChanged) {
        const m = await this.app.api.put(`/maps/${this.spec.map_hash}/points-of-interest`, { points_of_interest: d.pois });
        this.app.maps.delete(this.spec.map_hash);
        this.app.map.grid.points_of_interest = m.points_of_interest;
      }
      let text = "Saved the points of interest.";
      if (d.rulesChanged) {
        const geojson = { ...this.spec.geojson, features: d.features };
        const v = await this.app.api.post(`/specs/${this.spec.spec_id}/versions`, { base_version: this.spec.version, geojson, message });
        text = `Saved ${v.spec_id} version ${v.version}.`;
      }
      d.undoStack = [];
      await this.app.navigate(`/ui/specs/${this.spec.spec_id}`, { force: true });
      this.app.notice(text);
    } catch (err) {
      const m = /^features\[(\d+)\]/.exec(err.field || "");
      if (err.status === 422 && m) {
        this.errors = new Map([[Number(m[1]), describe(err)]]); // the message names the field
        d.select(Number(m[1]));
        this.update();
      } else this.app.showError(describe(err));
    }
  }

  // -- rendering -----------------------------------------------------------------------------
  render() {
    const pick = h(
      "select",
      { id: "spec-pick", onchange: (e) => this.app.navigate(`/ui/specs/${e.target.value}`) },
      (this.specs || []).map((s) => h("option", { value: s.spec_id, selected: s.spec_id === this.spec?.spec_id }, `${s.spec_id} (v${s.version})`)),
    );
    const head = h(
      "div",
      { class: "toolbar" },
      h("label", { for: "spec-pick" }, "Specification"),
      pick,
      this.canEditPois ? h("button", { id: "new-site", type: "button", onclick: () => this.app.navigate("/ui/sites/new") }, "New site…") : null,
    );
    if (!this.spec) {
      this.panel.replaceChildren(h("h2", {}, "Map & rules"), head, h("p", {}, "No specification yet. Upload a map or import a Nav2 site."));
      return;
    }
    this.parts = Object.fromEntries(["banner", "tools", "rules", "props", "pois", "save", "history"].map((k) => [k, h("div", { id: `part-${k}` })]));
    this.panel.replaceChildren(h("h2", {}, "Map & rules"), head, ...Object.values(this.parts));
    this.update();
  }

  update({ props = true } = {}) {
    if (!this.parts || !this.doc) return;
    const p = this.parts;
    p.banner.replaceChildren(...this.banner());
    p.tools.replaceChildren(...this.toolbar());
    p.rules.replaceChildren(...this.ruleList());
    if (props) p.props.replaceChildren(...(this.doc.selected !== null && this.doc.features[this.doc.selected] ? [ruleDetails(this, this.doc.selected)] : []));
    if (props) p.pois.replaceChildren(...this.poiList().filter(Boolean));
    p.save.replaceChildren(...this.saveBar());
    p.history.replaceChildren(...historySection(this));
    this.layers();
  }

  banner() {
    const s = this.spec;
    const lat = s.lattice;
    const graph =
      lat.kind === "roadmap"
        ? `roadmap, ${lat.step_m} m step, ${lat.connectivity} neighbours`
        : `lattice, ${lat.step_m} m step, ${lat.headings} headings, speeds ${lat.speeds_mps.join("/")} m/s`;
    const out = [];
    if (this.readOnly)
      out.push(
        h(
          "div",
          { class: "banner", id: "readonly-banner", role: "status" },
          h("b", {}, `Version ${s.version} of ${this.latest} — read-only. `),
          "You are looking at an older version.",
          h(
            "div",
            { class: "toolbar" },
            this.mayWrite ? h("button", { id: "edit-from", type: "button", class: "primary", onclick: () => this.editFromHere() }, `Edit from version ${s.version}`) : null,
            h("button", { id: "to-latest", type: "button", onclick: () => this.app.navigate(`/ui/specs/${s.spec_id}`) }, `Go to the latest (v${this.latest})`),
          ),
        ),
      );
    if (this.editFrom) out.push(h("p", { class: "banner", role: "status" }, `Editing the rules of version ${this.editFrom} on top of version ${s.version}.`));
    out.push(
      h("p", { class: "muted" }, `Version ${s.version} by ${s.author}: ${s.message}`),
      h("p", { class: "muted", id: "lattice" }, `Planned on a ${graph}, robot radius ${lat.footprint_radius_m} m; violations measured in ${lat.features}.`),
    );
    return out;
  }

  toolbar() {
    if (!this.canEdit && !(this.canEditPois && !this.readOnly)) return [];
    const d = this.doc;
    const drawing = this.mode === "draw";
    const out = [];
    if (this.canEdit)
      out.push(
        h(
          "div",
          { class: "toolbar", id: "editor" },
          h("label", { for: "new-kind" }, "New rule"),
          h("select", { id: "new-kind", onchange: (e) => (this.newKind = e.target.value) }, KINDS.map((k) => h("option", { value: k, selected: k === this.newKind }, kindWords(k)))),
          drawing
            ? [
                h("button", { id: "finish-draw", type: "button", class: "primary", disabled: (this.draft?.points.length || 0) < 3, onclick: () => this.finishDraft() }, "Finish shape (F)"),
                h("button", { id: "cancel-draw", type: "button", onclick: () => this.cancelMode() }, "Cancel drawing (Esc)"),
              ]
            : h("button", { id: "draw-rule", type: "button", onclick: () => this.startDraw() }, "Draw rule"),
        ),
      );
    out.push(
      h(
        "div",
        { class: "toolbar" },
        this.canEditPois ? h("button", { id: "add-poi", type: "button", onclick: () => this.startPoi() }, "Add point of interest") : null,
        h("button", { id: "undo", type: "button", disabled: !d.undoLabel, "aria-label": d.undoLabel ? `Undo ${d.undoLabel}` : "Undo (nothing to undo)", title: "Ctrl+Z", onclick: () => this.undo() }, "Undo"),
        h("button", { id: "redo", type: "button", disabled: !d.redoLabel, "aria-label": d.redoLabel ? `Redo ${d.redoLabel}` : "Redo (nothing to redo)", title: "Ctrl+Shift+Z", onclick: () => this.redo() }, "Redo"),
        h("label", { for: "snap" }, "Snap"),
        h(
          "select",
          { id: "snap", onchange: (e) => ((this.snapStep = Number(e.target.value)), (this.app.map.keyStep = this.snapStep || 0.1)) },
          [0, 0.1, 0.25, 0.5, 1].map((v) => h("option", { value: v, selected: v === this.snapStep }, v ? `${v} m grid` : "off")),
        ),
      ),
      h(
        "p",
        { class: "hint", id: "edit-hint" },
        drawing
          ? "Click the corners (or arrows + Enter on the focused map); double-click, F or the first corner closes; Esc cancels."
          : this.mode === "poi"
            ? "Click where the point goes (or arrows + Enter)."
            : "Click a rule to select it, then drag it, its corners (squares) or an edge's circle (adds a corner). Double-click a corner to remove it. Keys on the map: arrows, Enter, Shift+arrows move, [ ] corners, I add, Delete.",
      ),
    );
    return out;
  }

  ruleList() {
    const d = this.doc;
    const rows = d.features.map((f, i) =>
      h(
        "li",
        { class: i === d.selected ? "rule selected" : "rule", "data-rule": f.id },
        h(
          "button",
          { type: "button", class: "rule-pick", "aria-pressed": i === d.selected ? "true" : "false", onclick: () => (d.select(i), this.changed()) },
          h("span", { class: "swatch", "aria-hidden": "true", style: `background: rgb(${RULE_COLOURS[f.properties.kind] || [90, 90, 90]})` }),
          `${f.id}`,
          h("span", { class: "muted" }, ` ${kindWords(f.properties.kind)} ${f.properties.name || ""}`),
        ),
        this.errors.has(i) ? h("div", { class: "rule-error", role: "alert" }, this.errors.get(i)) : null,
      ),
    );
    return [h("h3", {}, `Rules (${d.features.length})`), h("ul", { class: "rules", id: "rule-list" }, rows)];
  }

  poiList() {
    const d = this.doc;
    const items = d.pois.map((p) =>
      h(
        "li",
        { "data-poi": p.name, class: p.name === d.poi ? "selected" : "" },
        h("button", { type: "button", class: "link", "aria-pressed": p.name === d.poi ? "true" : "false", onclick: () => ((d.poi = p.name), d.select(null), this.changed()) }, p.name),
        ` (${fmt(p.x)}, ${fmt(p.y)})`, // an imported point's 15 decimals say nothing more
      ),
    );
    return [
      h("h3", {}, `Points of interest (${d.pois.length})`),
      d.pois.length ? h("ul", { class: "pois", id: "poi-list" }, items) : h("p", { class: "hint" }, "None yet: tasks can still be picked on the map."),
      d.poi ? poiDetails(this, d.poi) : null,
    ];
  }

  saveBar() {
    if (!this.canEdit && !(this.canEditPois && !this.readOnly)) return [];
    const d = this.doc;
    return [
      h(
        "div",
        { class: "toolbar" },
        h("label", { for: "save-message", class: "sr-only" }, "Version message"),
        h("input", { id: "save-message", placeholder: "What changed (version message)" }),
        h("button", { id: "save-spec", type: "button", class: "primary", disabled: !this.dirty, onclick: () => this.save() }, d.rulesChanged ? "Save as new version" : "Save"),
      ),
      h("p", { class: "hint", id: "unsaved", "aria-live": "polite" }, this.dirty ? this.unsavedText() : "No unsaved edits."),
    ];
  }

  key(e) {
    if (this.mode !== "select" && e.key === "Escape") this.cancelMode();
  }

  // A new version was announced: follow it when nothing is edited, else say what it means.
  async onSpec(note) {
    if (note.spec_id !== this.spec?.spec_id || this.history?.some((v) => v.version === note.version)) return;
    if (this.unsaved) {
      this.app.notice(`${note.author} saved version ${note.version} meanwhile: saving your edits would be refused. Undo them or discard them to see it.`);
      return;
    }
    if (this.readOnly) {
      this.history = await this.app.api.get(`/specs/${note.spec_id}/versions`);
      return this.update();
    }
    await this.load(note.spec_id);
  }

  title() {
    return this.spec ? `${this.spec.spec_id} v${this.spec.version}` : "Map & rules";
  }

  // Going to `next` (a parsed route) keeps what is edited: the latest version of the same spec.
  keeps(next) {
    return next.view === "rules" && next.spec === this.spec?.spec_id && !next.version && this.app.current === "rules";
  }

  discard() {
    this.doc = null;
    this.editFrom = null;
    this.draft = null;
    this.mode = "select";
  }

  async askDiscard() {
    return confirmDialog({
      title: "Discard unsaved changes?",
      body: [h("p", {}, this.unsavedText()), h("p", {}, "They are lost if you leave now.")],
      confirm: "Discard changes",
      cancel: "Keep editing",
      danger: true,
      id: "confirm-discard",
    });
  }
}

export { verticesOf };
