// The operator terminal: log in, then Map & rules, Sessions and Robots over one map. Every view
// has its URL (/ui/specs/<id>/v/<n>, /ui/sessions/<id>, ...), so Back, reload and links work;
// leaving a view with unsaved edits asks first.

import { Api, describe } from "./api.js";
import { Connection, tokenProblem } from "./connection.js";
import { MapView } from "./mapview.js";
import { RobotsView } from "./robots.js";
import { RulesView } from "./rules.js";
import { SessionsView } from "./sessions.js";
import { SitesView } from "./sites.js";
import { StylesView } from "./styles.js";

const $ = (sel) => document.querySelector(sel);

// A field applies what was typed on "change", which fires when it loses focus: reloading, closing
// or going Back with the keyboard does not move the focus, so before leaving, make it fire.
function commitTyping() {
  const el = document.activeElement;
  if (el?.matches?.("input, select, textarea")) el.blur();
}

// A URL path -> {view, ...}; unknown paths go to the role's start view.
export function parseRoute(path) {
  const parts = path.replace(/^\/ui\/?/, "").split("/").filter(Boolean).map(decodeURIComponent);
  if (parts[0] === "specs") return { view: "rules", spec: parts[1] || null, version: parts[2] === "v" && parts[3] ? Number(parts[3]) : null };
  if (parts[0] === "sites") return { view: "sites" };
  if (parts[0] === "sessions") return { view: "sessions", session: parts[1] || null };
  if (parts[0] === "robots") return { view: "robots" };
  if (parts[0] === "styles") return { view: "styles" };
  return { view: null };
}

const TAB = { rules: "rules", sites: "rules", sessions: "sessions", robots: "robots", styles: "styles" };

class App {
  constructor() {
    this.map = new MapView($("#map"), $("#coords"));
    this.conn = new Connection(this, $("#conn"));
    this.maps = new Map();
    this.current = null;
    this.path = null;
    $("#login-form").addEventListener("submit", (e) => {
      e.preventDefault();
      this.login($("#token").value.trim());
    });
    $("#logout").addEventListener("click", () => this.logout());
    $("#zoom-in").addEventListener("click", () => this.map.zoom(1.25));
    $("#zoom-out").addEventListener("click", () => this.map.zoom(0.8));
    $("#zoom-fit").addEventListener("click", () => this.map.fit());
    $("#error-close").addEventListener("click", () => this.clearError());
    for (const tab of document.querySelectorAll("nav [data-view]")) {
      tab.addEventListener("click", (e) => {
        e.preventDefault();
        this.navigate(tab.getAttribute("href"));
      });
    }
    document.addEventListener("keydown", (e) => this.onKey(e));
    window.addEventListener("popstate", () => this.onPop());
    window.addEventListener("beforeunload", (e) => {
      commitTyping();
      if (Object.values(this.views || {}).some((v) => v.unsaved)) {
        e.preventDefault();
        e.returnValue = "";
      }
    });
    window.addEventListener("unhandledrejection", (e) => this.showError(describe(e.reason)));
    const saved = sessionStorage.getItem("prefleet-token");
    if (saved) this.login(saved);
  }

  async login(token) {
    if (!token) return this.showError("Enter a token.");
    const api = new Api(token, () => this.clearError());
    try {
      this.me = await api.get("/whoami");
    } catch (err) {
      sessionStorage.removeItem("prefleet-token");
      return this.showError(describe(err));
    }
    sessionStorage.setItem("prefleet-token", token);
    api.onRefused = () => this.conn.refused();
    api.onForbidden = () => this.checkRole();
    this.api = api;
    this.setMe(this.me);
    this.clearError();
    $("#login").hidden = true;
    $("#main").hidden = false;
    this.views = {
      rules: new RulesView(this, $("#panel")),
      sites: new SitesView(this, $("#panel")),
      sessions: new SessionsView(this, $("#panel")),
      robots: new RobotsView(this, $("#panel")),
      styles: new StylesView(this, $("#panel")),
    };
    this.startEvents();
    this.map.resize();
    const start = this.role === "viewer" ? "/ui/robots" : this.role === "operator" ? "/ui/sessions" : "/ui/specs";
    const route = parseRoute(location.pathname);
    await this.navigate(route.view ? location.pathname : start, { replace: true, force: true });
  }

  // The live event stream (server push), started again after a new token.
  startEvents() {
    this.stopEvents?.();
    this.stopEvents = this.api.listen(
      (kind, body) => this.onEvent(kind, body),
      (state, retry) => {
        const text = { live: "● live", refused: "● refused", reconnecting: `● reconnecting${retry ? ` in ${retry} s` : ""}` }[state];
        $("#live").textContent = text;
        $("#live").dataset.state = state;
        this.conn.stream(state);
      },
    );
  }

  // A new token for the one the gateway no longer accepts (the "log in again" dialog): the
  // same role goes on where it was, with what was drawn or typed; resolves to why not, or null.
  async relogin(token) {
    if (!token) return "Enter a token.";
    let me = null;
    let err = null;
    try {
      me = await new Api(token).get("/whoami");
    } catch (e) {
      err = e;
    }
    const problem = tokenProblem(err, me, this.role);
    if (problem) return problem;
    this.api.token = token;
    sessionStorage.setItem("prefleet-token", token);
    this.clearError();
    this.startEvents();
    this.catchUp("Logged in again"); // what was refused meanwhile was not seen
    return null;
  }

  // Notices may have been missed (a lost stream, a service back): show the current state again.
  // Unsaved rule edits stay: the rules view only learns of versions saved meanwhile.
  async catchUp(what) {
    if (!this.current) return;
    try {
      if (this.current === "rules" && this.views.rules.unsaved) await this.views.rules.catchUp();
      else await this.route(location.pathname);
    } catch (err) {
      this.showError(describe(err));
    }
    this.conn.caughtUp(what);
  }

  // Who the token is (GET /whoami): the name and role in the header, and the actions the page
  // offers controls for (may).
  setMe(me) {
    this.me = me;
    this.role = me.role;
    this.actions = new Set(me.actions);
    $("#who").textContent = `${me.name} (${me.role})`;
    document.body.dataset.role = me.role;
  }

  // The token's role can change under the page (the gateway restarted with a token file that
  // gives it another one): after a refused write (403) and when the event stream's hello names
  // another role, ask /whoami again; a new role gets its controls at once (the view is drawn
  // again, unsaved rule edits kept) and the notice line says so. Resolves true when it changed.
  async checkRole() {
    let me;
    try {
      me = await this.api.get("/whoami");
    } catch {
      return false; // the gateway says why on the next request
    }
    const same = me.role === this.role && me.actions.length === this.actions.size && me.actions.every((a) => this.actions.has(a));
    if (same) return false;
    const was = this.role;
    this.setMe(me);
    try {
      if (this.current === "rules" && this.views.rules.unsaved) this.views.rules.render();
      else if (this.current) await this.route(location.pathname);
    } catch (err) {
      this.showError(describe(err));
    }
    const what = was === me.role ? `What your role ${me.role} may do changed` : `Your role changed from ${was} to ${me.role}`;
    this.notice(`${what}: the page now offers only what it may do.`);
    return true;
  }

  logout() {
    this.stopEvents?.();
    sessionStorage.removeItem("prefleet-token");
    location.assign("/ui/");
  }

  // Leaving unsaved edits asks first; true when it is fine to go on.
  async guard(to) {
    commitTyping();
    const next = parseRoute(to);
    for (const v of Object.values(this.views || {})) {
      if (!v.unsaved || v.keeps?.(next)) continue;
      if (!(await v.askDiscard())) return false;
      v.discard();
    }
    return true;
  }

  // Go to a view by its URL (pushes a history entry unless `replace`).
  async navigate(path, { replace = false, force = false } = {}) {
    if (!force && !(await this.guard(path))) return false;
    if (!this.conn.lost && !this.conn.down.size && !this.conn.asking) this.conn.say("", "ok"); // "connected again" is old news
    if (path !== location.pathname) history[replace ? "replaceState" : "pushState"]({}, "", path);
    await this.route(path);
    return true;
  }

  // Change the URL to match what is shown, without routing.
  setUrl(path, replace = false) {
    if (path !== location.pathname) history[replace ? "replaceState" : "pushState"]({}, "", path);
    this.path = path;
  }

  async onPop() {
    const to = location.pathname;
    if (!(await this.guard(to))) {
      history.pushState({}, "", this.path); // stay: the edits are kept
      return;
    }
    await this.route(to);
  }

  async route(path) {
    const r = parseRoute(path);
    if (!r.view) return this.navigate(this.role === "viewer" ? "/ui/robots" : "/ui/specs", { replace: true, force: true });
    this.path = path;
    this.current = r.view;
    this.map.tool = null;
    for (const tab of document.querySelectorAll("nav [data-view]")) {
      const on = tab.dataset.view === TAB[r.view];
      tab.classList.toggle("active", on);
      if (on) tab.setAttribute("aria-current", "page");
      else tab.removeAttribute("aria-current");
    }
    this.notice("");
    this.clearError();
    try {
      await this.views[r.view].show(r);
    } catch (err) {
      this.showError(describe(err));
    }
    document.title = `${this.title?.() || r.view} — prefleet`;
  }

  title() {
    const v = this.views[this.current];
    return v?.title?.() || { rules: "Map & rules", sites: "New site", sessions: "Sessions", robots: "Robots", styles: "Driving styles" }[this.current];
  }

  onKey(e) {
    const typing = e.target.matches?.("input, select, textarea");
    const undo = (e.ctrlKey || e.metaKey) && !e.altKey && (e.key === "z" || e.key === "Z" || e.key === "y");
    if (undo && this.current === "rules" && !typing && !document.querySelector("dialog[open]")) {
      e.preventDefault();
      const redo = e.key === "y" || e.shiftKey;
      if (redo) this.views.rules.redo();
      else this.views.rules.undo();
      return;
    }
    if (typing || e.target === this.map.canvas || e.ctrlKey || e.metaKey || e.altKey) return;
    if (document.querySelector("dialog[open]")) return;
    this.views?.[this.current]?.key?.(e);
  }

  // What the server says this token may do (GET /whoami): the page shows only those controls.
  may(action) {
    return this.actions?.has(action) ?? false;
  }

  // Show a map; of two asked for in quick succession the later one stays, whichever arrives first.
  async showMap(hash) {
    this.wantMap = hash;
    if (!this.maps.has(hash)) this.maps.set(hash, await this.api.get(`/maps/${hash}`));
    if (this.wantMap === hash) this.map.setGrid(this.maps.get(hash));
  }

  onEvent(kind, body) {
    const safe = (p) => Promise.resolve(p).catch((err) => this.showError(describe(err)));
    if (kind === "session") safe(this.views.sessions.onEvent(body));
    else if (kind === "robot") this.views.robots.onEvent(body);
    else if (kind === "robot-status") this.views.robots.onStatus(body);
    else if (kind === "spec" && this.current === "rules") safe(this.views.rules.onSpec?.(body));
    else if (kind === "spec" && this.current === "sessions") this.views.sessions.onSpec(body);
    else if (kind === "hello") {
      this.conn.services(body.services);
      if (body.role && body.role !== this.role) this.checkRole(); // the gateway came back with another role for this token
    }
    else if (kind === "service") {
      const back = this.conn.services(body.services);
      if (back) this.catchUp(back); // the learner replayed its sessions: show what it has
    } else if (kind === "resync") this.catchUp("Connected again");
  }

  showError(text) {
    $("#error-text").textContent = text;
    $("#error").hidden = false;
  }

  clearError() {
    $("#error").hidden = true;
  }

  noticeText() {
    return $("#notice").hidden ? "" : $("#notice").textContent;
  }

  // A status line under the header (stays until the next view or the next notice).
  notice(text) {
    $("#notice").textContent = text;
    $("#notice").hidden = !text;
  }

  // Said to screen readers only (map actions and the like).
  announce(text) {
    $("#announce").textContent = text;
  }
}

window.prefleet = new App();
