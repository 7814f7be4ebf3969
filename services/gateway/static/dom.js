// Small DOM helpers: element builder, an accessible confirmation dialog, number formats.

export const h = (tag, attrs = {}, ...kids) => {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith("on")) el.addEventListener(k.slice(2), v);
    else if (k === "value" && (tag === "input" || tag === "textarea")) el.value = v ?? "";
    else if (k === "style") el.style.cssText = v ?? ""; // the CSSOM: the page's policy refuses style attributes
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
// kept element out of the page already, so `active` is taken before building them. A redraw that
// made a new element in its place (a push, a reconnect) focuses the one of the same id.
export function keepFocus(el, active) {
  if (!active || active === document.activeElement) return;
  if (el.contains(active)) return active.focus({ preventScroll: true });
  const twin = !active.isConnected && active.id ? el.querySelector(`#${CSS.escape(active.id)}`) : null;
  twin?.focus({ preventScroll: true });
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

// While a request runs, `buttons` are marked busy: aria-disabled (not disabled: a disabled button
// drops the focus, and a keyboard user would start again from the top of the page) and aria-busy
// on the one pressed, whose text says what is happening. Returns the function that restores them.
// Presses while busy are the caller's to ignore (a flag of its own: a redraw makes new buttons).
export function markBusy(buttons, pressed = null, text = null) {
  const was = buttons.filter(Boolean).map((b) => [b, b.getAttribute("aria-disabled"), b.textContent]);
  for (const [b] of was) b.setAttribute("aria-disabled", "true");
  if (pressed) {
    pressed.setAttribute("aria-busy", "true");
    if (text) pressed.textContent = text;
  }
  return () => {
    for (const [b, disabled, label] of was) {
      if (disabled === null) b.removeAttribute("aria-disabled");
      else b.setAttribute("aria-disabled", disabled);
      b.removeAttribute("aria-busy");
      b.textContent = label;
    }
  };
}

// A second press of a double click (the first one acted already), or a key held down.
export const repeated = (e) => Boolean(e && (e.detail > 1 || e.repeat));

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
