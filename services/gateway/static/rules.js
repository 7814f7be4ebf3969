// Map & rules: view a specification version; fleet managers draw rules, move them and their
// corners, edit points of interest, undo and redo, and save a new version. An old version is
// read-only until "Edit from this version". Versions, revert and the diff are in history.js.

import { confirmDialog, h, kindWords } from "./dom.js";
import { RuleDocument, verticesOf } from "./editor.js";
import { historySection } from "./history.js";
import { editToolbar, poiList, ruleList, saveBar, versionBanner } from "./rulepanel.js";
import { confirmDelete, ruleDetails } from "./props.js";
import { editTool } from "./tools.js";
import { rebase, save, writing } from "./writes.js";

export { h };

export class RulesView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.spec = null; // the version shown
    this.doc = null;
    this.errors = new Map(); // rule index -> server message
    this.mode = "select"; // select | draw | poi
    this.draft = null;
    this.newKind = "one_way_road";
    this.snapStep = 0.5;
    this.editFrom = null; // an old version being edited on top of the latest
    this.behind = null; // a version someone else saved while this one was edited
    this.marks = new Map();
    this.ghosts = [];
    this.held = null; // spec announcements held while this page writes a version (writing)
  }

  // What the token's role may do, asked when drawn: a role can change under the page (app.checkRole).
  get mayWrite() {
    return this.app.may("spec.write");
  }

  get canEditPois() {
    return this.app.may("map.write");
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
    if (this.app.current !== "rules") return; // left before it was drawn: the view shown now is drawn, not this one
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
    if (this.app.current === "rules") this.app.map.tool = editTool(this);
  }

  async load(specId, version = null) {
    const ticket = (this.loads = (this.loads ?? 0) + 1);
    const [spec, history] = await Promise.all([
      this.app.api.get(version ? `/specs/${specId}/versions/${version}` : `/specs/${specId}`),
      this.app.api.get(`/specs/${specId}/versions`),
    ]);
    await this.app.showMap(spec.map_hash);
    // of two loads the one asked for last is drawn, and none once another view is shown
    if (ticket !== this.loads || this.app.current !== "rules") return;
    this.spec = spec; // set with the rest, once the map is there: the view is whole or old
    this.history = history;
    this.editFrom = null;
    this.behind = null;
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

  // Saving and reverting write a version (writes.js).
  writing(work) {
    return writing(this, work);
  }

  save() {
    return save(this);
  }

  rebase() {
    return rebase(this);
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
    p.banner.replaceChildren(...versionBanner(this));
    p.tools.replaceChildren(...editToolbar(this));
    p.rules.replaceChildren(...ruleList(this));
    if (props) p.props.replaceChildren(...(this.doc.selected !== null && this.doc.features[this.doc.selected] ? [ruleDetails(this, this.doc.selected)] : []));
    if (props) p.pois.replaceChildren(...poiList(this).filter(Boolean));
    p.save.replaceChildren(...saveBar(this));
    p.history.replaceChildren(...historySection(this));
    this.layers();
  }

  key(e) {
    if (this.mode !== "select" && e.key === "Escape") this.cancelMode();
  }

  // A new version was announced: follow it when nothing is edited, else say what it means.
  async onSpec(note) {
    if (this.held) return void this.held.push(note); // a write of this page's is under way
    if (note.spec_id !== this.spec?.spec_id || this.history?.some((v) => v.version === note.version)) return;
    if (this.unsaved) {
      this.behind = Math.max(this.behind ?? 0, note.version);
      this.app.notice(`${note.author} saved version ${note.version} meanwhile: your edits are kept; put them on top of it to save them.`);
      return this.update();
    }
    if (this.readOnly) {
      this.history = await this.app.api.get(`/specs/${note.spec_id}/versions`);
      return this.update();
    }
    await this.load(note.spec_id);
  }

  // Notices may have been missed (a lost event stream) while edits are unsaved: keep them, and learn
  // of a version saved meanwhile as if it had been announced (saving on the old one would be refused).
  async catchUp() {
    if (!this.spec) return;
    const latest = await this.app.api.get(`/specs/${this.spec.spec_id}`);
    if (latest.version > this.spec.version) await this.onSpec({ spec_id: latest.spec_id, version: latest.version, author: latest.author });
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
