// The result of a session, for a fleet manager to act on: why it ended, Accept at the top (with
// a preview of every affected robot's new path, then a confirmation), what was learned per rule
// in words and units, each task's and robot's time before and after; the numbers last.

import { describe } from "./api.js";
import { closeControl } from "./close.js";
import { fill, fmt, h, keepFocus, repeated, seconds, signed } from "./dom.js";
import { proposalGhosts, proposalsBlock } from "./proposals.js";
import { progress, violationText } from "./query.js";

const STATUS_CLASS = { "made soft": "soft", learned: "learned", "kept hard": "hard", kept: "hard" };
const PALETTE = ["#1565c0", "#c43e00", "#2e7d32", "#6a1b9a", "#ad1457", "#00695c", "#4e342e"];
const xy = (poses) => (poses || []).map((p) => [p[0], p[1]]);

// What accepting would do (GET /sessions/{id}/accept-preview): every affected robot's path now and
// after, exactly the paths accepting sends, and the revision it writes.
export async function acceptPreview(view) {
  return view.app.api.get(`/sessions/${view.status.session_id}/accept-preview`);
}

function resultLayers(view) {
  const m = view.app.map;
  m.clear();
  m.layers.rules = view.features || [];
  m.layers.pois = m.grid?.points_of_interest || [];
  if (view.preview) {
    view.preview.robots.forEach((r, i) => {
      const c = PALETTE[i % PALETTE.length];
      m.layers.paths.push({ points: xy(r.before.poses), colour: "#546e7a", width: 3, dash: [6, 5], offset: 3 });
      m.layers.paths.push({ points: xy(r.after.poses), colour: c, width: 4, halo: true, label: r.robot_id, labelAt: 0.7 });
    });
  } else {
    for (const t of view.report.tasks) {
      m.layers.paths.push({ points: t.before.poses, colour: "#546e7a", width: 3, dash: [6, 5], offset: 3 });
      m.layers.paths.push({ points: t.after.poses, colour: "#2e7d32", width: 3.5, halo: true });
    }
    m.layers.tasks = view.report.tasks.map((t) => ({ start: t.after.poses[0], goal: t.after.poses.at(-1), label: t.task_id }));
  }
  m.layers.ghosts = proposalGhosts(view.status);
  const soft = new Set(view.revised.rules.filter((x) => x.status === "made soft").map((x) => x.rule_id));
  m.highlight.rules = soft;
  m.highlight.colour = "#2e7d32";
  m.redraw();
}

// The latest version of the session's specification: a session learned on an older one can no
// longer be accepted. Whether it was accepted is the session's own `accepted` field.
async function acceptState(view) {
  view.latest = (await view.app.api.get(`/specs/${view.status.spec_id}`)).version; // the latest alone, not the history
}

const when = (at) => new Date(at).toLocaleString();

// How the session ended for good, for every role: accepted (by whom, when, the version written)
// or closed without accepting (by whom, when, why).
function endedNote(s) {
  if (s.accepted)
    return h("p", { id: "accepted", role: "status" }, `Accepted: ${s.spec_id} version ${s.accepted.version}, by ${s.accepted.by} on ${when(s.accepted.at)}. Robots on this specification get their new paths.`);
  if (s.closure)
    return h("p", { id: "closure", role: "status" }, `Closed without accepting, by ${s.closure.by} on ${when(s.closure.at)}${s.closure.reason ? `: ${s.closure.reason}` : ""}. Nothing it learned was written; its robots went back to their fleet tasks or were told to stop.`);
  return null;
}

function acceptBlock(view) {
  const s = view.status;
  const ended = endedNote(s);
  if (!view.canAccept) return ended || h("p", { class: "muted", id: "accept-block" }, "A fleet manager accepts the revised specification.");
  const box = (...kids) => h("section", { class: "accept", id: "accept-block", "aria-labelledby": "accept-title" }, h("h3", { id: "accept-title" }, "Accept"), ...kids);
  if (s.accepted) return box(ended, h("button", { id: "accept", type: "button", class: "primary", disabled: true }, "Accepted"));
  if (s.closure) return box(ended, h("button", { id: "accept", type: "button", class: "primary", disabled: true }, "Accept as a new spec version"));
  if (view.latest !== s.spec_version)
    return box(
      h("p", { id: "accepted" }, `${s.spec_id} has moved on to version ${view.latest} since this session learned on version ${s.spec_version}; accepting would be refused. Start a session on the latest version.`),
      h("button", { id: "accept", type: "button", class: "primary", disabled: true }, "Accept as a new spec version"),
    );
  if (!view.preview)
    return box(
      h("p", {}, `Writes version ${s.spec_version + 1} of ${s.spec_id} with the learned weights; robots driving on it get new paths (not those another session holds).`),
      h("button", { id: "accept", type: "button", class: "primary", onclick: (e) => repeated(e) || showPreview(view, e.currentTarget) }, "Preview and accept…"),
    );
  const rows = view.preview.robots.map((r) =>
    h(
      "tr",
      { "data-robot": r.robot_id },
      h("td", {}, r.robot_id),
      h("td", {}, r.task_id),
      h("td", { class: "num" }, seconds(r.before.travel_time)),
      h("td", { class: "num" }, seconds(r.after.travel_time)),
      h("td", { class: "num" }, r.changed ? signed(r.after.travel_time - r.before.travel_time) : "unchanged"),
    ),
  );
  const n = view.preview.robots.length;
  const moved = view.preview.robots.filter((r) => r.changed).length;
  const said = !n
    ? "No robot drives on this specification: accepting changes no robot's path."
    : moved === n
      ? `${n === 1 ? "This robot gets" : `These ${n} robots get`} a new path (dashed grey: now; coloured: after accepting):`
      : `${moved} of the ${n} robots on this specification get${moved === 1 ? "s" : ""} a new path; the others keep theirs (dashed grey: now; coloured: after accepting):`;
  const held = Object.entries(view.preview.held || {});
  return box(
    h("p", { id: "accept-said" }, said),
    held.length
      ? h("p", { id: "accept-held" }, `Not sent anything: ${held.map(([robot, sid]) => `${robot} (held by session ${sid})`).join(", ")}; each drives its session's paths until that session is accepted or closed.`)
      : null,
    rows.length
      ? h("table", { id: "accept-preview" }, h("tr", {}, ["robot", "task", "now", "after", "change"].map((c) => h("th", { scope: "col" }, c))), rows)
      : null,
    h(
      "div",
      { class: "toolbar" },
      h("button", { id: "accept-confirm", type: "button", class: "primary", onclick: (e) => repeated(e) || accept(view, e.currentTarget) }, `Confirm: accept as version ${s.spec_version + 1}`),
      h("button", { id: "accept-cancel", type: "button", onclick: () => view.blocked() || ((view.preview = null), renderResult(view)) }, "Cancel"),
    ),
  );
}

async function showPreview(view, button) {
  if (view.blocked()) return;
  const preview = await view.act(button, "Planning…", async () => {
    view.app.notice("Planning every affected robot's new path…");
    return acceptPreview(view);
  });
  view.app.notice("");
  if (!preview) return;
  view.preview = preview;
  await renderResult(view);
  view.panel.querySelector("#accept-confirm")?.focus();
}

async function accept(view, button) {
  if (view.blocked()) return;
  // the iteration previewed: a session that changed since is refused rather than accepted unseen
  const iteration = view.preview.revision.iteration;
  const sid = view.sessionId;
  const now = await view.act(button, "Accepting…", async () => {
    await view.app.api.post(`/sessions/${sid}/accept`, { iteration });
    return view.app.api.get(`/sessions/${sid}`); // accepted: its `accepted` says so (its push is no news from elsewhere)
  });
  view.preview = null;
  try {
    await acceptState(view);
    await view.present(now ?? (await view.app.api.get(`/sessions/${sid}`))); // or as it is now
  } catch (err) {
    view.app.showError(describe(err));
  }
  view.panel.querySelector("#accept")?.focus();
}

// What was learned, rule by rule, in the server's words (GET /sessions/{id}/revised-spec).
function learnedList(view) {
  const rev = view.revised;
  const order = { "made soft": 0, learned: 1, "kept hard": 2, kept: 3 };
  const rules = [...rev.rules].sort((a, b) => order[a.status] - order[b.status]);
  return h(
    "ul",
    { id: "learned", class: "learned" },
    rules.map((r) =>
      h(
        "li",
        { "data-rule": r.rule_id, "data-status": r.status },
        h("span", { class: `badge ${STATUS_CLASS[r.status]}` }, r.status),
        h("b", {}, ` ${r.rule_name}`),
        ` — ${r.words}`,
        h(
          "details",
          {},
          h("summary", {}, "details"),
          h("ul", {}, r.constraints.map((i) => h("li", {}, `${violationText(rev.constraints[i].label, view.status.constraints)}: ${rev.constraints[i].words}`))),
        ),
      ),
    ),
  );
}

function rawTable(view) {
  const rev = view.revised;
  const probabilistic = !rev.constraints.some((x) => x.interval) || rev.constraints.some((x) => x.posterior_std !== null);
  const row = (x) =>
    h(
      "tr",
      { "data-constraint": x.label, "data-weight": x.weight === null ? "" : x.weight },
      h("td", {}, violationText(x.label, view.status.constraints)),
      h("td", { class: "num" }, x.weight === null ? "hard" : fmt(x.weight, 3)),
      h(
        "td",
        { class: "num" },
        probabilistic && x.posterior_std !== null
          ? `± ${fmt(x.posterior_std, 3)}`
          : x.interval
            ? `${fmt(x.interval[0], 3)} to ${fmt(x.interval[1], 3)}`
            : "–",
      ),
      h("td", {}, x.unit),
      h("td", {}, x.status),
    );
  return h(
    "details",
    { id: "raw" },
    h("summary", {}, "Every constraint's weight (for analysts)"),
    h("table", { id: "revised" }, h("tr", {}, ["constraint", "weight", probabilistic ? "posterior sd" : "range", "unit", "status"].map((c) => h("th", { scope: "col" }, c))), rev.constraints.map(row)),
  );
}

export async function renderResult(view) {
  const s = view.status;
  const r = view.report;
  if (view.canAccept && s.state !== "accepted" && s.state !== "closed") await acceptState(view);
  resultLayers(view);
  const cons = s.constraints;
  const taskRow = (t) =>
    h(
      "tr",
      { "data-task": t.task_id },
      h("td", {}, t.task_id),
      h("td", { class: "num" }, seconds(t.before.travel_time)),
      h("td", { class: "num" }, seconds(t.after.travel_time)),
      h("td", { class: "num" }, signed(t.after.travel_time - t.before.travel_time)),
      h("td", {}, t.changed ? (t.after.violations.length ? `now breaks ${t.after.violations.map((v) => violationText(v, cons)).join("; ")}` : "new path, breaks nothing") : "unchanged"),
    );
  const byTask = new Map(r.tasks.map((t) => [t.task_id, t]));
  const robotRows = Object.entries(s.robots || {}).flatMap(([task, robots]) =>
    robots.map((robot) => {
      const t = byTask.get(task);
      return h("tr", { "data-robot": robot }, h("td", {}, robot), h("td", {}, task), h("td", { class: "num" }, seconds(t?.before.travel_time)), h("td", { class: "num" }, seconds(t?.after.travel_time)));
    }),
  );
  const ratio = r.time_ratio;
  const focused = document.activeElement;
  fill(
    view.panel,
    h("a", { href: "/ui/sessions", class: "back", onclick: (e) => (e.preventDefault(), view.app.navigate("/ui/sessions")) }, "← all sessions"),
    h("h2", { id: "result-title", tabindex: "-1" }, `Result of session ${s.session_id}`),
    h("p", { class: "muted", id: "session-what" }, view.sessionLabel(s)),
    progress(view),
    h("p", { id: "ended" }, h("b", {}, "Why it ended: "), s.ended_because || (s.done ? "done" : "still open: answer its next query")),
    acceptBlock(view),
    closeControl(view),
    proposalsBlock(view),
    ...(s.notes || []).map((n) => h("p", { class: "warn" }, n)),
    h("h3", {}, "What was learned, rule by rule"),
    learnedList(view),
    h("h3", {}, "Each task's time"),
    h("p", { class: "hint" }, "Before: every rule obeyed (dashed grey on the map); after: with the learned weights (green)."),
    h("table", { id: "task-changes" }, h("tr", {}, ["task", "before", "after", "change", "path"].map((c) => h("th", { scope: "col" }, c))), r.tasks.map(taskRow)),
    robotRows.length ? [h("h3", {}, "Each robot of the session"), h("table", { id: "robot-changes" }, h("tr", {}, ["robot", "task", "before", "after"].map((c) => h("th", { scope: "col" }, c))), robotRows)] : null,
    h(
      "p",
      { id: "ratios" },
      `On average the tasks take ${fmt(ratio.before, 2)}× the time of the fastest path that ignores every rule before, and ${fmt(ratio.after, 2)}× after. `,
      `How much the rules narrow the choice of routes (entropy ratio, 1 = not at all): ${fmt(r.entropy_ratio.before, 2)} before, ${fmt(r.entropy_ratio.after, 2)} after.`,
    ),
    view.revised.regions?.length
      ? h(
          "div",
          { id: "regions" },
          h("h3", {}, "Most likely paths"),
          h(
            "table",
            {},
            h("tr", {}, ["task", "probability", "duration"].map((c) => h("th", { scope: "col" }, c))),
            view.revised.regions.map((g) => h("tr", {}, h("td", {}, g.task_id), h("td", { class: "num" }, fmt(g.posterior, 3)), h("td", { class: "num" }, seconds(g.travel_time)))),
          ),
        )
      : null,
    rawTable(view),
  );
  view.markShown(); // drawn while a change of this page's is on its way
  keepFocus(view.panel, focused);
}
