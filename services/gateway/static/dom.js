// Small DOM helpers: element builder, an accessible confirmation dialog, number formats.

export const h = (tag, attrs = {}, ...kids) => {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else if (k === "value" && (tag === "input" || tag === "textarea")) el.value = v ?? "";
    else if (v !== false && v !== null && v !== undefined) el.setAttribute(k, v === true ? "" : v);
  }
  for (const kid of kids.flat(Infinity)) {
    if (kid === null || kid === undefined || kid === false || kid === "") continue;
    el.append(kid instanceof Node ? kid : document.createTextNode(String(kid)));
  }
  return el;
};

// Replace an element's children; nested lists are flattened and empty entries skipped, as in h().
export function fill(el, ...kids) {
  el.replaceChildren(...kids.flat(Infinity).filter((k) => k !== null && k !== undefined && k !== false && k !== ""));
}

// Give the focus back to `active` (the focused element before a redraw of `el`) when the redraw
// kept it: a form being typed into that a push redrew around. Building the new children moves a
// kept element out of the page already, so `active` is taken before building them.
export function keepFocus(el, active) {
  if (active && active !== document.activeElement && el.contains(active)) active.focus({ preventScroll: true });
}

// A modal question with two answers; resolves true for `confirm`, false for `cancel` or Esc.
// Focus goes to the safe answer and back to where it was afterwards.
export function confirmDialog({ title, body = [], confirm = "OK", cancel = "Cancel", danger = false, id = "confirm" }) {
  const back = document.activeElement;
  return new Promise((resolve) => {
    const dlg = h("dialog", { id, "aria-labelledby": `${id}-title`, class: "dialog" });
    const done = (answer) => {
      dlg.close();
      dlg.remove();
      back?.focus?.();
      resolve(answer);
    };
    const no = h("button", { id: `${id}-cancel`, type: "button", onclick: () => done(false) }, cancel);
    const yes = h(
      "button",
      { id: `${id}-ok`, type: "button", class: danger ? "danger solid" : "primary", onclick: () => done(true) },
      confirm,
    );
    dlg.append(h("h2", { id: `${id}-title` }, title), h("div", { class: "dialog-body" }, body), h("div", { class: "toolbar end" }, no, yes));
    dlg.addEventListener("cancel", (e) => {
      e.preventDefault();
      done(false);
    });
    document.body.append(dlg);
    dlg.showModal();
    no.focus();
  });
}

export const fmt = (x, d = 2) => (x === null || x === undefined || !Number.isFinite(Number(x)) ? "–" : Number(x).toFixed(d));

// Seconds for a person: "12.3 s", "2 min 5 s".
export function seconds(x) {
  if (x === null || x === undefined || !Number.isFinite(Number(x))) return "–";
  const s = Number(x);
  if (Math.abs(s) < 120) return `${s.toFixed(1)} s`;
  const m = Math.floor(Math.abs(s) / 60);
  return `${s < 0 ? "−" : ""}${m} min ${Math.round(Math.abs(s) - 60 * m)} s`;
}

export const signed = (x) => `${x > 0 ? "+" : x < 0 ? "−" : "±"}${seconds(Math.abs(x))}`;

export const kindWords = (kind) => String(kind).replaceAll("_", " ");
