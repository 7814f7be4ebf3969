// Robots: each simulated robot's current path, specification version and driving style (the robot
// type's style its path was planned on), updated live, and the learning session holding it, if one
// does (new versions and fleet documents leave it on that session's paths until the session is
// accepted or closed).

import { h } from "./dom.js";

const PALETTE = ["#1565c0", "#c43e00", "#2e7d32", "#6a1b9a", "#c62828", "#00695c", "#5d4037"];

// The driving style a robot's path was planned on (RobotRecord.style), in words.
export function styleWords(r) {
  if (!r.poses?.length) return "";
  if (!r.style) return "none (the specification's lattice)";
  const set = r.style.control_set === "full" ? "every feasible connection" : "learned control set";
  return `${r.style.robot_type} v${r.style.version}, ${set}`;
}

export class RobotsView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.robots = new Map();
  }

  title() {
    return "Robots";
  }

  async show() {
    const doc = await this.app.api.get("/fleet/robots");
    this.robots = new Map(doc.robots.map((r) => [r.robot_id, r]));
    const first = doc.robots[0];
    if (first) {
      const spec = await this.app.api.get(`/specs/${first.spec_id}/versions/${first.spec_version}`);
      await this.app.showMap(spec.map_hash);
    } else {
      const specs = await this.app.api.get("/specs");
      if (specs[0]) await this.app.showMap(specs[0].map_hash);
    }
    if (this.app.current === "robots") this.render(); // else left before it was drawn
  }

  // A push notice carries the robot's new record.
  onEvent(body) {
    this.robots.set(body.robot.robot_id, body.robot);
    if (this.app.current === "robots") this.render();
  }

  render() {
    const rows = [...this.robots.values()].sort((a, b) => a.robot_id.localeCompare(b.robot_id));
    const colour = (i) => PALETTE[i % PALETTE.length];
    const m = this.app.map;
    m.clear();
    m.layers.pois = m.grid?.points_of_interest || [];
    m.layers.paths = rows.map((r, i) => ({ points: r.poses, colour: colour(i), width: 3.5, halo: true, offset: (i % 3) * 3, label: r.robot_id }));
    m.redraw();
    this.panel.replaceChildren(
      h("h2", {}, "Robots"),
      rows.length
        ? h(
            "table",
            { id: "robots" },
            h("tr", {}, ["robot", "spec", "driving style", "task", "duration", "why", "held by"].map((c) => h("th", { scope: "col" }, c))),
            rows.map((r, i) =>
              h(
                "tr",
                { "data-robot": r.robot_id },
                h("td", { style: `color: ${colour(i)}; font-weight: 600` }, r.robot_id),
                h("td", { class: "spec-version" }, `${r.spec_id} v${r.spec_version}`),
                h("td", { class: "style" }, styleWords(r)),
                h("td", {}, r.task_id),
                h("td", { class: "num" }, `${Number(r.duration_s).toFixed(1)} s`),
                h("td", { class: "muted" }, r.reason),
                h("td", { class: "held-by" }, r.held_by ? `session ${r.held_by}` : ""),
              ),
            ),
          )
        : h("p", {}, "No robot has been sent a path yet. Assign robots to tasks (PUT /fleet/assignments)."),
    );
  }
}
