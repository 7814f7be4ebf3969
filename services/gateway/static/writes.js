// What Map & rules (rules.js) writes: a new version saved from the edits (one save at a time),
// the hold on the announcement of a version the page writes itself (a save or a revert), and the
// edits put on top of a version someone else saved meanwhile.

import { describe } from "./api.js";
import { markBusy } from "./dom.js";
import { mergeEdits } from "./editor.js";

// A save or a revert writes a version and then shows it itself. The version's announcement
// (server push) may come before the reply or after it, while the new version loads: it is held
// until the write is done, and then looked at again, when the version is known and passed over.
// Otherwise the page's own version showed as "saved meanwhile", or was loaded twice over edits.
export async function writing(view, work) {
  const outer = view.held === null; // a revert asked for during a save holds into the same list
  if (outer) view.held = [];
  try {
    return await work();
  } finally {
    if (outer) {
      const held = view.held;
      view.held = null;
      for (const note of held) if (view.app.current === "rules") await view.onSpec(note).catch((err) => view.app.showError(describe(err)));
    }
  }
}

// One save at a time: a second press while the first is on its way would be refused as based on
// a version that is no longer the latest (the one the first press wrote), and say someone else did it.
export async function save(view) {
  if (view.saving) return;
  view.saving = true;
  const button = view.panel.querySelector("#save-spec");
  const restore = markBusy([button], button, "Saving…");
  try {
    await writing(view, () => write(view));
  } finally {
    view.saving = false;
    if (button.isConnected) restore();
  }
}

async function write(view) {
  const d = view.doc;
  const message = view.panel.querySelector("#save-message")?.value.trim() || (view.editFrom ? `rules of version ${view.editFrom}` : "edited in the terminal");
  try {
    if (d.poisChanged) {
      const m = await view.app.api.put(`/maps/${view.spec.map_hash}/points-of-interest`, { points_of_interest: d.pois });
      view.app.maps.delete(view.spec.map_hash);
      view.app.map.grid.points_of_interest = m.points_of_interest;
    }
    let text = "Saved the points of interest.";
    if (d.rulesChanged) {
      const geojson = { ...view.spec.geojson, features: d.features };
      const v = await view.app.api.post(`/specs/${view.spec.spec_id}/versions`, { base_version: view.spec.version, geojson, message });
      text = `Saved ${v.spec_id} version ${v.version}.`;
    }
    d.undoStack = [];
    await view.app.navigate(`/ui/specs/${view.spec.spec_id}`, { force: true });
    view.app.notice(text);
  } catch (err) {
    const m = /^features\[(\d+)\]/.exec(err.field || "");
    if (err.status === 422 && m) {
      view.errors = new Map([[Number(m[1]), describe(err)]]); // the message names the field
      d.select(Number(m[1]));
      view.update();
    } else {
      if (err.status === 409 && d.rulesChanged) view.behind = (await view.app.api.get(`/specs/${view.spec.spec_id}`)).version;
      view.update();
      view.app.showError(describe(err));
    }
  }
}

// Someone saved a newer version while this one was edited: the edits are put on top of it
// (mergeEdits) and stay unsaved, to be looked at and saved as the version after it.
export async function rebase(view) {
  const id = view.spec.spec_id;
  const [latest, history] = await Promise.all([view.app.api.get(`/specs/${id}`), view.app.api.get(`/specs/${id}/versions`)]);
  const { features, replaced } = mergeEdits(view.spec.geojson.features, view.doc.features, latest.geojson.features);
  const { pois, poisChanged } = view.doc;
  view.spec = latest;
  view.history = history;
  view.behind = null;
  view.startDoc(latest.geojson.features);
  view.doc.begin(`your edits on top of version ${latest.version}`);
  view.doc.features = features;
  for (const f of features) view.doc.ids.add(String(f.id));
  if (poisChanged) Object.assign(view.doc, { pois, poisChanged });
  view.render();
  const yours = replaced.length ? ` Version ${latest.version} changed ${replaced.join(", ")} too: yours replace its; look before you save.` : "";
  view.app.notice(`Your edits are on top of version ${latest.version} (by ${latest.author}), with its changes.${yours} Saving makes version ${latest.version + 1}.`);
}
