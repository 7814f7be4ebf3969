// The panels of Map & rules (rules.js): the version banner, the edit toolbar, the lists of rules
// and points of interest, and the save bar, each drawn from the view's state.

import { fmt, h, kindWords } from "./dom.js";
import { RULE_COLOURS } from "./mapview.js";
import { KINDS, poiDetails } from "./props.js";

export function versionBanner(view) {
  const s = view.spec;
  const lat = s.lattice;
  const graph =
    lat.kind === "roadmap"
      ? `roadmap, ${lat.step_m} m step, ${lat.connectivity} neighbours`
      : `lattice, ${lat.step_m} m step, ${lat.headings} headings, speeds ${lat.speeds_mps.join("/")} m/s`;
  const out = [];
  if (view.readOnly)
    out.push(
      h(
        "div",
        { class: "banner", id: "readonly-banner", role: "status" },
        h("b", {}, `Version ${s.version} of ${view.latest} — read-only. `),
        "You are looking at an older version.",
        h(
          "div",
          { class: "toolbar" },
          view.mayWrite ? h("button", { id: "edit-from", type: "button", class: "primary", onclick: () => view.editFromHere() }, `Edit from version ${s.version}`) : null,
          h("button", { id: "to-latest", type: "button", onclick: () => view.app.navigate(`/ui/specs/${s.spec_id}`) }, `Go to the latest (v${view.latest})`),
        ),
      ),
    );
  if (view.behind && view.unsaved)
    out.push(
      h(
        "div",
        { class: "banner", id: "behind-banner", role: "status" },
        h("b", {}, `Version ${view.behind} was saved meanwhile. `),
        `Your edits are on version ${s.version}; saving them there would be refused.`,
        h("div", { class: "toolbar" }, h("button", { id: "rebase", type: "button", class: "primary", onclick: () => view.rebase() }, `Put my edits on top of version ${view.behind}`)),
      ),
    );
  if (view.editFrom) out.push(h("p", { class: "banner", role: "status" }, `Editing the rules of version ${view.editFrom} on top of version ${s.version}.`));
  out.push(
    h("p", { class: "muted" }, `Version ${s.version} by ${s.author}: ${s.message}`),
    h("p", { class: "muted", id: "lattice" }, `Planned on a ${graph}, robot radius ${lat.footprint_radius_m} m; violations measured in ${lat.features}.`),
  );
  return out;
}

export function editToolbar(view) {
  if (!view.canEdit && !(view.canEditPois && !view.readOnly)) return [];
  const d = view.doc;
  const drawing = view.mode === "draw";
  const out = [];
  if (view.canEdit)
    out.push(
      h(
        "div",
        { class: "toolbar", id: "editor" },
        h("label", { for: "new-kind" }, "New rule"),
        h("select", { id: "new-kind", onchange: (e) => (view.newKind = e.target.value) }, KINDS.map((k) => h("option", { value: k, selected: k === view.newKind }, kindWords(k)))),
        drawing
          ? [
              h("button", { id: "finish-draw", type: "button", class: "primary", disabled: (view.draft?.points.length || 0) < 3, onclick: () => view.finishDraft() }, "Finish shape (F)"),
              h("button", { id: "cancel-draw", type: "button", onclick: () => view.cancelMode() }, "Cancel drawing (Esc)"),
            ]
          : h("button", { id: "draw-rule", type: "button", onclick: () => view.startDraw() }, "Draw rule"),
      ),
    );
  out.push(
    h(
      "div",
      { class: "toolbar" },
      view.canEditPois ? h("button", { id: "add-poi", type: "button", onclick: () => view.startPoi() }, "Add point of interest") : null,
      h("button", { id: "undo", type: "button", disabled: !d.undoLabel, "aria-label": d.undoLabel ? `Undo ${d.undoLabel}` : "Undo (nothing to undo)", title: "Ctrl+Z", onclick: () => view.undo() }, "Undo"),
      h("button", { id: "redo", type: "button", disabled: !d.redoLabel, "aria-label": d.redoLabel ? `Redo ${d.redoLabel}` : "Redo (nothing to redo)", title: "Ctrl+Shift+Z", onclick: () => view.redo() }, "Redo"),
      h("label", { for: "snap" }, "Snap"),
      h(
        "select",
        { id: "snap", onchange: (e) => ((view.snapStep = Number(e.target.value)), (view.app.map.keyStep = view.snapStep || 0.1)) },
        [0, 0.1, 0.25, 0.5, 1].map((v) => h("option", { value: v, selected: v === view.snapStep }, v ? `${v} m grid` : "off")),
      ),
    ),
    h(
      "p",
      { class: "hint", id: "edit-hint" },
      drawing
        ? "Click the corners (or arrows + Enter on the focused map); double-click, F or the first corner closes; Esc cancels."
        : view.mode === "poi"
          ? "Click where the point goes (or arrows + Enter)."
          : "Click a rule to select it, then drag it, its corners (squares) or an edge's circle (adds a corner). Double-click a corner to remove it. Keys on the map: arrows, Enter, Shift+arrows move, [ ] corners, I add, Delete.",
    ),
  );
  return out;
}

export function ruleList(view) {
  const d = view.doc;
  const rows = d.features.map((f, i) =>
    h(
      "li",
      { class: i === d.selected ? "rule selected" : "rule", "data-rule": f.id },
      h(
        "button",
        { type: "button", class: "rule-pick", "aria-pressed": i === d.selected ? "true" : "false", onclick: () => (d.select(i), view.changed()) },
        h("span", { class: "swatch", "aria-hidden": "true", style: `background: rgb(${RULE_COLOURS[f.properties.kind] || [90, 90, 90]})` }),
        `${f.id}`,
        h("span", { class: "muted" }, ` ${kindWords(f.properties.kind)} ${f.properties.name || ""}`),
      ),
      view.errors.has(i) ? h("div", { class: "rule-error", role: "alert" }, view.errors.get(i)) : null,
    ),
  );
  return [h("h3", {}, `Rules (${d.features.length})`), h("ul", { class: "rules", id: "rule-list" }, rows)];
}

export function poiList(view) {
  const d = view.doc;
  const items = d.pois.map((p) =>
    h(
      "li",
      { "data-poi": p.name, class: p.name === d.poi ? "selected" : "" },
      h("button", { type: "button", class: "link", "aria-pressed": p.name === d.poi ? "true" : "false", onclick: () => ((d.poi = p.name), d.select(null), view.changed()) }, p.name),
      ` (${fmt(p.x)}, ${fmt(p.y)})`, // an imported point's 15 decimals say nothing more
    ),
  );
  return [
    h("h3", {}, `Points of interest (${d.pois.length})`),
    d.pois.length ? h("ul", { class: "pois", id: "poi-list" }, items) : h("p", { class: "hint" }, "None yet: tasks can still be picked on the map."),
    d.poi ? poiDetails(view, d.poi) : null,
  ];
}

export function saveBar(view) {
  if (!view.canEdit && !(view.canEditPois && !view.readOnly)) return [];
  const d = view.doc;
  return [
    h(
      "div",
      { class: "toolbar" },
      h("label", { for: "save-message", class: "sr-only" }, "Version message"),
      h("input", { id: "save-message", placeholder: "What changed (version message)" }),
      h("button", { id: "save-spec", type: "button", class: "primary", disabled: !view.dirty, onclick: () => view.save() }, d.rulesChanged ? "Save as new version" : "Save"),
    ),
    h("p", { class: "hint", id: "unsaved", "aria-live": "polite" }, view.dirty ? view.unsavedText() : "No unsaved edits."),
  ];
}
