// What the mouse and the keys do on the map in Map & rules, and when picking a point.
//
// Editing rules works as in common zone editors: click a rule to select it (again to cycle
// through overlapping ones); only a selected rule moves when dragged; its corners are square
// handles (drag to move, double-click or Delete to remove) and the circles on its edges add a
// corner (drag or click). Dragging anywhere else pans. Points snap to other corners within 8 px
// and to the snapping grid (Alt while dragging: no snapping). By keyboard (map focused): arrows
// move the cursor, Enter selects or places at it, Shift+arrows move the selection, [ and ]
// pick the previous / next corner, I adds a corner, Delete removes, F finishes a drawing.

import { pointInRing, ringOf } from "./mapview.js";
import { verticesOf } from "./editor.js";

const HANDLE_PX = 9;
const dist = (m, a, b) => {
  const [ax, ay] = m.toScreen(a);
  const [bx, by] = m.toScreen(b);
  return Math.hypot(ax - bx, ay - by);
};

export function snapPoint(view, pt, ev, skip = null) {
  if (ev?.altKey) return pt;
  const m = view.app.map;
  let best = null;
  view.doc.features.forEach((f, i) => {
    if (i === skip) return;
    for (const v of verticesOf(f)) {
      const d = dist(m, v, pt);
      if (d < 8 && (!best || d < best.d)) best = { d, v };
    }
  });
  if (best) return [best.v[0], best.v[1]];
  const step = view.snapStep;
  if (!step) return pt;
  return [Math.round(pt[0] / step) * step, Math.round(pt[1] / step) * step];
}

export function editTool(view) {
  const m = view.app.map;
  const doc = () => view.doc;
  let grab = null; // what a press took hold of
  let lastNudge = null;

  const hitHandles = (pt) => {
    const d = doc();
    if (d.selected === null) return null;
    const pts = verticesOf(d.features[d.selected]);
    const k = pts.findIndex((v) => dist(m, v, pt) < HANDLE_PX);
    if (k >= 0) return { kind: "vertex", k };
    for (let j = 0; j < pts.length; j++) {
      const a = pts[j];
      const b = pts[(j + 1) % pts.length];
      if (dist(m, [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2], pt) < HANDLE_PX - 2) return { kind: "edge", k: j };
    }
    if (pointInRing(pt, ringOf(d.features[d.selected]))) return { kind: "body" };
    return null;
  };
  const hitPoi = (pt) => doc().pois.find((p) => dist(m, [p.x, p.y], pt) < HANDLE_PX)?.name ?? null;
  const rulesAt = (pt) => {
    const out = [];
    for (let i = doc().features.length - 1; i >= 0; i--) if (pointInRing(pt, ringOf(doc().features[i]))) out.push(i);
    return out;
  };

  // Click at a point: select what is there (cycling through overlapping rules).
  const pick = (pt) => {
    const d = doc();
    const h = hitHandles(pt);
    if (h?.kind === "vertex") return d.select(d.selected, h.k), view.say(`corner ${h.k + 1} selected`);
    if (h?.kind === "edge" && view.canEdit) {
      d.insertVertex(d.selected, h.k);
      return view.changed("corner added");
    }
    const p = hitPoi(pt);
    if (p) {
      d.poi = p;
      d.select(null);
      return view.say(`point ${p} selected`);
    }
    d.poi = null;
    const under = rulesAt(pt);
    if (!under.length) return d.select(null);
    const at = under.indexOf(d.selected);
    const next = under[(at + 1) % under.length];
    d.select(next);
    view.say(`rule ${d.features[next].properties.name || d.features[next].id} selected`);
  };

  return {
    press(pt, ev) {
      if (view.mode !== "select" || !view.canEdit) return false;
      const d = doc();
      if (d.poi && hitPoi(pt) === d.poi) {
        grab = { kind: "poi", name: d.poi, started: false };
        return true;
      }
      const h = hitHandles(pt);
      if (!h) return false;
      grab = { ...h, from: verticesOf(d.features[d.selected]), at: pt, started: false };
      return true;
    },
    drag(pt, ev) {
      if (!grab) return;
      const d = doc();
      if (!grab.started) {
        grab.started = true;
        if (grab.kind === "poi") d.begin("move point", { pois: true });
        else if (grab.kind === "edge") {
          d.insertVertex(d.selected, grab.k, pt);
          grab = { kind: "vertex", k: grab.k + 1, started: true };
        } else d.begin(grab.kind === "vertex" ? "move corner" : "move rule");
      }
      if (grab.kind === "poi") d.movePoi(grab.name, snapPoint(view, pt, ev));
      else if (grab.kind === "vertex") d.moveVertex(d.selected, grab.k, snapPoint(view, pt, ev, d.selected));
      else {
        // the grabbed point snaps; the rule keeps its shape
        const to = snapPoint(view, pt, ev, d.selected);
        const dx = to[0] - grab.at[0];
        const dy = to[1] - grab.at[1];
        const corner = grab.from[0];
        const snapped = snapPoint(view, [corner[0] + dx, corner[1] + dy], ev, d.selected);
        d.moveRule(d.selected, snapped[0] - corner[0], snapped[1] - corner[1], grab.from);
      }
      m.redraw();
    },
    release(pt, ev, dragged) {
      const g = grab;
      grab = null;
      if (dragged && g?.started) view.changed(g.kind === "body" ? "rule moved" : g.kind === "poi" ? "point moved" : "corner moved");
    },
    click(pt) {
      if (view.mode === "draw") return view.addCorner(snapPoint(view, pt));
      if (view.mode === "poi") return view.placePoi(snapPoint(view, pt));
      pick(pt);
      view.changed();
    },
    dblclick(pt) {
      if (view.mode === "draw") return view.finishDraft();
      const h = hitHandles(pt);
      if (h?.kind === "vertex" && view.canEdit) view.removeCorner(h.k);
    },
    hover(pt) {
      if (view.mode === "draw" && view.draft) {
        view.draft.next = snapPoint(view, pt);
        m.redraw();
      }
      return "";
    },
    cursorAt(pt) {
      if (view.mode !== "select") return "crosshair";
      const h = hitHandles(pt);
      if (h?.kind === "vertex") return "move";
      if (h?.kind === "edge") return "copy";
      if (h?.kind === "body" && view.canEdit) return "grab";
      return rulesAt(pt).length ? "pointer" : "crosshair";
    },
    // Shift+arrow: move the selected corner, rule or point by one step (one undo per burst).
    nudge(dx, dy) {
      const d = doc();
      if (!view.canEdit || view.mode !== "select") return false;
      const what = d.poi ? "move point" : d.selected === null ? null : d.vertex !== null ? "move corner" : "move rule";
      if (!what) return false;
      const key = `${what}:${d.selected}:${d.vertex}:${d.poi}`;
      if (!lastNudge || lastNudge.key !== key || Date.now() - lastNudge.t > 1500) d.begin(what, { pois: Boolean(d.poi) });
      lastNudge = { key, t: Date.now() };
      if (d.poi) {
        const p = d.pois.find((q) => q.name === d.poi);
        d.movePoi(d.poi, [p.x + dx, p.y + dy]);
      } else if (d.vertex !== null) {
        const v = verticesOf(d.features[d.selected])[d.vertex];
        d.moveVertex(d.selected, d.vertex, [v[0] + dx, v[1] + dy]);
      } else d.moveRule(d.selected, dx, dy);
      view.changed(`${what.replace("move ", "")} moved`);
      return true;
    },
    key(e) {
      const d = doc();
      const k = e.key;
      if (k === "Escape") {
        if (view.mode !== "select") view.cancelMode();
        else if (d.vertex !== null) d.select(d.selected, null);
        else d.select(null), (d.poi = null);
        view.changed();
        return true;
      }
      if (view.mode === "draw" && (k === "f" || k === "F")) return view.finishDraft(), true;
      if (d.selected === null && !d.poi) return false;
      const n = d.selected === null ? 0 : verticesOf(d.features[d.selected]).length;
      if ((k === "]" || k === "[") && d.selected !== null) {
        const v = d.vertex === null ? (k === "]" ? 0 : n - 1) : (d.vertex + (k === "]" ? 1 : n - 1)) % n;
        d.select(d.selected, v);
        m.cursor = [...verticesOf(d.features[d.selected])[v]];
        m.show(m.cursor);
        view.changed(`corner ${v + 1} of ${n}`);
        return true;
      }
      if (!view.canEdit) return false;
      if ((k === "i" || k === "I") && d.selected !== null) {
        d.insertVertex(d.selected, d.vertex ?? 0);
        view.changed("corner added");
        return true;
      }
      if (k === "Delete" || k === "Backspace") {
        if (d.poi) view.deletePoi(d.poi);
        else if (d.vertex !== null) view.removeCorner(d.vertex);
        else view.deleteRule(d.selected);
        return true;
      }
      return false;
    },
  };
}

// Pick a point on the map (a task's start or goal): click, or press and drag to give the
// heading (snapped to the lattice's 8 headings, 0 = +x, counter-clockwise); Enter at the
// keyboard cursor picks it without a heading. onPick([x, y], heading | null).
export function pointTool(map, onPick, onCancel) {
  let down = null;
  const headingOf = (a, b) => {
    const ang = Math.atan2(b[1] - a[1], b[0] - a[0]);
    return ((Math.round(ang / (Math.PI / 4)) % 8) + 8) % 8;
  };
  return {
    press(pt) {
      down = pt;
      return true;
    },
    drag(pt) {
      map.say(down, `heading ${headingOf(down, pt) * 45}°`);
    },
    release(pt, ev, dragged) {
      if (dragged && down) onPick(down, headingOf(down, pt));
      if (dragged) down = null;
    },
    click(pt) {
      down = null;
      onPick(pt, null);
    },
    key(e) {
      if (e.key === "Escape") {
        onCancel?.();
        return true;
      }
      return false;
    },
    cursorAt: () => "crosshair",
  };
}
