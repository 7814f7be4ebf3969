// The map: occupancy grid, rules, points of interest, tasks and paths on one canvas, with zoom and pan.

export const RULE_COLOURS = {
  one_way_road: [40, 150, 60],
  two_way_road: [40, 150, 60],
  speed_limit_zone: [225, 180, 0],
  avoid_zone: [205, 40, 40],
};

export function ringOf(feature) {
  return feature.geometry.coordinates[0];
}

export function pointInRing(p, ring) {
  let inside = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
    const [xi, yi] = ring[i];
    const [xj, yj] = ring[j];
    if (yi > p[1] !== yj > p[1] && p[0] < ((xj - xi) * (p[1] - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

function rgba([r, g, b], a) {
  return `rgba(${r},${g},${b},${a})`;
}

export class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.grid = null;
    this.image = null;
    this.s = 10;
    this.tx = 0;
    this.ty = 0;
    this.layers = { rules: [], pois: [], tasks: [], paths: [], draft: null };
    this.highlight = { rules: new Set(), colour: "#7a1fa2", selected: null, errors: new Set() };
    this.tool = null; // {down(pt, ev) -> bool, move(pt, ev), up(pt, ev), dblclick(pt, ev)}
    this._drag = null;
    this._pending = false;
    canvas.addEventListener("wheel", (e) => this._wheel(e), { passive: false });
    canvas.addEventListener("mousedown", (e) => this._down(e));
    window.addEventListener("mousemove", (e) => this._move(e));
    window.addEventListener("mouseup", (e) => this._up(e));
    canvas.addEventListener("dblclick", (e) => this.tool?.dblclick?.(this.toWorld(e), e));
    new ResizeObserver(() => this.resize()).observe(canvas);
  }

  setGrid(map) {
    const bytes = Uint8Array.from(atob(map.cells), (c) => c.charCodeAt(0));
    const cells = new Int8Array(bytes.buffer);
    const { rows, cols } = map;
    const off = document.createElement("canvas");
    off.width = cols;
    off.height = rows;
    const ctx = off.getContext("2d");
    const img = ctx.createImageData(cols, rows);
    for (let r = 0; r < rows; r++) {
      for (let c = 0; c < cols; c++) {
        const v = cells[r * cols + c]; // bottom row first
        const shade = v < 0 ? 190 : 255 - Math.round((Math.min(v, 100) / 100) * 215);
        const k = ((rows - 1 - r) * cols + c) * 4;
        img.data[k] = img.data[k + 1] = img.data[k + 2] = shade;
        img.data[k + 3] = 255;
      }
    }
    ctx.putImageData(img, 0, 0);
    const same = this.grid && this.grid.map_hash === map.map_hash;
    this.grid = map;
    this.image = off;
    if (!same) {
      this.moved = false;
      this.fit();
    }
    this.redraw();
  }

  get width() {
    return this.grid ? this.grid.cols * this.grid.resolution : 1;
  }

  get height() {
    return this.grid ? this.grid.rows * this.grid.resolution : 1;
  }

  resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, this.canvas.clientWidth);
    const h = Math.max(1, this.canvas.clientHeight);
    this.canvas.width = w * dpr;
    this.canvas.height = h * dpr;
    this.dpr = dpr;
    if (!this.moved) this.fit();
    this.redraw();
  }

  fit() {
    if (!this.grid) return;
    this.moved = false;
    const W = this.canvas.clientWidth || 800;
    const H = this.canvas.clientHeight || 600;
    const [ox, oy] = this.grid.origin;
    this.s = 0.96 * Math.min(W / this.width, H / this.height);
    this.tx = (W - this.width * this.s) / 2 - ox * this.s;
    this.ty = (H + this.height * this.s) / 2 + oy * this.s;
    this.redraw();
  }

  zoom(factor, sx, sy) {
    this.moved = true;
    const W = this.canvas.clientWidth;
    const H = this.canvas.clientHeight;
    sx = sx ?? W / 2;
    sy = sy ?? H / 2;
    const [x, y] = [(sx - this.tx) / this.s, (this.ty - sy) / this.s];
    this.s = Math.min(400, Math.max(0.5, this.s * factor));
    this.tx = sx - x * this.s;
    this.ty = sy + y * this.s;
    this.redraw();
  }

  toScreen([x, y]) {
    return [this.tx + x * this.s, this.ty - y * this.s];
  }

  toWorld(e) {
    const r = this.canvas.getBoundingClientRect();
    const sx = e.clientX - r.left;
    const sy = e.clientY - r.top;
    return [(sx - this.tx) / this.s, (this.ty - sy) / this.s];
  }

  _wheel(e) {
    e.preventDefault();
    const r = this.canvas.getBoundingClientRect();
    this.zoom(e.deltaY < 0 ? 1.15 : 1 / 1.15, e.clientX - r.left, e.clientY - r.top);
  }

  _down(e) {
    if (e.button !== 0) return;
    const pt = this.toWorld(e);
    if (this.tool?.down?.(pt, e)) {
      this._drag = { tool: true };
      return;
    }
    this._drag = { x: e.clientX, y: e.clientY, tx: this.tx, ty: this.ty };
  }

  _move(e) {
    if (!this._drag) return;
    if (this._drag.tool) {
      this.tool?.move?.(this.toWorld(e), e);
      return;
    }
    this.moved = true;
    this.tx = this._drag.tx + (e.clientX - this._drag.x);
    this.ty = this._drag.ty + (e.clientY - this._drag.y);
    this.redraw();
  }

  _up(e) {
    if (this._drag?.tool) this.tool?.up?.(this.toWorld(e), e);
    this._drag = null;
  }

  redraw() {
    if (this._pending) return;
    this._pending = true;
    requestAnimationFrame(() => {
      this._pending = false;
      this.draw();
    });
  }

  draw() {
    const ctx = this.ctx;
    const dpr = this.dpr || 1;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = "#dfe3e8";
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    if (!this.grid) return;
    const [ox, oy] = this.grid.origin;
    const [x0, y0] = this.toScreen([ox, oy + this.height]);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(this.image, x0, y0, this.width * this.s, this.height * this.s);
    this.layers.rules.forEach((f, i) => this._rule(f, i));
    for (const p of this.layers.paths) this._path(p);
    for (const p of this.layers.pois) this._poi(p);
    for (const t of this.layers.tasks) this._task(t);
    if (this.layers.draft) this._draft(this.layers.draft);
  }

  _polygon(ring) {
    const ctx = this.ctx;
    ctx.beginPath();
    ring.forEach((p, i) => {
      const [sx, sy] = this.toScreen(p);
      if (i === 0) ctx.moveTo(sx, sy);
      else ctx.lineTo(sx, sy);
    });
    ctx.closePath();
  }

  _rule(f, i) {
    const ctx = this.ctx;
    const kind = f.properties.kind;
    const colour = RULE_COLOURS[kind] || [90, 90, 90];
    const id = String(f.id);
    const lit = this.highlight.rules.has(id);
    const selected = this.highlight.selected === i;
    const bad = this.highlight.errors.has(i);
    this._polygon(ringOf(f));
    ctx.fillStyle = rgba(colour, lit ? 0.55 : 0.28);
    ctx.fill();
    ctx.lineWidth = lit || selected || bad ? 3.5 : 1.5;
    ctx.strokeStyle = bad ? "#000" : lit ? this.highlight.colour : selected ? "#1565c0" : rgba(colour, 0.9);
    ctx.setLineDash(bad ? [6, 4] : []);
    ctx.stroke();
    ctx.setLineDash([]);
    if (kind === "one_way_road" || kind === "two_way_road") this._arrows(f, colour, kind === "two_way_road");
    if (kind === "speed_limit_zone") this._label(ringOf(f), `${f.properties.max_speed} m/s`, "#6b5200");
    if (lit) this._label(ringOf(f), f.properties.name || id, this.highlight.colour, 14);
  }

  _label(ring, text, colour, dy = 0) {
    const c = ring.slice(0, -1).reduce((a, p) => [a[0] + p[0], a[1] + p[1]], [0, 0]);
    const n = Math.max(1, ring.length - 1);
    const [sx, sy] = this.toScreen([c[0] / n, c[1] / n]);
    this.ctx.font = "11px system-ui, sans-serif";
    this.ctx.fillStyle = colour;
    this.ctx.textAlign = "center";
    this.ctx.fillText(text, sx, sy + dy);
  }

  _arrows(f, colour, twoWay) {
    const ring = ringOf(f);
    const [dx, dy] = f.properties.direction || [1, 0];
    const norm = Math.hypot(dx, dy) || 1;
    const [ux, uy] = [dx / norm, dy / norm];
    const xs = ring.map((p) => p[0]);
    const ys = ring.map((p) => p[1]);
    const step = Math.max(2.5, 40 / this.s);
    const len = Math.min(step * 0.6, 1.6);
    const ctx = this.ctx;
    ctx.strokeStyle = rgba(colour, 1);
    ctx.fillStyle = rgba(colour, 1);
    ctx.lineWidth = 1.6;
    for (let x = Math.min(...xs) + step / 2; x < Math.max(...xs); x += step) {
      for (let y = Math.min(...ys) + step / 2; y < Math.max(...ys); y += step) {
        if (!pointInRing([x, y], ring)) continue;
        const a = this.toScreen([x - (ux * len) / 2, y - (uy * len) / 2]);
        const b = this.toScreen([x + (ux * len) / 2, y + (uy * len) / 2]);
        ctx.beginPath();
        ctx.moveTo(a[0], a[1]);
        ctx.lineTo(b[0], b[1]);
        ctx.stroke();
        this._head(b, a);
        if (twoWay) this._head(a, b);
      }
    }
  }

  _head(tip, tail) {
    const ctx = this.ctx;
    const ang = Math.atan2(tip[1] - tail[1], tip[0] - tail[0]);
    const h = 6;
    ctx.beginPath();
    ctx.moveTo(tip[0], tip[1]);
    ctx.lineTo(tip[0] - h * Math.cos(ang - 0.45), tip[1] - h * Math.sin(ang - 0.45));
    ctx.lineTo(tip[0] - h * Math.cos(ang + 0.45), tip[1] - h * Math.sin(ang + 0.45));
    ctx.closePath();
    ctx.fill();
  }

  _path(p) {
    if (!p.points || p.points.length < 2) return;
    const ctx = this.ctx;
    ctx.beginPath();
    p.points.forEach((pt, i) => {
      const [sx, sy] = this.toScreen(pt);
      if (i === 0) ctx.moveTo(sx, sy);
      else ctx.lineTo(sx, sy);
    });
    ctx.strokeStyle = p.colour;
    ctx.lineWidth = p.width || 3;
    ctx.globalAlpha = p.alpha ?? 1;
    ctx.setLineDash(p.dash || []);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.globalAlpha = 1;
    if (p.label) {
      const [sx, sy] = this.toScreen(p.points[p.points.length - 1]);
      ctx.font = "bold 11px system-ui, sans-serif";
      ctx.fillStyle = p.colour;
      ctx.textAlign = "left";
      ctx.fillText(p.label, sx + 6, sy - 6);
    }
  }

  _poi(p) {
    const [sx, sy] = this.toScreen([p.x, p.y]);
    const ctx = this.ctx;
    ctx.fillStyle = "#263238";
    ctx.beginPath();
    ctx.arc(sx, sy, 3, 0, 2 * Math.PI);
    ctx.fill();
    ctx.font = "10px system-ui, sans-serif";
    ctx.textAlign = "left";
    ctx.fillText(p.name, sx + 4, sy - 3);
  }

  _task(t) {
    const ctx = this.ctx;
    for (const [pt, mark, colour] of [
      [t.start, "S", "#2e7d32"],
      [t.goal, "G", "#c62828"],
    ]) {
      const [sx, sy] = this.toScreen(pt);
      ctx.fillStyle = colour;
      ctx.beginPath();
      ctx.arc(sx, sy, 8, 0, 2 * Math.PI);
      ctx.fill();
      ctx.fillStyle = "#fff";
      ctx.font = "bold 10px system-ui, sans-serif";
      ctx.textAlign = "center";
      ctx.fillText(mark, sx, sy + 3.5);
      ctx.fillStyle = colour;
      ctx.textAlign = "left";
      ctx.fillText(t.label, sx + 10, sy + 12);
    }
  }

  _draft(points) {
    const ctx = this.ctx;
    ctx.strokeStyle = "#1565c0";
    ctx.fillStyle = "#1565c0";
    ctx.lineWidth = 2;
    ctx.beginPath();
    points.forEach((p, i) => {
      const [sx, sy] = this.toScreen(p);
      if (i === 0) ctx.moveTo(sx, sy);
      else ctx.lineTo(sx, sy);
    });
    ctx.stroke();
    for (const p of points) {
      const [sx, sy] = this.toScreen(p);
      ctx.fillRect(sx - 3, sy - 3, 6, 6);
    }
  }
}
