// A new site from your own files (fleet managers): a ROS map (YAML + image) becomes a map and an
// empty specification to draw rules on; a Nav2 site (map, keep-out and speed masks, route graph)
// becomes a map with points of interest and a specification with its rules. Upload progress and
// the server's errors are shown next to the file they are about.

import { ApiError, describe } from "./api.js";
import { h } from "./dom.js";

const ID = /^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$/;

function fileField(id, label, hint, multiple = true, accept = ".yaml,.yml,.pgm,.png") {
  return h(
    "div",
    { class: "field file", "data-field": id },
    h("label", { for: id }, label),
    h("input", { id, name: id, type: "file", multiple, accept, "aria-describedby": `${id}-hint ${id}-error` }),
    h("p", { class: "hint", id: `${id}-hint` }, hint),
    h("p", { class: "rule-error", id: `${id}-error`, role: "alert", hidden: true }),
  );
}

function textField(id, label, attrs = {}) {
  return h(
    "div",
    { class: "field", "data-field": id },
    h("label", { for: id }, label),
    h("input", { id, name: id, "aria-describedby": `${id}-error`, ...attrs }),
    h("p", { class: "rule-error", id: `${id}-error`, role: "alert", hidden: true }),
  );
}

export class SitesView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
  }

  title() {
    return "New site";
  }

  async show() {
    this.app.map.clear();
    this.app.map.redraw();
    if (!this.app.may("map.write")) {
      this.panel.replaceChildren(h("h2", {}, "New site"), h("p", {}, "Your role may not upload maps."));
      return;
    }
    const upload = h(
      "form",
      { id: "upload-form", class: "form", "aria-labelledby": "upload-title", onsubmit: (e) => (e.preventDefault(), this.upload(e.target)) },
      h("h3", { id: "upload-title" }, "Upload a ROS map"),
      textField("upload-spec", "Specification id", { required: true, placeholder: "e.g. hall-b" }),
      fileField("upload-files", "Map files", "The map_server YAML and the image it names (PGM or PNG)."),
      textField("upload-step", "Lattice step (m, optional)", { type: "number", step: "0.05", min: "0.05", placeholder: "0.5" }),
      h("progress", { id: "upload-progress", max: 1, value: 0, hidden: true, "aria-label": "upload progress" }),
      h("button", { type: "submit", id: "upload-go", class: "primary" }, "Upload and create the specification"),
    );
    const nav2 = h(
      "form",
      { id: "nav2-form", class: "form", "aria-labelledby": "nav2-title", onsubmit: (e) => (e.preventDefault(), this.importNav2(e.target)) },
      h("h3", { id: "nav2-title" }, "Import a Nav2 site"),
      textField("nav2-spec", "Specification id", { required: true, placeholder: "e.g. depot" }),
      fileField("nav2-map", "Map", "The map's YAML and image."),
      fileField("nav2-keepout", "Keep-out mask (optional)", "KeepoutFilter mask: YAML and image. Its areas become avoid zones."),
      fileField("nav2-speed", "Speed mask (optional)", "SpeedFilter mask: YAML and image. Its areas become speed-limit zones."),
      fileField("nav2-graph", "Route graph (optional)", "Route Server graph (GeoJSON): edges become roads, nodes points of interest.", false, ".geojson,.json"),
      h(
        "div",
        { class: "field" },
        h("label", { for: "nav2-two-way" }, "Two-way routes"),
        h("select", { id: "nav2-two-way" }, h("option", { value: "road" }, "one two-way road"), h("option", { value: "lanes" }, "two one-way lanes")),
      ),
      h("progress", { id: "nav2-progress", max: 1, value: 0, hidden: true, "aria-label": "import progress" }),
      h("button", { type: "submit", id: "nav2-go", class: "primary" }, "Import the site"),
    );
    this.panel.replaceChildren(
      h("a", { href: "/ui/specs", class: "back", onclick: (e) => (e.preventDefault(), this.app.navigate("/ui/specs")) }, "← Map & rules"),
      h("h2", {}, "New site"),
      h("p", {}, "Bring your own site: its map, then rules and points of interest drawn in Map & rules, or all of it from Nav2."),
      upload,
      nav2,
    );
  }

  // Show an error next to the field it names (files[1] -> upload-files, keepout[0] -> nav2-keepout).
  fieldError(form, prefix, err) {
    this.app.clearError(); // an earlier attempt's banner is not about this one
    for (const p of form.querySelectorAll(".rule-error")) p.hidden = true;
    const base = String(err.field || "").replace(/\[\d+\].*$/, "").replace(/\..*$/, "");
    const map = { files: "files", resolution: "files", lattice: "step", map: "map", keepout: "keepout", speed: "speed", graph: "graph", spec_id: "spec", two_way: "two-way" };
    // a specification id that is taken belongs next to the id
    let target = form.querySelector(`#${prefix}-${err.code === "already_exists" ? "spec" : map[base] || base}-error`);
    if (!target && err.status === 422) {
      // a file's own error names the file: find the input holding it
      for (const input of form.querySelectorAll("input[type=file]")) {
        if ([...input.files].some((f) => f.name === err.field || String(err.message).includes(f.name))) target = form.querySelector(`#${input.id}-error`);
      }
    }
    let text = describe(err);
    if (!target && err.status === 413 && base === "body") {
      // the request as a whole is too large: say it next to the largest file, which made it so
      let big = null;
      for (const input of form.querySelectorAll("input[type=file]")) for (const f of input.files) if (!big || f.size > big.file.size) big = { file: f, input };
      if (big) {
        target = form.querySelector(`#${big.input.id}-error`);
        text = `${big.file.name} is ${(big.file.size / 2 ** 20).toFixed(1)} MiB: ${text}`;
      }
    }
    if (target) {
      target.textContent = text;
      target.hidden = false;
      target.previousElementSibling?.previousElementSibling?.setAttribute?.("aria-invalid", "true");
    } else this.app.showError(text);
  }

  progress(form, id, fraction) {
    const bar = form.querySelector(`#${id}`);
    bar.hidden = fraction === null;
    if (fraction !== null) bar.value = fraction;
  }

  checkId(form, id) {
    const input = form.querySelector(`#${id}`);
    const v = input.value.trim();
    const err = form.querySelector(`#${id}-error`);
    const ok = ID.test(v);
    err.textContent = ok ? "" : "Letters, digits, '.', '_' or '-' (up to 64), starting with a letter or digit.";
    err.hidden = ok;
    input.setAttribute("aria-invalid", ok ? "false" : "true");
    return ok ? v : null;
  }

  // Throws the server's own 409 wording when a specification of this id exists already.
  async idIsFree(spec) {
    try {
      await this.app.api.get(`/specs/${encodeURIComponent(spec)}`);
    } catch (err) {
      if (err instanceof ApiError && err.status === 404) return;
      throw err;
    }
    throw new ApiError(409, "already_exists", `spec '${spec}' already exists`, "spec_id");
  }

  async upload(form) {
    const spec = this.checkId(form, "upload-spec");
    if (!spec) return;
    const files = form.querySelector("#upload-files").files;
    const fd = new FormData();
    for (const f of files) fd.append("files", f, f.name);
    const step = form.querySelector("#upload-step").value;
    if (step) fd.append("lattice", JSON.stringify({ kind: "lattice", step_m: Number(step), speeds_mps: [0, 0.5, 1.0], footprint_radius_m: 0.3, feature_samples: 4 }));
    const go = form.querySelector("#upload-go");
    go.disabled = true;
    try {
      await this.idIsFree(spec); // before the map is stored: a taken id stores nothing
      this.progress(form, "upload-progress", 0);
      const map = await this.app.api.upload("/maps", fd, (x) => this.progress(form, "upload-progress", x));
      await this.app.api.post("/specs", { spec_id: spec, map_hash: map.map_hash, geojson: { type: "FeatureCollection", features: [] }, message: `new site from ${files[0]?.name || "an upload"}` });
      await this.app.navigate(`/ui/specs/${spec}`);
      const stored = map.created
        ? `Map ${map.name} stored (${map.cols} × ${map.rows} cells at ${map.resolution} m).`
        : `This map was stored already as ${map.name} (the same ${map.cols} × ${map.rows} cells at ${map.resolution} m): ${spec} uses it with its stored lattice (step ${map.lattice.step_m} m).`;
      this.app.notice(`${stored} Draw rules and add points of interest, then save.`);
    } catch (err) {
      this.fieldError(form, "upload", err);
    } finally {
      go.disabled = false;
      this.progress(form, "upload-progress", null);
    }
  }

  async importNav2(form) {
    const spec = this.checkId(form, "nav2-spec");
    if (!spec) return;
    const fd = new FormData();
    fd.append("spec_id", spec);
    for (const [field, id] of [["map", "nav2-map"], ["keepout", "nav2-keepout"], ["speed", "nav2-speed"], ["graph", "nav2-graph"]]) {
      for (const f of form.querySelector(`#${id}`).files) fd.append(field, f, f.name);
    }
    fd.append("two_way", form.querySelector("#nav2-two-way").value);
    const go = form.querySelector("#nav2-go");
    go.disabled = true;
    try {
      this.progress(form, "nav2-progress", 0);
      const r = await this.app.api.upload("/imports/nav2", fd, (x) => this.progress(form, "nav2-progress", x));
      await this.app.navigate(`/ui/specs/${r.spec.spec_id}`);
      this.app.notice(`Imported ${r.spec.spec_id}: ${r.rules} rules and ${r.map.points_of_interest.length} points of interest.`);
    } catch (err) {
      this.fieldError(form, "nav2", err);
    } finally {
      go.disabled = false;
      this.progress(form, "nav2-progress", null);
    }
  }
}
