// The edited document of Map & rules: the rules (GeoJSON features) and the map's points of
// interest, with the selection, an undo/redo history over every edit until it is saved, and
// rule ids that are never reused (not even those of deleted rules or of older versions).

const clone = (x) => structuredClone(x);
const round = (v) => +v.toFixed(3);
export const verticesOf = (f) => f.geometry.coordinates[0].slice(0, -1);

function setVertices(f, pts) {
  f.geometry.coordinates[0] = [...pts.map(([x, y]) => [round(x), round(y)]), [round(pts[0][0]), round(pts[0][1])]];
}

// Your edits (the rules `base` -> `mine`) put on top of a newer version's rules (`base` -> `theirs`),
// rule by rule (by id): a rule only you added, changed or removed is taken as you left it, one only
// they changed stays theirs, and one both changed differently is yours and listed in `replaced`.
export function mergeEdits(base, mine, theirs) {
  const key = (f) => JSON.stringify(f ?? null);
  const byId = (fs) => new Map(fs.map((f) => [String(f.id), f]));
  const [was, now, other] = [byId(base), byId(mine), byId(theirs)];
  const out = new Map(other); // their order, then the rules only you added
  const replaced = [];
  for (const id of new Set([...was.keys(), ...now.keys()])) {
    if (key(was.get(id)) === key(now.get(id))) continue; // not yours to change
    const theyChanged = key(was.get(id)) !== key(other.get(id));
    if (theyChanged && key(other.get(id)) !== key(now.get(id))) replaced.push(id);
    if (now.has(id)) out.set(id, clone(now.get(id)));
    else out.delete(id);
  }
  return { features: [...out.values()], replaced };
}

export class RuleDocument {
  // features: the version's rules; pois: the map's points; knownIds: every rule id of every version.
  constructor(features, pois, knownIds = []) {
    this.features = clone(features);
    this.pois = clone(pois);
    this.selected = null; // rule index
    this.vertex = null; // corner index of the selected rule
    this.poi = null; // name of the selected point of interest
    this.undoStack = [];
    this.redoStack = [];
    this.poisChanged = false;
    this.rulesChanged = false;
    this.ids = new Set([...knownIds, ...features.map((f) => String(f.id))]);
    this.onChange = () => {};
  }

  get dirty() {
    return this.undoStack.length > 0;
  }

  get edits() {
    return this.undoStack.length;
  }

  snapshot(label) {
    return {
      label,
      features: clone(this.features),
      pois: clone(this.pois),
      selected: this.selected,
      vertex: this.vertex,
      poi: this.poi,
      poisChanged: this.poisChanged,
      rulesChanged: this.rulesChanged,
    };
  }

  restore(s) {
    Object.assign(this, {
      features: s.features,
      pois: s.pois,
      selected: s.selected,
      vertex: s.vertex,
      poi: s.poi,
      poisChanged: s.poisChanged,
      rulesChanged: s.rulesChanged,
    });
  }

  // Record the state before an edit; `what` names it for the undo button ("Undo move corner").
  // A drag calls this once at its first movement and then changes the document in place.
  begin(what, { pois = false } = {}) {
    this.undoStack.push(this.snapshot(what));
    this.redoStack = [];
    if (pois) this.poisChanged = true;
    else this.rulesChanged = true;
  }

  undo() {
    const s = this.undoStack.pop();
    if (!s) return false;
    this.redoStack.push({ ...this.snapshot(s.label) });
    this.restore(s);
    this.onChange();
    return true;
  }

  redo() {
    const s = this.redoStack.pop();
    if (!s) return false;
    this.undoStack.push({ ...this.snapshot(s.label) });
    this.restore(s);
    this.onChange();
    return true;
  }

  get undoLabel() {
    return this.undoStack.at(-1)?.label ?? null;
  }

  get redoLabel() {
    return this.redoStack.at(-1)?.label ?? null;
  }

  // `rule-<n>` with n above every number any rule id of this spec ever had.
  newId() {
    let n = 0;
    for (const id of this.ids) {
      const m = /^rule-(\d+)$/.exec(id);
      if (m) n = Math.max(n, Number(m[1]));
    }
    const id = `rule-${n + 1}`;
    this.ids.add(id);
    return id;
  }

  select(i, vertex = null) {
    this.selected = i;
    this.vertex = i === null ? null : vertex;
    this.onChange();
  }

  // -- rules ---------------------------------------------------------------------------------
  addRule(kind, points) {
    this.begin("draw rule");
    const props = { kind, name: "" };
    if (kind.endsWith("road")) props.direction = [1, 0];
    if (kind === "speed_limit_zone") props.max_speed = 0.5;
    const f = { type: "Feature", id: this.newId(), geometry: { type: "Polygon", coordinates: [[]] }, properties: props };
    setVertices(f, points);
    this.features.push(f);
    this.select(this.features.length - 1);
    return f;
  }

  deleteRule(i) {
    this.begin(`delete ${this.features[i].id}`);
    this.features.splice(i, 1);
    this.select(null);
  }

  // Move rule i by (dx, dy) metres from the corners `from` (the corners when the drag began).
  moveRule(i, dx, dy, from = verticesOf(this.features[i])) {
    setVertices(
      this.features[i],
      from.map(([x, y]) => [x + dx, y + dy]),
    );
    this.onChange();
  }

  moveVertex(i, k, [x, y]) {
    const pts = verticesOf(this.features[i]);
    pts[k] = [x, y];
    setVertices(this.features[i], pts);
    this.onChange();
  }

  // A new corner after corner k (on the edge k -> k+1), at `at` or the edge's middle.
  insertVertex(i, k, at = null) {
    const pts = verticesOf(this.features[i]);
    const a = pts[k];
    const b = pts[(k + 1) % pts.length];
    this.begin("add corner");
    pts.splice(k + 1, 0, at || [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2]);
    setVertices(this.features[i], pts);
    this.select(i, k + 1);
  }

  // Remove corner k; a polygon keeps at least three corners (false when it has only three).
  removeVertex(i, k) {
    const pts = verticesOf(this.features[i]);
    if (pts.length <= 3) return false;
    this.begin("remove corner");
    pts.splice(k, 1);
    setVertices(this.features[i], pts);
    this.select(i, null);
    return true;
  }

  setProperty(i, what, apply) {
    this.begin(what);
    apply(this.features[i]);
    this.onChange();
  }

  // -- points of interest --------------------------------------------------------------------
  addPoi([x, y]) {
    const names = new Set(this.pois.map((p) => p.name));
    let n = this.pois.length + 1;
    while (names.has(`point-${n}`)) n++;
    this.begin("add point", { pois: true });
    const p = { name: `point-${n}`, x: round(x), y: round(y), kind: "poi" };
    this.pois.push(p);
    this.poi = p.name;
    this.onChange();
    return p;
  }

  movePoi(name, [x, y]) {
    const p = this.pois.find((q) => q.name === name);
    if (!p) return;
    p.x = round(x);
    p.y = round(y);
    this.onChange();
  }

  renamePoi(name, to) {
    const p = this.pois.find((q) => q.name === name);
    if (!p || !to || to === name) return false;
    if (this.pois.some((q) => q.name === to)) return false;
    this.begin("rename point", { pois: true });
    p.name = to;
    this.poi = to;
    this.onChange();
    return true;
  }

  deletePoi(name) {
    this.begin(`delete point ${name}`, { pois: true });
    this.pois = this.pois.filter((p) => p.name !== name);
    this.poi = null;
    this.onChange();
  }
}
