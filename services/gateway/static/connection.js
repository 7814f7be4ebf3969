// The page's link to the fleet, as the reader sees it (app.js): the live event stream lost and
// back (the gateway restarting), a fleet service gone and back (the learner restarting), and a
// token the gateway no longer accepts (replaced in its token file). One status line under the
// header says which; the page catches up once the link is back, and a refused token is asked for
// again in place: what was drawn or typed stays.

import { describe } from "./api.js";
import { h } from "./dom.js";

const SERVICES = {
  learner: ["The learner is not answering (it may be restarting): answers and new queries wait until it is back", "The learner is back"],
  planner: ["No planner worker is answering: planning waits until one is back", "A planner worker is back"],
  spec_store: ["The specification store is not answering: saving and loading wait until it is back", "The specification store is back"],
};
const KEPT = "What you have drawn or typed here is kept.";

export class Connection {
  constructor(app, el) {
    this.app = app;
    this.el = el;
    this.lost = false;
    this.down = new Set(); // fleet services not answering
    this.asking = null; // the open "log in again" dialog
  }

  say(text, state) {
    this.el.textContent = text;
    this.el.hidden = !text;
    this.el.dataset.state = state;
  }

  // The event stream's state (Api.listen): live, reconnecting or refused.
  stream(state) {
    if (state === "reconnecting") {
      this.lost = true;
      this.say(`The connection to the gateway is lost; reconnecting… ${KEPT} What others do meanwhile shows once it is back.`, "lost");
    } else if (state === "live" && this.lost) {
      this.say("Connected again; bringing the page up to date…", "catching-up");
    } else if (state === "refused") {
      this.refused();
    }
  }

  // The page was brought up to date after a lost stream or a service that came back.
  caughtUp(what = "Connected again") {
    this.lost = false;
    if (this.down.size) return this.services(null);
    this.say(`${what}: the page shows the current state.`, "back");
  }

  // Which fleet services answer ({learner: true, ...}, from the stream's hello and service
  // events); null: say again what is known. Resolves true when one came back (catch up then).
  services(alive) {
    const back = [];
    for (const [name, up] of Object.entries(alive || {})) {
      if (!SERVICES[name]) continue;
      if (up && this.down.delete(name)) back.push(name);
      else if (!up) this.down.add(name);
    }
    if (this.down.size) {
      const lines = [...this.down].map((n) => SERVICES[n][0]);
      this.say(`${lines.join(". ")}. ${KEPT}`, "service-down");
    } else if (back.length) {
      this.say(`${back.map((n) => SERVICES[n][1]).join(". ")}; bringing the page up to date…`, "catching-up");
    }
    return back.length > 0 && !this.down.size ? back.map((n) => SERVICES[n][1]).join(". ") : null;
  }

  // The gateway refused the token (a request or the event stream): ask for one in place.
  refused() {
    if (this.asking) return;
    this.say("The gateway no longer accepts your token: log in again to go on.", "refused");
    const back = document.activeElement;
    const dlg = h("dialog", { id: "relogin", class: "dialog", "aria-labelledby": "relogin-title", "aria-describedby": "relogin-why" });
    const input = h("input", { id: "relogin-token", type: "password", autocomplete: "current-password" });
    const problem = h("p", { id: "relogin-error", class: "warn", role: "alert", hidden: true });
    const done = () => {
      dlg.close();
      dlg.remove();
      this.asking = null;
      back?.isConnected && back.focus?.();
    };
    const form = h(
      "form",
      {
        onsubmit: async (e) => {
          e.preventDefault();
          const err = await this.app.relogin(input.value.trim());
          if (!err) return done();
          problem.textContent = err;
          problem.hidden = false;
          input.select();
        },
      },
      h("h2", { id: "relogin-title" }, "Log in again"),
      h("p", { id: "relogin-why" }, `The gateway no longer accepts your token (it may have been replaced). Enter a valid token to go on. ${KEPT}`),
      h("label", { for: "relogin-token" }, "Access token"),
      input,
      problem,
      h(
        "div",
        { class: "toolbar end" },
        h("button", { type: "button", id: "relogin-logout", onclick: () => this.app.logout() }, "Log out"),
        h("button", { type: "submit", id: "relogin-ok", class: "primary" }, "Log in"),
      ),
    );
    dlg.append(form);
    dlg.addEventListener("cancel", (e) => e.preventDefault()); // Esc does not make the token valid
    document.body.append(dlg);
    this.asking = dlg;
    dlg.showModal();
    input.focus();
  }
}

// Why a token typed into the dialog is not taken, or null when it is.
export function tokenProblem(err, me, role) {
  if (err) return err.status === 401 ? "This token is not accepted either." : describe(err);
  if (me.role !== role) return `This token is for the role ${me.role}, not ${role}: log out and log in with it to work as ${me.role}.`;
  return null;
}
