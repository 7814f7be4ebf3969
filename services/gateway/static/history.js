// A specification's versions: view, revert, and the diff of two versions in words (rules added,
// removed and changed, and every learned weight that changed), highlighted on the map.

import { describe } from "./api.js";
import { h, kindWords } from "./dom.js";
import { verticesOf } from "./editor.js";
import { constraintWords, weightWords } from "./wording.js";

const MARK = { added: "#1b5e20", changed: "#0d47a1", weights: "#6a1b9a", removed: "#b71c1c" };

export function historySection(view) {
  const s = view.spec;
  const versions = (view.history || []).map((v) => v.version);
  const opts = (sel) => versions.map((n) => h("option", { value: n, selected: n === sel }, `v${n}`));
  const items = (view.history || [])
    .slice()
    .reverse()
    .map((v) =>
      h(
        "li",
        { "data-version": v.version, "aria-current": v.version === s.version ? "true" : null },
        h("b", {}, `v${v.version}`),
        ` ${v.author}: ${v.message}${v.weights ? " (learned weights)" : ""} `,
        v.version === s.version && !view.editFrom
          ? h("span", { class: "muted" }, "(shown) ")
          : h("button", { type: "button", class: "link", "aria-label": `View version ${v.version}`, onclick: () => view.app.navigate(`/ui/specs/${v.spec_id}/v/${v.version}`) }, "view"),
        view.mayWrite && v.version !== view.latest
          ? h("button", { type: "button", class: "link", "aria-label": `Revert to version ${v.version}`, onclick: () => revert(view, v.version) }, "revert to")
          : null,
      ),
    );
  view.diffOut ??= h("div", { id: "diff-out", class: "diff", "aria-live": "polite" });
  return [
    h("h3", {}, "Version history"),
    h("ol", { class: "history", id: "history" }, items),
    h(
      "div",
      { class: "toolbar" },
      h("label", { for: "diff-a" }, "Compare"),
      h("select", { id: "diff-a" }, opts(Math.max(1, s.version - 1))),
      h("label", { for: "diff-b" }, "with"),
      h("select", { id: "diff-b" }, opts(s.version)),
      h("button", { id: "diff-run", type: "button", onclick: () => runDiff(view) }, "Diff"),
      view.marks.size || view.ghosts.length ? h("button", { id: "diff-clear", type: "button", onclick: () => clearDiff(view) }, "Clear highlight") : null,
    ),
    view.diffOut,
  ];
}

async function revert(view, version) {
  if (view.unsaved && !(await view.askDiscard())) return;
  await view.writing(async () => {
    try {
      const v = await view.app.api.post(`/specs/${view.spec.spec_id}/revert`, { to_version: version });
      view.discard();
      await view.app.navigate(`/ui/specs/${v.spec_id}`, { force: true });
      view.app.notice(`Version ${v.version} restores version ${version}.`);
    } catch (err) {
      view.app.showError(describe(err));
    }
  });
}

function clearDiff(view) {
  view.marks = new Map();
  view.ghosts = [];
  view.diffOut.replaceChildren();
  view.update({ props: false });
}

// What changed in one rule between two features, in words.
function ruleChanges(fa, fb) {
  const pa = fa.properties;
  const pb = fb.properties;
  const out = [];
  if (JSON.stringify(verticesOf(fa)) !== JSON.stringify(verticesOf(fb))) out.push("moved or reshaped");
  if ((pa.name || "") !== (pb.name || "")) out.push(`renamed from “${pa.name || fa.id}”`);
  if (pa.kind !== pb.kind) out.push(`${kindWords(pa.kind)} → ${kindWords(pb.kind)}`);
  const deg = (p) => Math.round((Math.atan2(p.direction?.[1] ?? 0, p.direction?.[0] ?? 1) * 180) / Math.PI);
  if (pa.direction && pb.direction && deg(pa) !== deg(pb)) out.push(`direction ${deg(pa)}° → ${deg(pb)}°`);
  if (pa.max_speed !== pb.max_speed && pb.max_speed !== undefined) out.push(`speed limit ${pa.max_speed ?? "none"} → ${pb.max_speed} m/s`);
  return out.length ? out.join(", ") : "changed";
}

async function runDiff(view) {
  const a = Number(view.panel.querySelector("#diff-a").value);
  const b = Number(view.panel.querySelector("#diff-b").value);
  const id = view.spec.spec_id;
  try {
    const d = await view.app.api.get(`/specs/${id}/diff?a=${a}&b=${b}`);
    const va = view.history.find((v) => v.version === a);
    const vb = view.history.find((v) => v.version === b);
    const fa = new Map(va.geojson.features.map((f) => [String(f.id), f]));
    const fb = new Map(vb.geojson.features.map((f) => [String(f.id), f]));
    const label = (f) => `${f.properties.name || f.id} (${f.id}, ${kindWords(f.properties.kind)})`;
    let info = new Map();
    if (d.weights.length) {
      const table = await view.app.api.get(`/specs/${id}/versions/${b}/constraints`).catch(() => null);
      info = new Map((table?.constraints || []).map((c) => [c.label, c]));
    }
    const byRule = new Map();
    for (const w of d.weights) {
      if (!byRule.has(w.rule_id)) byRule.set(w.rule_id, { name: w.rule_name || w.rule_id, items: [] });
      const c = info.get(w.constraint);
      const kind = c?.kind || w.constraint.split("/").at(-1);
      byRule.get(w.rule_id).items.push(`${constraintWords(w.constraint, kind)}: ${weightWords(w.old, c)} → ${weightWords(w.new, c)}`);
    }
    const section = (title, cls, rows) =>
      h("div", { class: `diff-part ${cls}` }, h("b", {}, `${title}: `), rows.length ? h("ul", {}, rows.map((r) => h("li", {}, r))) : "none");
    view.diffOut.replaceChildren(
      h("p", {}, `From version ${a} to version ${b}:`),
      section("Added", "added", d.added.map((k) => label(fb.get(k)))),
      section("Removed", "removed", d.removed.map((k) => label(fa.get(k)))),
      section("Changed", "changed", d.changed.map((k) => `${label(fb.get(k))}: ${ruleChanges(fa.get(k), fb.get(k))}`)),
      section(
        "Weights",
        "weights",
        [...byRule.values()].map((r) => `${r.name}: ${r.items.join("; ")}`),
      ),
      h("p", { class: "hint" }, "On the map: added green, changed blue, new weights purple, removed red dashed."),
    );
    // the map shows version b with the differences marked
    if (view.spec.version !== b && !view.unsaved) await view.app.navigate(`/ui/specs/${id}/v/${b}`);
    view.marks = new Map();
    for (const k of d.added) view.marks.set(k, { colour: MARK.added, label: `added: ${fb.get(k).properties.name || k}` });
    for (const k of d.changed) view.marks.set(k, { colour: MARK.changed, label: `changed: ${fb.get(k).properties.name || k}` });
    for (const [k, r] of byRule) if (!view.marks.has(k)) view.marks.set(k, { colour: MARK.weights, label: `weight: ${r.name}`, dash: true });
    view.ghosts = d.removed.map((k) => ({ ring: fa.get(k).geometry.coordinates[0], colour: MARK.removed, label: `removed: ${fa.get(k).properties.name || k}` }));
    view.update({ props: false });
  } catch (err) {
    view.app.showError(describe(err));
  }
}
