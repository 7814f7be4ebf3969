// The map: occupancy grid, rules, points of interest, tasks and paths on one canvas; zoom, pan,
// a keyboard cursor, a coordinate read-out and a scale bar. Drawing is in draw.js; what a click,
// drag or key does is up to the current tool (see tools.js).

import { drawScene } from "./draw.js";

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

const DRAG_PX = 4; // a press that moves less than this is a click

export class MapView {
  constructor(canvas, readout) {
    this.canvas = canvas;
    this.readout = readout;
    this.ctx = canvas.getContext("2d");
    this.grid = null;
    this.image = null;
    this.s = 10;
    this.tx = 0;
    this.ty = 0;
    this.cursor = null; // the keyboard cursor in metres
    this.keyStep = 0.5;
    this.clear();
    this.tool = null; // {press, drag, release, click, dblclick, hover, key, nudge} — all optional
    this._press = null;
    this._pending = false;
    canvas.addEventListener("wheel", (e) => this._wheel(e), { passive: false });
    canvas.addEventListener("pointerdown", (e) => this._down(e));
    canvas.addEventListener("pointermove", (e) => this._move(e));
    canvas.addEventListener("pointerup", (e) => this._up(e));
    canvas.addEventListener("pointercancel", () => (this._press = null));
    canvas.addEventListener("dblclick", (e) => this.tool?.dblclick?.(this.toWorld(e), e));
    canvas.addEventListener("keydown", (e) => this._key(e));
    canvas.addEventListener("focus", () => {
      this.cursor ??= this.centre();
      this.show(this.cursor);
      this.redraw();
    });
    canvas.addEventListener("blur", () => this.redraw());
    new ResizeObserver(() => this.resize()).observe(canvas);
  }

  clear() {
    this.layers = { rules: [], pois: [], tasks: [], paths: [], draft: null, ghosts: [], vias: [] };
    this.highlight = { rules: new Set(), colour: "#7a1fa2", selected: null, vertex: null, errors: new Set(), marks: new Map(), poi: null };
  }

  setGrid(map) {
    const same = this.grid && this.grid.map_hash === map.map_hash;
    if (!same || !this.image) {
      const text = atob(map.cells);
      const bytes = new Uint8Array(text.length);
      for (let k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
      const cells = new Int8Array(bytes.buffer);
      const { rows, cols } = map;
      const off = document.createElement("canvas");
      off.width = cols;
      off.height = rows;
      const ctx = off.getContext("2d");
      const img = ctx.createImageData(cols, rows);
      const shade = new Uint8Array(256);
      for (let v = -128; v < 128; v++) shade[v & 255] = v < 0 ? 190 : 255 - Math.round((Math.min(v, 100) / 100) * 215);
      const px = new Uint32Array(img.data.buffer);
      for (let r = 0; r < rows; r++) {
        const src = r * cols; // bottom row first
        const dst = (rows - 1 - r) * cols;
        for (let c = 0; c < cols; c++) {
          const g = shade[cells[src + c] & 255];
          px[dst + c] = 0xff000000 | (g << 16) | (g << 8) | g;
        }
      }
      ctx.putImageData(img, 0, 0);
      this.image = off;
    }
    this.grid = map;
    if (!same) {
      this.moved = false;
      this.cursor = null;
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

  centre() {
    const [ox, oy] = this.grid?.origin || [0, 0];
    return [ox + this.width / 2, oy + this.height / 2];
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
    this.s = Math.min(400, Math.max(0.05, this.s * factor));
    this.tx = sx - x * this.s;
    this.ty = sy + y * this.s;
    this.redraw();
  }

  toScreen([x, y]) {
    return [this.tx + x * this.s, this.ty - y * this.s];
  }

  toWorld(e) {
    const r = this.canvas.getBoundingClientRect();
    return [(e.clientX - r.left - this.tx) / this.s, (this.ty - (e.clientY - r.top)) / this.s];
  }

  // Pan so that a point is on screen (the keyboard cursor never leaves the view).
  show(pt) {
    const [sx, sy] = this.toScreen(pt);
    const W = this.canvas.clientWidth;
    const H = this.canvas.clientHeight;
    const m = 30;
    if (sx < m || sy < m || sx > W - m || sy > H - m) {
      this.moved = true;
      this.tx += W / 2 - sx;
      this.ty += H / 2 - sy;
    }
    this.say(pt);
  }

  // The coordinate read-out under the map.
  say(pt, extra = "") {
    if (!this.readout) return;
    this.readout.textContent = pt ? `x ${pt[0].toFixed(2)} m · y ${pt[1].toFixed(2)} m${extra ? ` · ${extra}` : ""}` : "";
  }

  _wheel(e) {
    e.preventDefault();
    const r = this.canvas.getBoundingClientRect();
    this.zoom(e.deltaY < 0 ? 1.15 : 1 / 1.15, e.clientX - r.left, e.clientY - r.top);
  }

  _down(e) {
    if (e.button !== 0) return;
    this.canvas.setPointerCapture?.(e.pointerId);
    const pt = this.toWorld(e);
    const captured = Boolean(this.tool?.press?.(pt, e));
    this._press = { x: e.clientX, y: e.clientY, tx: this.tx, ty: this.ty, captured, dragging: false };
  }

  _move(e) {
    const pt = this.toWorld(e);
    const p = this._press;
    if (!p) {
      this.say(pt, this.tool?.hover?.(pt) || "");
      this.canvas.style.cursor = this.tool?.cursorAt?.(pt) || "crosshair";
      return;
    }
    if (!p.dragging && Math.hypot(e.clientX - p.x, e.clientY - p.y) < DRAG_PX) return;
    p.dragging = true;
    if (p.captured) {
      this.tool?.drag?.(pt, e);
      this.say(pt);
      return;
    }
    this.moved = true;
    this.tx = p.tx + (e.clientX - p.x);
    this.ty = p.ty + (e.clientY - p.y);
    this.canvas.style.cursor = "grabbing";
    this.redraw();
  }

  _up(e) {
    const p = this._press;
    this._press = null;
    if (!p) return;
    const pt = this.toWorld(e);
    if (p.captured) this.tool?.release?.(pt, e, p.dragging);
    if (!p.dragging) this.tool?.click?.(pt, e);
    this.canvas.style.cursor = "crosshair";
  }

  // Keys on the focused map: arrows move the cursor (Shift: move the selection instead),
  // Enter or Space click at the cursor (Enter goes to the tool first if it takes it), + / − zoom, 0 fits; the tool gets every other key.
  _key(e) {
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    const arrows = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    this.cursor ??= this.centre();
    if (arrows[e.key]) {
      e.preventDefault();
      const [dx, dy] = arrows[e.key].map((d) => d * this.keyStep);
      if (e.shiftKey && this.tool?.nudge?.(dx, dy)) {
        this.redraw();
        return;
      }
      this.cursor = [this.cursor[0] + dx, this.cursor[1] + dy];
      this.tool?.hover?.(this.cursor);
      this.show(this.cursor);
      this.redraw();
    } else if (e.key === "Enter" && this.tool?.enter?.(e)) {
      e.preventDefault(); // the tool has its own use for Enter (sending a correction)
    } else if (e.key === "Enter" || e.key === " ") {
      e.preventDefault();
      this.tool?.click?.(this.cursor, e);
      this.redraw();
    } else if (e.key === "+" || e.key === "=") {
      e.preventDefault();
      const [sx, sy] = this.toScreen(this.cursor);
      this.zoom(1.25, sx, sy);
    } else if (e.key === "-") {
      e.preventDefault();
      const [sx, sy] = this.toScreen(this.cursor);
      this.zoom(0.8, sx, sy);
    } else if (e.key === "0") {
      e.preventDefault();
      this.fit();
    } else if (this.tool?.key?.(e)) {
      e.preventDefault();
      this.redraw();
    }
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
    drawScene(this);
  }
}
