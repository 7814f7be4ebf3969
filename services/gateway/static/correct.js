// Correcting a shown path (thesis chapter 9 and 10.2): the operator drags via-points off the
// path, or clicks a sequence of points; each change asks the planner for a preview (POST
// /sessions/{id}/corrections/preview): the shortest lattice path through the via-points under the
// session's current weights, with its duration, the rules it breaks and whether the rules can
// explain it. Only the previewed path is sent (its edges), never the raw points.
//
// Mouse: press on the path and drag to place a via-point there, drag a via-point to move it,
// click elsewhere to add one. Keys: C starts correcting, Space (map focused) places a via-point at
// the keyboard cursor, Delete removes the last one, Enter sends, Esc cancels.

import { describe } from "./api.js";
import { confirmDialog, h, repeated, seconds, signed } from "./dom.js";
import { openProposals } from "./proposals.js";
import { violationText } from "./query.js";
import { ruleOf } from "./sessions.js";

export const FIX_COLOUR = "#2e7d32";
const NEAR_PX = 9;

const px = (m, a, b) => {
  const [ax, ay] = m.toScreen(a);
  const [bx, by] = m.toScreen(b);
  return Math.hypot(ax - bx, ay - by);
};

// Arc position (m) of the point of `line` nearest to `p`, and that distance in pixels.
function along(m, line, p) {
  let best = { s: 0, d: Infinity };
  let s0 = 0;
  for (let i = 1; i < line.length; i++) {
    const [a, b] = [line[i - 1], line[i]];
    const dx = b[0] - a[0];
    const dy = b[1] - a[1];
    const len = Math.hypot(dx, dy);
    const t = len ? Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (len * len))) : 0;
    const q = [a[0] + t * dx, a[1] + t * dy];
    const d = px(m, q, p);
    if (d < best.d) best = { s: s0 + t * len, d };
    s0 += len;
  }
  return best;
}

// Start correcting path `of` ("a" or "b") of the pending query.
export function startCorrecting(view, of = view.picked || "a") {
  if (!view.canAnswer || !view.status?.pending || view.blocked()) return; // not while its answer is on its way
  const q = view.status.pending;
  const which = q[of] ? of : "a";
  view.fix = { iteration: q.iteration, of: which, via: [], preview: null, asked: 0, error: null, tool: null, ...shownTo(view, which) };
  view.queryMode = "correct";
  view.rerender();
  view.app.notice("Drag the path to where it should go, or click points it should pass, in order. Enter sends, Esc cancels.");
  view.app.map.canvas.focus();
}

// What a correction was drawn against: the task, the spec version and the path shown.
const shownTo = (view, of) => ({ task: view.status.pending.task_id, version: view.status.spec_version, path: JSON.stringify(view.status.pending[of].poses) });

// A correction being drawn belongs to the query it was started on; when the query changed under
// it (answered elsewhere, or the session moved to another spec version), say what became of it.
// The same query of the same task planned again keeps the via-points, previewed again (the
// preview was planned on the old version: sending it would send a path the page no longer shows).
// A correction on its way whose own push shows the next query (or the result) before its reply
// was sent: it ends without a word (sendCorrection says it was sent).
export function reconcileFix(view) {
  if (view.queryMode !== "correct") return;
  const s = view.status;
  const q = s.pending;
  const fix = view.fix;
  const n = fix?.via.length || 0;
  const points = `${n} via-point${n === 1 ? "" : "s"}`;
  const sent = Boolean(fix) && view.sending(fix.iteration) && fix.iteration !== q?.iteration;
  if (!q || sent) {
    [view.fix, view.queryMode] = [null, "compare"];
    if (n && !sent) view.app.notice(`${view.app.noticeText()} The session is done: your correction (${points}) was not sent.`.trim());
    return;
  }
  if (fix && fix.iteration === q.iteration && fix.task === q.task_id && q[fix.of]) {
    const now = shownTo(view, fix.of);
    if (now.version === fix.version && now.path === fix.path) return;
    Object.assign(fix, now);
    if (!n) return;
    view.app.notice(`The session now runs on ${s.spec_id} version ${s.spec_version}: path ${fix.of.toUpperCase()} of iteration ${q.iteration} was planned again. Your correction (${points}) is kept and previewed again.`);
    queueMicrotask(() => refresh(view)); // after this drawing: a preview redraws
    return;
  }
  // another query: the correction was not sent, say so
  const was = !fix
    ? "The query changed meanwhile"
    : fix.iteration !== q.iteration
      ? `Iteration ${fix.iteration} was answered meanwhile`
      : `Iteration ${q.iteration} changed meanwhile (it now asks about task ${q.task_id} on ${s.spec_id} version ${s.spec_version})`;
  view.app.notice(`${was}: your correction${n ? ` (${points})` : ""} was not sent. This is iteration ${q.iteration}.`);
  view.fix = null;
  view.queryMode = "compare";
}

// What leaving the session page would lose: a correction drawn but not sent, a proposal's edit.
export function unsentWork(view) {
  if (view.app.current !== "sessions" || view.mode === "list") return null;
  const n = view.queryMode === "correct" ? view.fix?.via.length || 0 : 0;
  const out = [];
  if (n) out.push(`Your correction of iteration ${view.fix.iteration} (${n} via-point${n === 1 ? "" : "s"}) is not sent.`);
  const editing = view.editForm?.touched && openProposals(view.status).some((p) => p.proposal_id === view.editForm.id);
  if (editing) out.push(`Your edit of proposed rule ${view.editForm.id} is not saved.`);
  return out.length ? out.join(" ") : null;
}

export function askLeave(view) {
  return confirmDialog({
    title: "Leave without sending?",
    body: [h("p", {}, unsentWork(view)), h("p", {}, "It is lost if you leave now.")],
    confirm: "Leave",
    cancel: "Stay",
    danger: true,
    id: "confirm-discard",
  });
}

export function stopCorrecting(view, said = "Correction cancelled.") {
  view.fix = null;
  view.queryMode = "compare";
  view.app.notice(said);
  view.rerender();
  view.panel.querySelector("#correct")?.focus();
}

// The line the via-points are ordered along: the path being corrected.
const reference = (view) => view.status.pending[view.fix.of].poses.map((p) => [p[0], p[1]]);

function insert(view, pt) {
  const m = view.app.map;
  const line = reference(view);
  const s = along(m, line, pt).s;
  const vias = view.fix.via;
  let k = vias.findIndex((v) => along(m, line, v).s > s);
  if (k < 0) k = vias.length;
  vias.splice(k, 0, pt);
  return k;
}

// Ask for the snapped path of the current via-points (the latest answer wins).
export async function refresh(view) {
  const fix = view.fix;
  if (!fix) return;
  const asked = ++fix.asked;
  fix.preview = null;
  fix.error = null;
  if (!fix.via.length) return view.rerender();
  view.rerender();
  try {
    const body = { iteration: view.status.pending.iteration, correction: { via: fix.via.map(([x, y]) => [+x.toFixed(3), +y.toFixed(3)]) } };
    const p = await view.app.api.post(`/sessions/${view.sessionId}/corrections/preview`, body);
    if (view.fix !== fix || asked !== fix.asked) return;
    fix.preview = p;
    view.app.announce(`Snapped: ${seconds(p.path.travel_time)}, ${p.path.violations.length ? `breaks ${p.path.violations.length} rules` : "breaks no rule"}.`);
  } catch (err) {
    if (view.fix !== fix || asked !== fix.asked) return;
    fix.error = describe(err);
  }
  view.rerender();
}

export async function sendCorrection(view, e = null) {
  const fix = view.fix;
  const q = view.status?.pending;
  if (!fix?.preview || !q || view.blocked() || repeated(e)) return false;
  const pressed = view.panel.querySelector("#send-fix");
  const next = await view.act(
    pressed,
    "Sending…",
    async () => {
      view.app.notice("Sending the correction: learning from it…");
      return view.app.api.post(`/sessions/${view.sessionId}/answers`, { iteration: q.iteration, correction: { edges: fix.preview.edges } });
    },
    q.iteration,
  );
  if (!next) {
    view.app.notice(""); // not sent: the error says why, and the correction is still here to send again
    return true;
  }
  // the push may have shown the next query already (and ended this correction, reconcileFix); a
  // correction of that query begun since is the operator's, and stays
  const mine = view.fix === fix || view.fix === null;
  if (view.fix === fix) [view.fix, view.queryMode] = [null, "compare"];
  view.app.notice(`Correction of iteration ${q.iteration} sent.`);
  await view.present(next);
  if (mine && view.status === next) view.focusTop(); // off the map: the keys of the next query answer it
  return true;
}

// The map tool of the "correct" mode (one per correction, so a redraw never drops a drag).
export function correctTool(view) {
  view.fix.tool ??= makeTool(view);
  return view.fix.tool;
}

function makeTool(view) {
  const m = view.app.map;
  let grab = null; // {k} a via-point held, or {fresh: true} a press on the path
  const hit = (pt) => view.fix.via.findIndex((v) => px(m, v, pt) < NEAR_PX);
  const onPath = (pt) => along(m, reference(view), pt).d < NEAR_PX;
  return {
    press(pt) {
      const k = hit(pt);
      if (k >= 0) grab = { k };
      else if (onPath(pt)) grab = { fresh: true };
      else grab = null;
      return grab !== null;
    },
    drag(pt) {
      if (!grab) return;
      if (grab.fresh) grab = { k: insert(view, pt) };
      view.fix.via[grab.k] = pt;
      view.layers();
    },
    release(pt, ev, dragged) {
      if (grab && dragged) refresh(view);
      if (dragged) grab = null;
    },
    click(pt) {
      const held = grab;
      grab = null;
      if (held && !held.fresh) return; // a click on a via-point keeps it
      insert(view, pt);
      refresh(view);
    },
    enter() {
      sendCorrection(view);
      return true;
    },
    key(e) {
      if (e.key === "Escape") {
        stopCorrecting(view);
        return true;
      }
      if (e.key === "Delete" || e.key === "Backspace") {
        view.fix.via.pop();
        refresh(view);
        return true;
      }
      return false;
    },
    hover: (pt) => (hit(pt) >= 0 ? "drag to move this via-point" : onPath(pt) ? "drag to correct the path here" : "click: the path passes here"),
    cursorAt: (pt) => (hit(pt) >= 0 || onPath(pt) ? "grab" : "crosshair"),
  };
}

// Map layers of the correct mode: the corrected path faint, via-points, the snapped preview.
export function correctionLayers(view, m) {
  const fix = view.fix;
  const line = reference(view);
  m.layers.paths.push({ points: line, colour: "#546e7a", width: 3, dash: [6, 5], halo: true, label: fix.of.toUpperCase(), labelAt: 0.4 });
  if (fix.preview) {
    const pts = fix.preview.path.poses.map((p) => [p[0], p[1]]);
    m.layers.paths.push({ points: pts, colour: FIX_COLOUR, width: 4.5, halo: true, label: "correction", labelAt: 0.6 });
    m.highlight.rules = new Set(fix.preview.path.violations.map(ruleOf));
    m.highlight.colour = FIX_COLOUR;
  }
  m.layers.vias = fix.via.map((at) => ({ at, colour: FIX_COLOUR }));
}

// The panel of the correct mode: the preview with its duration and the rules it breaks.
export function correctionPanel(view) {
  const fix = view.fix;
  const q = view.status.pending;
  const shown = q[fix.of];
  const p = fix.preview;
  const cons = view.status.constraints;
  const body = !fix.via.length
    ? h("p", { class: "hint" }, "No via-point yet.")
    : fix.error
      ? h("p", { class: "warn", id: "fix-error", role: "alert" }, fix.error)
      : !p
        ? h("p", { class: "muted" }, "Snapping to the lattice…")
        : h(
            "div",
            { class: "candidate picked", id: "fix-preview", style: `border-color: ${FIX_COLOUR}` },
            h("span", { class: "candidate-title", style: `color: ${FIX_COLOUR}` }, "Your correction"),
            h("span", { class: "hint" }, " snapped to the lattice, green"),
            h("p", { class: "duration", id: "fix-duration" }, seconds(p.path.travel_time), h("span", { class: "hint" }, ` (${signed(p.path.travel_time - shown.travel_time)} against path ${fix.of.toUpperCase()})`)),
            h("p", {}, p.path.violations.length ? "Breaks:" : "Breaks no rule"),
            h("ul", { class: "violations" }, p.path.violations.map((v) => h("li", { "data-constraint": v }, violationText(v, cons)))),
            h(
              "p",
              { id: "fix-explained", "data-explained": p.explained ? "yes" : "no" },
              p.explained ? "The rules can explain this path: it teaches their weights." : "No weights of the rules make this path the best: sending it proposes a new rule to the fleet manager.",
            ),
          );
  return h(
    "section",
    { id: "correcting", "aria-labelledby": "correcting-title" },
    h("h3", { id: "correcting-title" }, `Correcting path ${fix.of.toUpperCase()}`),
    h("p", { class: "hint" }, "Drag the path where it should go or click the points it should pass (Space at the keyboard cursor); Delete removes the last point."),
    h("p", { id: "fix-count", role: "status" }, `${fix.via.length} via-point${fix.via.length === 1 ? "" : "s"}`),
    body,
    h(
      "div",
      { class: "answers" },
      h("button", { type: "button", class: "answer primary", id: "send-fix", disabled: !p, onclick: (e) => sendCorrection(view, e) }, "Send correction (Enter)"),
      // while the correction is on its way, it is neither changed nor cancelled (markBusy says so)
      h("button", { type: "button", class: "answer", id: "undo-via", disabled: !fix.via.length, onclick: () => view.blocked() || (fix.via.pop(), refresh(view)) }, "Remove last point (Delete)"),
      h("button", { type: "button", class: "answer", id: "cancel-fix", onclick: () => view.blocked() || stopCorrecting(view) }, "Cancel (Esc)"),
    ),
  );
}
