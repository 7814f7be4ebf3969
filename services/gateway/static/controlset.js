// A robot type's learned control set in the Driving styles view: its connections (motion
// primitives) from one start state drawn on a small SVG, each along its trajectory, with how
// many there are, k, the t-error and the solver's gap (GET /robot-types/{type}/style/control-set).

import { describe } from "./api.js";
import { h } from "./dom.js";

const NS = "http://www.w3.org/2000/svg";
const SPEEDS = ["#1565c0", "#c43e00", "#2e7d32", "#6a1b9a", "#00695c"]; // by end speed level
const SIZE = 260; // px: the drawing's width and height
const fixed = (x, digits) => (x === null || x === undefined ? "∞" : Number(x).toFixed(digits));

function svg(tag, attrs = {}, ...kids) {
  const el = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
  for (const kid of kids.flat()) if (kid !== null && kid !== undefined) el.append(kid instanceof Node ? kid : document.createTextNode(String(kid)));
  return el;
}

const startKey = (p) => `${p.start_heading_deg}|${p.start_speed_mps}`;
const startWords = (p) => `heading ${p.start_heading_deg}°, ${p.start_speed_mps} m/s`;

// "gap 0 % (milp: proven optimal)", "gap 86.7 % (greedy)", or nothing when the style has none.
export function gapWords(d) {
  if (d.gap === null || d.gap === undefined) return d.method ? `found by ${d.method}` : "";
  const proven = d.gap <= 1e-6 ? ": proven optimal" : "";
  return `gap ${fixed(100 * d.gap, 1)} %${d.method ? ` (${d.method}${proven})` : proven}`;
}

export class ControlSet {
  constructor(view) {
    this.view = view;
    this.type = null; // the robot type drawn
    this.start = null; // the start state drawn (startKey)
    this.drawing = null;
    this.problem = null;
    this.el = h("section", { id: "control-set", "aria-labelledby": "control-set-title" });
  }

  // The latest style of `type` (default: the one drawn, else the first listed), drawn anew.
  async load(styles) {
    const type = styles.some((s) => s.robot_type === this.type) ? this.type : styles[0]?.robot_type ?? null;
    this.type = type;
    this.drawing = this.problem = null;
    if (type !== null) {
      try {
        const d = await this.view.app.api.get(`/robot-types/${encodeURIComponent(type)}/style/control-set`);
        if (this.type !== type) return; // another type was chosen meanwhile
        this.drawing = d;
        const starts = d.primitives.map(startKey);
        if (!starts.includes(this.start)) this.start = starts[0] ?? null;
      } catch (err) {
        if (this.type !== type) return;
        this.problem = describe(err);
      }
    }
    this.render(styles);
  }

  render(styles = this.view.styles) {
    const d = this.drawing;
    if (!styles.length) return this.el.replaceChildren();
    const pick = h(
      "select",
      { id: "cs-type", onchange: (e) => ((this.type = e.target.value), this.load(styles)) },
      styles.map((s) => h("option", { value: s.robot_type, selected: s.robot_type === this.type }, s.robot_type)),
    );
    const head = [h("h3", { id: "control-set-title" }, "Control set"), h("p", {}, h("label", { for: "cs-type" }, "Robot type "), pick)];
    if (this.problem) return this.el.replaceChildren(...head, h("p", { class: "warn", id: "cs-problem" }, this.problem));
    if (!d) return this.el.replaceChildren(...head);
    const starts = [...new Map(d.primitives.map((p) => [startKey(p), p])).values()];
    const shown = d.primitives.filter((p) => startKey(p) === this.start);
    const start = h(
      "select",
      { id: "cs-start", onchange: (e) => ((this.start = e.target.value), this.render(styles)) },
      starts.map((p) => h("option", { value: startKey(p), selected: startKey(p) === this.start }, startWords(p))),
    );
    const gap = gapWords(d);
    this.el.replaceChildren(
      ...head,
      h(
        "p",
        { id: "cs-summary" },
        `${d.robot_type} v${d.version} (${d.name}): ${d.connections} connections in all, at most k = ${d.k} per start state; t-error ${fixed(d.t_error, 3)}${gap ? `; ${gap}` : ""}.`,
      ),
      h("p", {}, h("label", { for: "cs-start" }, "From the start state "), start, ` (${shown.length} connection${shown.length === 1 ? "" : "s"})`),
      this.picture(d, shown),
      h(
        "p",
        { class: "hint", id: "cs-legend" },
        "Ends by speed: ",
        d.speeds_mps.map((v, i) => [h("span", { style: `color: ${SPEEDS[i % SPEEDS.length]}; font-weight: 600` }, `${v} m/s`), i < d.speeds_mps.length - 1 ? ", " : ""]),
        `; a tick shows the end heading, dots the lattice positions (${d.step_m} m apart).`,
      ),
      h(
        "details",
        {},
        h("summary", {}, "The connections as a table"),
        h(
          "table",
          { id: "cs-table" },
          h("tr", {}, ["end x (m)", "end y (m)", "end heading", "end speed"].map((c) => h("th", { scope: "col" }, c))),
          shown.map((p) =>
            h("tr", {}, h("td", { class: "num" }, fixed(p.end_x_m, 2)), h("td", { class: "num" }, fixed(p.end_y_m, 2)), h("td", { class: "num" }, `${p.end_heading_deg}°`), h("td", { class: "num" }, `${p.end_speed_mps} m/s`)),
          ),
        ),
      ),
    );
  }

  // The connections from one start as paths in metres (x ahead, y to the left: up on the screen),
  // over the lattice positions they may reach; each ends in a tick along its end heading.
  picture(d, shown) {
    const pts = [[0, 0], ...d.primitives.flatMap((p) => p.points)];
    const xs = pts.map((p) => p[0]);
    const ys = pts.map((p) => p[1]);
    const pad = d.step_m * 0.6;
    const [x0, x1, y0, y1] = [Math.min(...xs) - pad, Math.max(...xs) + pad, Math.min(...ys) - pad, Math.max(...ys) + pad];
    const scale = SIZE / Math.max(x1 - x0, y1 - y0);
    const at = ([x, y]) => [+((x - x0) * scale).toFixed(1), +((y1 - y) * scale).toFixed(1)];
    const dots = [];
    for (let i = Math.ceil(x0 / d.step_m); i * d.step_m <= x1; i++)
      for (let j = Math.ceil(y0 / d.step_m); j * d.step_m <= y1; j++) {
        const [cx, cy] = at([i * d.step_m, j * d.step_m]);
        dots.push(svg("circle", { cx, cy, r: 1.5, class: "cs-dot" }));
      }
    const level = (v) => Math.max(0, d.speeds_mps.indexOf(v));
    const paths = shown.map((p) => {
      const colour = SPEEDS[level(p.end_speed_mps) % SPEEDS.length];
      const rad = (p.end_heading_deg * Math.PI) / 180;
      const [ex, ey] = at([p.end_x_m, p.end_y_m]);
      const [tx, ty] = at([p.end_x_m + 0.25 * d.step_m * Math.cos(rad), p.end_y_m + 0.25 * d.step_m * Math.sin(rad)]);
      return svg(
        "g",
        { class: "cs-primitive", "data-end": `${p.end_x_m},${p.end_y_m},${p.end_heading_deg},${p.end_speed_mps}` },
        svg("polyline", { points: p.points.map((q) => at(q).join(",")).join(" "), fill: "none", stroke: colour, "stroke-width": 1.6 }),
        svg("line", { x1: ex, y1: ey, x2: tx, y2: ty, stroke: colour, "stroke-width": 2.5 }),
      );
    });
    const [sx, sy] = at([0, 0]);
    const label = `${shown.length} connections of ${d.robot_type} v${d.version} from ${shown[0] ? startWords(shown[0]) : "no start"}`;
    return svg(
      "svg",
      { id: "cs-drawing", role: "img", "aria-label": label, width: SIZE, height: SIZE, viewBox: `0 0 ${SIZE} ${SIZE}` },
      svg("title", {}, label),
      dots,
      paths,
      svg("circle", { cx: sx, cy: sy, r: 4, class: "cs-start" }),
    );
  }
}
