// The selected rule's properties (fleet managers edit them, everyone else reads them) and the
// selected point of interest. Inputs apply on change and never rebuild themselves, so moving
// from one field to the next keeps what was typed.

import { confirmDialog, fmt, h, kindWords } from "./dom.js";
import { verticesOf } from "./editor.js";

export const KINDS = ["one_way_road", "two_way_road", "speed_limit_zone", "avoid_zone"];
const ID = /^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$/;
const degrees = (p) => Math.round((Math.atan2(p.direction?.[1] ?? 0, p.direction?.[0] ?? 1) * 180) / Math.PI);

function field(label, input, error = null) {
  return h("div", { class: "field" }, h("label", { for: input.id }, label), input, error);
}

// a coordinate to the micrometre: an imported corner's float noise (2.4000000000000004) says nothing
const metres = (v) => +Number(v).toFixed(6);

export function ruleDetails(view, i) {
  const doc = view.doc;
  const f = doc.features[i];
  const p = f.properties;
  if (!view.canEdit) {
    const rows = [
      ["Id", f.id],
      ["Name", p.name || "–"],
      ["Kind", kindWords(p.kind)],
      p.kind.endsWith("road") ? ["Direction", `${degrees(p)}° (0 = +x, counter-clockwise)`] : null,
      p.kind === "speed_limit_zone" ? ["Speed limit", `${p.max_speed} m/s`] : null,
      ["Corners", verticesOf(f).map(([x, y]) => `(${metres(x)}, ${metres(y)})`).join(" ")],
    ].filter(Boolean);
    return h("dl", { class: "props", "data-testid": "rule-props" }, rows.map(([k, v]) => [h("dt", {}, k), h("dd", {}, v)]));
  }
  const set = (what, apply) => (e) => {
    view.errors.delete(i);
    doc.setProperty(i, what, (g) => apply(g, e.target.value));
    view.changed(`${what}`, { props: false });
  };
  const idError = h("p", { class: "rule-error", id: "prop-id-error", role: "alert", hidden: true });
  const idInput = h("input", {
    id: "prop-id",
    value: f.id,
    "aria-describedby": "prop-id-error",
    onchange: (e) => {
      const v = e.target.value.trim();
      const taken = doc.features.some((g, j) => j !== i && String(g.id) === v);
      const problem = !ID.test(v) ? "Letters, digits, '.', '_' or '-', up to 64, starting with a letter or digit." : taken ? `Another rule is called ${v}.` : "";
      idError.textContent = problem;
      idError.hidden = !problem;
      e.target.setAttribute("aria-invalid", problem ? "true" : "false");
      if (problem) return;
      doc.ids.add(v);
      set("rename rule", (g) => (g.id = v))(e);
    },
  });
  const kind = h(
    "select",
    {
      id: "prop-kind",
      onchange: (e) => {
        set("change kind", (g, v) => {
          g.properties.kind = v;
          if (v.endsWith("road")) g.properties.direction = g.properties.direction || [1, 0];
          else delete g.properties.direction;
          if (v === "speed_limit_zone") g.properties.max_speed = g.properties.max_speed || 0.5;
          else delete g.properties.max_speed;
        })(e);
        view.changed("kind changed");
      },
    },
    KINDS.map((k) => h("option", { value: k, selected: k === p.kind }, kindWords(k))),
  );
  const corners = verticesOf(f);
  const k = doc.vertex;
  const vertex =
    k !== null && corners[k]
      ? h(
          "fieldset",
          { class: "vertex", id: "vertex-props" },
          h("legend", {}, `Corner ${k + 1} of ${corners.length}`),
          ["x", "y"].map((axis, a) =>
            field(
              `${axis} (m)`,
              h("input", {
                id: `vertex-${axis}`,
                type: "number",
                step: "0.1",
                value: metres(corners[k][a]),
                onchange: (e) => {
                  doc.begin("move corner");
                  const pt = [...corners[k]];
                  pt[a] = Number(e.target.value);
                  doc.moveVertex(i, k, pt);
                  view.changed("corner moved", { props: false });
                },
              }),
            ),
          ),
          h(
            "div",
            { class: "toolbar" },
            h("button", { id: "add-vertex", type: "button", onclick: () => (doc.insertVertex(i, k), view.changed("corner added")) }, "Add corner after"),
            h("button", { id: "remove-vertex", type: "button", disabled: corners.length <= 3, onclick: () => view.removeCorner(k) }, "Remove corner"),
          ),
        )
      : h("p", { class: "hint" }, `${corners.length} corners: select one on the map (or [ and ] with the map focused) to move, add or remove it.`);
  return h(
    "div",
    { class: "props", "data-testid": "rule-props" },
    field("Id", idInput, idError),
    field("Name", h("input", { id: "prop-name", value: p.name || "", onchange: set("rename", (g, v) => (g.properties.name = v)) })),
    field("Kind", kind),
    p.kind.endsWith("road")
      ? field(
          "Direction (degrees, 0 = +x)",
          h("input", {
            id: "prop-direction",
            type: "number",
            value: degrees(p),
            // a cleared field is no direction (Number("") would turn the road to 0°): put it back
            onchange: (e) =>
              e.target.value.trim() === ""
                ? (e.target.value = degrees(p))
                : set("change direction", (g, v) => {
                    const r = (Number(v) * Math.PI) / 180;
                    g.properties.direction = [+Math.cos(r).toFixed(6), +Math.sin(r).toFixed(6)];
                  })(e),
          }),
        )
      : null,
    p.kind === "speed_limit_zone"
      ? field(
          "Speed limit (m/s)",
          h("input", { id: "prop-speed", type: "number", step: "0.1", min: "0", value: p.max_speed, onchange: set("change speed limit", (g, v) => (g.properties.max_speed = v.trim() === "" ? null : Number(v))) }),
        )
      : null,
    vertex,
    h("button", { id: "delete-rule", type: "button", class: "danger", onclick: () => view.deleteRule(i) }, `Delete rule ${f.id}`),
  );
}

export function poiDetails(view, name) {
  const p = view.doc.pois.find((q) => q.name === name);
  if (!p) return null;
  if (!view.canEditPois) return h("p", { class: "muted" }, `${p.name}: x ${fmt(p.x)} m, y ${fmt(p.y)} m`);
  const err = h("p", { class: "rule-error", id: "poi-name-error", role: "alert", hidden: true });
  const num = (axis) =>
    field(
      `${axis} (m)`,
      h("input", {
        id: `poi-${axis}`,
        type: "number",
        step: "0.1",
        value: p[axis],
        onchange: (e) => {
          view.doc.begin("move point", { pois: true });
          view.doc.movePoi(p.name, axis === "x" ? [Number(e.target.value), p.y] : [p.x, Number(e.target.value)]);
          view.changed("point moved", { props: false });
        },
      }),
    );
  return h(
    "div",
    { class: "props", id: "poi-props" },
    field(
      "Point name",
      h("input", {
        id: "poi-name",
        value: p.name,
        "aria-describedby": "poi-name-error",
        onchange: (e) => {
          const v = e.target.value.trim();
          const ok = v && view.doc.renamePoi(p.name, v);
          err.textContent = ok || v === p.name ? "" : v ? `Another point is called ${v}.` : "A point needs a name.";
          err.hidden = !err.textContent;
          if (ok) view.changed("point renamed", { props: false });
        },
      }),
      err,
    ),
    num("x"),
    num("y"),
    h("button", { id: "delete-poi", type: "button", class: "danger", onclick: () => view.deletePoi(p.name) }, `Delete point ${p.name}`),
  );
}

export async function confirmDelete(what, detail) {
  return confirmDialog({ title: `Delete ${what}?`, body: [h("p", {}, detail)], confirm: "Delete", cancel: "Keep it", danger: true, id: "confirm-delete" });
}
