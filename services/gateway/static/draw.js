// Drawing the map scene: grid image, rules (arrows even on narrow roads), the selected rule's
// handles, paths (a second path offset and dashed so that both show where they overlap), tasks,
// points of interest, labels placed so that they do not overlap, the keyboard cursor, a scale bar.

import { pointInRing, RULE_COLOURS, ringOf } from "./mapview.js";

const rgba = ([r, g, b], a) => `rgba(${r},${g},${b},${a})`;
const FONT = "system-ui, sans-serif";

export function drawScene(m) {
  const ctx = m.ctx;
  const dpr = m.dpr || 1;
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#dfe3e8";
  ctx.fillRect(0, 0, m.canvas.width, m.canvas.height);
  if (!m.grid) return;
  const [ox, oy] = m.grid.origin;
  const [x0, y0] = m.toScreen([ox, oy + m.height]);
  ctx.imageSmoothingEnabled = m.s < 1 / m.grid.resolution;
  ctx.drawImage(m.image, x0, y0, m.width * m.s, m.height * m.s);
  const labels = [];
  for (const g of m.layers.ghosts || []) ghost(m, g, labels);
  m.layers.rules.forEach((f, i) => rule(m, f, i, labels));
  for (const p of m.layers.paths) path(m, p, labels);
  for (const p of m.layers.pois) poi(m, p, labels);
  for (const t of m.layers.tasks) task(m, t, labels);
  if (m.layers.draft) draft(m, m.layers.draft);
  (m.layers.vias || []).forEach((v, k) => via(m, v, k, labels));
  if (m.highlight.selected !== null && m.highlight.selected !== undefined) handles(m, m.layers.rules[m.highlight.selected]);
  placeLabels(ctx, labels, m.canvas.clientWidth, m.canvas.clientHeight);
  if (m.cursor && m.canvas.matches(":focus-visible")) cursor(m);
  scaleBar(m);
}

function polygon(m, ring) {
  const ctx = m.ctx;
  ctx.beginPath();
  ring.forEach((p, i) => {
    const [sx, sy] = m.toScreen(p);
    if (i === 0) ctx.moveTo(sx, sy);
    else ctx.lineTo(sx, sy);
  });
  ctx.closePath();
}

const centroid = (ring) => {
  const pts = ring.length > 1 ? ring.slice(0, -1) : ring;
  const c = pts.reduce((a, p) => [a[0] + p[0], a[1] + p[1]], [0, 0]);
  return [c[0] / pts.length, c[1] / pts.length];
};

function rule(m, f, i, labels) {
  const ctx = m.ctx;
  const kind = f.properties.kind;
  const colour = RULE_COLOURS[kind] || [90, 90, 90];
  const id = String(f.id);
  const mark = m.highlight.marks.get(id);
  const lit = m.highlight.rules.has(id);
  const selected = m.highlight.selected === i;
  const bad = m.highlight.errors.has(i);
  polygon(m, ringOf(f));
  ctx.fillStyle = rgba(colour, lit || mark ? 0.5 : 0.25);
  ctx.fill();
  ctx.lineWidth = lit || selected || bad || mark ? 3.5 : 1.5;
  ctx.strokeStyle = bad ? "#000" : mark ? mark.colour : lit ? m.highlight.colour : selected ? "#0d47a1" : rgba(colour, 0.9);
  ctx.setLineDash(bad || mark?.dash ? [6, 4] : []);
  ctx.stroke();
  ctx.setLineDash([]);
  if (kind === "one_way_road" || kind === "two_way_road") arrows(m, f, colour, kind === "two_way_road");
  const c = m.toScreen(centroid(ringOf(f)));
  if (kind === "speed_limit_zone") labels.push({ at: c, text: `${f.properties.max_speed} m/s`, colour: "#5c4600", prio: 1 });
  if (lit || mark || selected) {
    const text = mark?.label || f.properties.name || id;
    labels.push({ at: c, text, colour: mark?.colour || (lit ? m.highlight.colour : "#0d47a1"), prio: 3, bold: true });
  }
}

// Arrows along the road's direction on a grid of its own frame: rows across the road at least
// one per road (so a road narrower than the spacing still gets a row on its axis).
function arrows(m, f, colour, twoWay) {
  const ring = ringOf(f);
  const [dx, dy] = f.properties.direction || [1, 0];
  const norm = Math.hypot(dx, dy) || 1;
  const [ux, uy] = [dx / norm, dy / norm];
  const [vx, vy] = [-uy, ux];
  const along = ring.map(([x, y]) => x * ux + y * uy);
  const across = ring.map(([x, y]) => x * vx + y * vy);
  const [a0, a1] = [Math.min(...along), Math.max(...along)];
  const [b0, b1] = [Math.min(...across), Math.max(...across)];
  const step = Math.max(2.5, 40 / m.s);
  const len = Math.min(step * 0.6, 1.6, (a1 - a0) * 0.8);
  const rows = [];
  if (b1 - b0 < step) rows.push((b0 + b1) / 2);
  else for (let b = b0 + step / 2; b < b1; b += step) rows.push(b);
  const ctx = m.ctx;
  ctx.strokeStyle = rgba(colour, 1);
  ctx.fillStyle = rgba(colour, 1);
  ctx.lineWidth = 1.6;
  const from = a1 - a0 < step ? (a0 + a1) / 2 : a0 + step / 2;
  for (const b of rows) {
    for (let a = from; a <= a1; a += step) {
      const x = a * ux + b * vx;
      const y = a * uy + b * vy;
      if (!pointInRing([x, y], ring)) continue;
      const p = m.toScreen([x - (ux * len) / 2, y - (uy * len) / 2]);
      const q = m.toScreen([x + (ux * len) / 2, y + (uy * len) / 2]);
      ctx.beginPath();
      ctx.moveTo(p[0], p[1]);
      ctx.lineTo(q[0], q[1]);
      ctx.stroke();
      head(ctx, q, p);
      if (twoWay) head(ctx, p, q);
    }
  }
}

function head(ctx, tip, tail) {
  const ang = Math.atan2(tip[1] - tail[1], tip[0] - tail[0]);
  const h = 6;
  ctx.beginPath();
  ctx.moveTo(tip[0], tip[1]);
  ctx.lineTo(tip[0] - h * Math.cos(ang - 0.45), tip[1] - h * Math.sin(ang - 0.45));
  ctx.lineTo(tip[0] - h * Math.cos(ang + 0.45), tip[1] - h * Math.sin(ang + 0.45));
  ctx.closePath();
  ctx.fill();
}

// The selected rule's corners (squares) and edge midpoints (small circles: drag to add a corner).
function handles(m, f) {
  if (!f) return;
  const ctx = m.ctx;
  const ring = ringOf(f).slice(0, -1);
  ring.forEach((p, k) => {
    const q = ring[(k + 1) % ring.length];
    const [sx, sy] = m.toScreen([(p[0] + q[0]) / 2, (p[1] + q[1]) / 2]);
    ctx.beginPath();
    ctx.arc(sx, sy, 4, 0, 2 * Math.PI);
    ctx.fillStyle = "#fff";
    ctx.fill();
    ctx.strokeStyle = "#0d47a1";
    ctx.lineWidth = 1.5;
    ctx.stroke();
  });
  ring.forEach((p, k) => {
    const [sx, sy] = m.toScreen(p);
    const on = m.highlight.vertex === k;
    ctx.fillStyle = on ? "#ff6f00" : "#0d47a1";
    ctx.fillRect(sx - (on ? 6 : 5), sy - (on ? 6 : 5), on ? 12 : 10, on ? 12 : 10);
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 1.5;
    ctx.strokeRect(sx - (on ? 6 : 5), sy - (on ? 6 : 5), on ? 12 : 10, on ? 12 : 10);
  });
}

function ghost(m, g, labels) {
  const ctx = m.ctx;
  polygon(m, g.ring);
  ctx.setLineDash([5, 4]);
  ctx.lineWidth = 2.5;
  ctx.strokeStyle = g.colour;
  ctx.stroke();
  ctx.setLineDash([]);
  if (g.label) labels.push({ at: m.toScreen(centroid(g.ring)), text: g.label, colour: g.colour, prio: 3, bold: true });
}

// A polyline in screen space, shifted sideways by `offset` pixels (vertex normals averaged).
function offsetLine(pts, offset) {
  if (!offset) return pts;
  return pts.map((p, i) => {
    const a = pts[Math.max(0, i - 1)];
    const b = pts[Math.min(pts.length - 1, i + 1)];
    const dx = b[0] - a[0];
    const dy = b[1] - a[1];
    const n = Math.hypot(dx, dy) || 1;
    return [p[0] - (dy / n) * offset, p[1] + (dx / n) * offset];
  });
}

function path(m, p, labels) {
  if (!p.points || p.points.length < 2) return;
  const ctx = m.ctx;
  const pts = offsetLine(
    p.points.map((q) => m.toScreen(q)),
    p.offset || 0,
  );
  ctx.beginPath();
  pts.forEach(([sx, sy], i) => (i === 0 ? ctx.moveTo(sx, sy) : ctx.lineTo(sx, sy)));
  if (p.halo) {
    ctx.strokeStyle = "rgba(255,255,255,0.85)";
    ctx.lineWidth = (p.width || 3) + 3;
    ctx.setLineDash(p.dash || []);
    ctx.stroke();
  }
  ctx.strokeStyle = p.colour;
  ctx.lineWidth = p.width || 3;
  ctx.globalAlpha = p.alpha ?? 1;
  ctx.setLineDash(p.dash || []);
  ctx.stroke();
  ctx.setLineDash([]);
  ctx.globalAlpha = 1;
  if (p.label) labels.push({ at: pts[Math.floor(pts.length * (p.labelAt ?? 0.5))], text: p.label, colour: p.colour, prio: 4, bold: true });
}

function poi(m, p, labels) {
  const [sx, sy] = m.toScreen([p.x, p.y]);
  const ctx = m.ctx;
  const on = m.highlight.poi === p.name;
  ctx.fillStyle = on ? "#ff6f00" : "#263238";
  ctx.beginPath();
  ctx.moveTo(sx, sy - (on ? 7 : 5));
  ctx.lineTo(sx + (on ? 7 : 5), sy);
  ctx.lineTo(sx, sy + (on ? 7 : 5));
  ctx.lineTo(sx - (on ? 7 : 5), sy);
  ctx.closePath();
  ctx.fill();
  labels.push({ at: [sx, sy], text: p.name, colour: "#263238", prio: on ? 3 : 0, gap: 7 });
}

function task(m, t, labels) {
  const ctx = m.ctx;
  for (const [pt, mark, colour, heading] of [
    [t.start, "S", "#1b5e20", t.startHeading],
    [t.goal, "G", "#b71c1c", t.goalHeading],
  ]) {
    if (!pt) continue;
    const [sx, sy] = m.toScreen(pt);
    if (heading !== null && heading !== undefined) {
      const a = (heading * Math.PI) / 4;
      const tip = [sx + 18 * Math.cos(a), sy - 18 * Math.sin(a)];
      ctx.strokeStyle = colour;
      ctx.fillStyle = colour;
      ctx.lineWidth = 2.5;
      ctx.beginPath();
      ctx.moveTo(sx, sy);
      ctx.lineTo(tip[0], tip[1]);
      ctx.stroke();
      head(ctx, tip, [sx, sy]);
    }
    ctx.fillStyle = colour;
    ctx.beginPath();
    ctx.arc(sx, sy, 8, 0, 2 * Math.PI);
    ctx.fill();
    ctx.fillStyle = "#fff";
    ctx.font = `bold 10px ${FONT}`;
    ctx.textAlign = "center";
    ctx.fillText(mark, sx, sy + 3.5);
    if (t.label) labels.push({ at: [sx, sy], text: t.label, colour, prio: 2, gap: 10 });
  }
}

// A via-point of a correction: a numbered ring (the one being dragged filled).
function via(m, v, k, labels) {
  const ctx = m.ctx;
  const [sx, sy] = m.toScreen(v.at);
  ctx.beginPath();
  ctx.arc(sx, sy, 7, 0, 2 * Math.PI);
  ctx.fillStyle = v.active ? v.colour : "#fff";
  ctx.fill();
  ctx.lineWidth = 3;
  ctx.strokeStyle = v.colour;
  ctx.stroke();
  labels.push({ at: [sx, sy], text: String(k + 1), colour: v.colour, prio: 5, gap: 9, bold: true });
}

function draft(m, d) {
  const ctx = m.ctx;
  const pts = d.points.map((p) => m.toScreen(p));
  if (d.next) pts.push(m.toScreen(d.next));
  ctx.strokeStyle = "#0d47a1";
  ctx.fillStyle = "#0d47a1";
  ctx.lineWidth = 2;
  ctx.beginPath();
  pts.forEach(([sx, sy], i) => (i === 0 ? ctx.moveTo(sx, sy) : ctx.lineTo(sx, sy)));
  ctx.stroke();
  for (const [sx, sy] of pts.slice(0, d.points.length)) ctx.fillRect(sx - 4, sy - 4, 8, 8);
}

function cursor(m) {
  const ctx = m.ctx;
  const [sx, sy] = m.toScreen(m.cursor);
  ctx.strokeStyle = "#000";
  ctx.lineWidth = 3;
  ctx.beginPath();
  ctx.arc(sx, sy, 9, 0, 2 * Math.PI);
  ctx.moveTo(sx - 15, sy);
  ctx.lineTo(sx + 15, sy);
  ctx.moveTo(sx, sy - 15);
  ctx.lineTo(sx, sy + 15);
  ctx.stroke();
  ctx.strokeStyle = "#ffeb3b";
  ctx.lineWidth = 1.5;
  ctx.stroke();
}

// A bar of 1, 2 or 5 x 10^k metres, about 100 px long, at the bottom right.
function scaleBar(m) {
  const ctx = m.ctx;
  const target = 100 / m.s;
  const p = 10 ** Math.floor(Math.log10(target));
  const len = [1, 2, 5, 10].map((k) => k * p).find((v) => v >= target * 0.7) || p;
  const px = len * m.s;
  const W = m.canvas.clientWidth;
  const H = m.canvas.clientHeight;
  const [x, y] = [W - px - 16, H - 16];
  ctx.fillStyle = "rgba(255,255,255,0.9)";
  ctx.fillRect(x - 6, y - 18, px + 12, 24);
  ctx.fillStyle = "#1f2933";
  ctx.fillRect(x, y - 4, px, 4);
  ctx.fillRect(x, y - 8, 2, 8);
  ctx.fillRect(x + px - 2, y - 8, 2, 8);
  ctx.font = `11px ${FONT}`;
  ctx.textAlign = "center";
  ctx.fillText(`${len >= 1 ? len : len.toFixed(2)} m`, x + px / 2, y - 7);
}

// Greedy placement: most important labels first, each at the first of a few spots around its
// anchor that overlaps no placed label; a low-priority label with no free spot is left out.
function placeLabels(ctx, labels, W, H) {
  const placed = [];
  labels.sort((a, b) => b.prio - a.prio);
  for (const l of labels) {
    ctx.font = `${l.bold ? "bold " : ""}11px ${FONT}`;
    const w = ctx.measureText(l.text).width + 4;
    const hgt = 13;
    const g = l.gap ?? 0;
    const spots = [
      [g, -g - hgt],
      [-w / 2, -hgt / 2],
      [g, g],
      [-w - g, -g - hgt],
      [-w - g, g],
      [-w / 2, -hgt - g - 4],
      [-w / 2, g + 4],
    ];
    const [ax, ay] = l.at;
    let box = null;
    for (const [dx, dy] of spots) {
      const b = [ax + dx, ay + dy, w, hgt];
      if (b[0] < 0 || b[1] < 0 || b[0] + w > W || b[1] + hgt > H) continue;
      if (!placed.some((q) => b[0] < q[0] + q[2] && q[0] < b[0] + w && b[1] < q[1] + q[3] && q[1] < b[1] + hgt)) {
        box = b;
        break;
      }
    }
    if (!box && l.prio < 2) continue;
    box ??= [ax + g, ay - g - hgt, w, hgt];
    placed.push(box);
    ctx.fillStyle = "rgba(255,255,255,0.8)";
    ctx.fillRect(box[0], box[1], box[2], box[3]);
    ctx.fillStyle = l.colour;
    ctx.textAlign = "left";
    ctx.fillText(l.text, box[0] + 2, box[1] + 10);
  }
}
