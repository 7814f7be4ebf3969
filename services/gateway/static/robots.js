// Robots: each simulated robot's current path, specification version and driving style (the robot
// type's style its path was planned on), updated live, and the learning session holding it, if one
// does (new versions and fleet documents leave it on that session's paths until the session is
// accepted or closed). Each robot's last status report (where it is, what it does) and how long
// ago the gateway heard it: pushed as the robots report, the age counted on here each second.

import { h } from "./dom.js";

const PALETTE = ["#1565c0", "#c43e00", "#2e7d32", "#6a1b9a", "#c62828", "#00695c", "#5d4037"];

// The driving style a robot's path was planned on (RobotRecord.style), in words.
export function styleWords(r) {
  if (!r.poses?.length) return "";
  if (!r.style) return "none (the specification's lattice)";
  const set = r.style.control_set === "full" ? "every feasible connection" : "learned control set";
  return `${r.style.robot_type} v${r.style.version}, ${set}`;
}

// A status report's position, in words (RobotStatus: x, y in metres, heading in radians).
export function positionWords(s) {
  if (!s || s.x === null || s.x === undefined) return "";
  const deg = Math.round((s.heading * 180) / Math.PI);
  return `${s.x.toFixed(1)}, ${s.y.toFixed(1)} m, ${deg}°`;
}

export function stateWords(s) {
  if (!s) return "";
  if (s.state === "driving") return `driving ${Math.round(s.progress * 100)} %, ${s.speed.toFixed(1)} m/s`;
  return s.state;
}

export function heardWords(seconds) {
  if (seconds === null || seconds === undefined) return "never";
  return `${Math.max(0, Math.round(seconds))} s ago`;
}

export class RobotsView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.robots = new Map();
    this.heard = new Map(); // robot id -> {status, at}: the last report and when (performance.now()) it was received
    setInterval(() => {
      if (this.app.current === "robots") this.showAges();
    }, 1000);
  }

  hear(robotId, status, ageS) {
    if (status) this.heard.set(robotId, { status, at: performance.now() - ageS * 1000 });
  }

  age(robotId) {
    const h = this.heard.get(robotId);
    return h ? (performance.now() - h.at) / 1000 : null;
  }

  title() {
    return "Robots";
  }

  async show() {
    const doc = await this.app.api.get("/fleet/robots");
    this.robots = new Map(doc.robots.map((r) => [r.robot_id, r]));
    this.heard = new Map();
    for (const r of [...doc.robots, ...(doc.without_path || [])]) this.hear(r.robot_id, r.status, r.status_age_s);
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

  // Pushed status reports (those heard in the last half second): their rows' cells change (a
  // robot first heard gets its row).
  onStatus(body) {
    let missing = false;
    for (const r of body.robots) {
      this.hear(r.robot_id, r.status, r.status_age_s);
      if (this.app.current !== "robots") continue;
      const row = this.panel.querySelector(`tr[data-robot="${CSS.escape(r.robot_id)}"]`);
      if (!row) {
        missing = true;
        continue;
      }
      row.querySelector(".position").textContent = positionWords(r.status);
      row.querySelector(".state").textContent = stateWords(r.status);
      row.querySelector(".heard").textContent = heardWords(this.age(r.robot_id));
    }
    if (missing) this.render();
  }

  showAges() {
    for (const row of this.panel.querySelectorAll("tr[data-robot]")) {
      row.querySelector(".heard").textContent = heardWords(this.age(row.dataset.robot));
    }
  }

  render() {
    const heardOnly = [...this.heard.keys()].filter((id) => !this.robots.has(id)).map((id) => ({ robot_id: id, heardOnly: true }));
    const rows = [...this.robots.values(), ...heardOnly].sort((a, b) => a.robot_id.localeCompare(b.robot_id));
    const colour = (i) => PALETTE[i % PALETTE.length];
    const m = this.app.map;
    m.clear();
    m.layers.pois = m.grid?.points_of_interest || [];
    const sent = rows.filter((r) => !r.heardOnly);
    const colourOf = new Map(sent.map((r, i) => [r.robot_id, colour(i)]));
    m.layers.paths = sent.map((r, i) => ({ points: r.poses, colour: colour(i), width: 3.5, halo: true, offset: (i % 3) * 3, label: r.robot_id }));
    m.redraw();
    this.panel.replaceChildren(
      h("h2", {}, "Robots"),
      rows.length
        ? h(
            "table",
            { id: "robots" },
            h(
              "tr",
              {},
              ["robot", "position", "state", "last heard", "spec", "driving style", "task", "duration", "why", "held by"].map((c) =>
                h("th", { scope: "col" }, c),
              ),
            ),
            rows.map((r) => {
              const status = this.heard.get(r.robot_id)?.status;
              const path = r.heardOnly
                ? h("td", { colspan: 6, class: "muted" }, "sent no path")
                : [
                    h("td", { class: "spec-version" }, `${r.spec_id} v${r.spec_version}`),
                    h("td", { class: "style" }, styleWords(r)),
                    h("td", {}, r.task_id),
                    h("td", { class: "num" }, `${Number(r.duration_s).toFixed(1)} s`),
                    h("td", { class: "muted" }, r.reason),
                    h("td", { class: "held-by" }, r.held_by ? `session ${r.held_by}` : ""),
                  ];
              return h(
                "tr",
                { "data-robot": r.robot_id },
                h("td", { style: r.heardOnly ? "font-weight: 600" : `color: ${colourOf.get(r.robot_id)}; font-weight: 600` }, r.robot_id),
                h("td", { class: "position num" }, positionWords(status)),
                h("td", { class: "state" }, stateWords(status)),
                h("td", { class: "heard num" }, heardWords(this.age(r.robot_id))),
                path,
              );
            }),
          )
        : h("p", {}, "No robot has been sent a path or reported its status yet. Assign robots to tasks (PUT /fleet/assignments)."),
    );
  }
}
