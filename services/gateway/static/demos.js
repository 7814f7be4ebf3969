// Learning a driving style from demonstrations (fleet managers): CSV drives (t,x,y,heading,speed)
// on a stored map, sent to POST /robot-types/{type}/style/demonstrations as a background job
// (checked at once; then followed until it ends, stylejobs.js); a planner worker learns the style
// and the view lists its new version. A CSV's error, found at once or by the worker, is shown next
// to the files.

import { describe } from "./api.js";
import { h } from "./dom.js";

const ID = /^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$/;

function field(id, label, input, hint = null) {
  return h("div", { class: "field" }, h("label", { for: id }, label), input, hint ? h("p", { class: "hint", id: `${id}-hint` }, hint) : null);
}

// Made once per visit of the view and kept across its redraws (a comparison), with what was typed.
export function demoForm(view) {
  if (!view.app.may("style.write") || !view.specs.length) return null;
  view.demoForm ??= makeForm(view);
  return view.demoForm;
}

function makeForm(view) {
  const error = h("p", { class: "rule-error", id: "demo-error", role: "alert", hidden: true });
  const form = h(
    "form",
    { id: "demo-form", class: "form", "aria-labelledby": "demo-title", onsubmit: (e) => (e.preventDefault(), learn(view, form, error)) },
    h("h3", { id: "demo-title" }, "Learn a style from demonstrations"),
    field("demo-type", "Robot type", h("input", { id: "demo-type", required: true, placeholder: "e.g. tugger" })),
    field(
      "demo-spec",
      "Driven on the map of",
      h("select", { id: "demo-spec" }, view.specs.map((s) => h("option", { value: s.map_hash }, s.spec_id))),
    ),
    field(
      "demo-files",
      "Drives (CSV)",
      h("input", { id: "demo-files", type: "file", multiple: true, required: true, accept: ".csv,text/csv", "aria-describedby": "demo-files-hint demo-error" }),
      "One file per drive, columns t,x,y,heading,speed (s, m, m, rad, m/s).",
    ),
    error,
    field("demo-k", "Connections per start (k)", h("input", { id: "demo-k", type: "number", min: 1, value: 50 })),
    h(
      "details",
      {},
      h("summary", {}, "Neighbourhood and trajectory family (JSON, optional)"),
      field("demo-neighbourhood", "Neighbourhood", h("input", { id: "demo-neighbourhood", placeholder: "the 1 m default" })),
      field("demo-family", "Family", h("input", { id: "demo-family", placeholder: "the default" })),
      field("demo-samples", "Prior samples (N)", h("input", { id: "demo-samples", type: "number", min: 1, value: 10 })),
    ),
    h("progress", { id: "demo-progress", max: 1, value: 0, hidden: true, "aria-label": "upload progress" }),
    h("button", { id: "demo-go", type: "submit", class: "primary" }, "Learn the style"),
  );
  return form;
}

async function learn(view, form, error) {
  const $ = (id) => form.querySelector(`#${id}`);
  // the form is drawn anew when the view is (a reconnect, a new version): say things in the one shown
  const say = (text) => {
    const el = view.panel.querySelector("#demo-error") || error;
    el.textContent = text;
    el.hidden = !text;
  };
  const type = $("demo-type").value.trim();
  if (!ID.test(type)) return say("Robot type: letters, digits, '.', '_' or '-' (up to 64), starting with a letter or digit.");
  const busy = view.jobs.busy(type);
  if (busy) return say(`The style of ${type} is being learned already (job ${busy.job_id}, ${busy.status}): wait until it ends.`);
  const fd = new FormData();
  const files = [...$("demo-files").files];
  for (const f of files) fd.append("demonstrations", f, f.name);
  fd.append("map_hash", $("demo-spec").value);
  fd.append("k", $("demo-k").value || "50");
  fd.append("samples", $("demo-samples").value || "10");
  for (const k of ["neighbourhood", "family"]) if ($(`demo-${k}`).value.trim()) fd.append(k, $(`demo-${k}`).value.trim());
  const go = $("demo-go");
  const bar = $("demo-progress");
  go.disabled = true;
  say("");
  view.app.notice(`Sending ${files.length} drive${files.length === 1 ? "" : "s"} of ${type}…`);
  // a CSV's own error names the file ("drive.csv:line 2"); every other one goes to the banner
  const failed = (err) => {
    if (view.app.current === "styles") view.app.notice("");
    const names = files.map((f) => f.name);
    const named = err.status === 422 && names.some((n) => String(err.field || "").startsWith(n) || String(err.message).includes(n));
    if (named) say(describe(err));
    else if (err.status === 413) say(`The drives are too large to send: ${describe(err)}`);
    else if (err.status === 409) say(`${err.message[0].toUpperCase()}${err.message.slice(1)}.`); // no edit by someone else: a job of this type
    else view.app.showError(describe(err));
  };
  const done = async (job) => {
    const v = await view.app.api.get(`/robot-types/${encodeURIComponent(job.robot_type)}/style?version=${job.version}`);
    const drives = `${v.demonstrations} demonstration${v.demonstrations === 1 ? "" : "s"}`;
    view.app.notice(`Learned ${v.robot_type} v${v.version} from ${drives}: ${v.connections} connections, t-error ${Number(v.t_error).toFixed(3)}.`);
  };
  try {
    bar.hidden = false;
    const path = `/robot-types/${encodeURIComponent(type)}/style/demonstrations?background=true`;
    const job = await view.app.api.upload(path, fd, (x) => (bar.value = x));
    bar.hidden = true;
    await view.jobs.sent(job, { done, failed }); // checked and queued: followed until it ends
  } catch (err) {
    failed(err);
  } finally {
    go.disabled = false;
    bar.hidden = true;
  }
}
