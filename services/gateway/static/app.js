// The operator terminal: log in, then Map & rules, Sessions and Robots over one map.

import { Api, describe } from "./api.js";
import { MapView } from "./mapview.js";
import { RobotsView } from "./robots.js";
import { RulesView } from "./rules.js";
import { SessionsView } from "./sessions.js";

const $ = (sel) => document.querySelector(sel);

class App {
  constructor() {
    this.map = new MapView($("#map"));
    this.maps = new Map();
    this.current = null;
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
      tab.addEventListener("click", () => this.go(tab.dataset.view));
    }
    document.addEventListener("keydown", (e) => {
      if (e.target.matches("input, select, textarea")) return;
      this.views?.[this.current]?.key?.(e);
    });
    window.addEventListener("unhandledrejection", (e) => this.showError(describe(e.reason)));
    const saved = sessionStorage.getItem("prefleet-token");
    if (saved) this.login(saved);
  }

  async login(token) {
    if (!token) return this.showError("Enter a token.");
    const api = new Api(token);
    try {
      this.me = await api.get("/whoami");
    } catch (err) {
      sessionStorage.removeItem("prefleet-token");
      return this.showError(describe(err));
    }
    sessionStorage.setItem("prefleet-token", token);
    this.api = api;
    this.role = this.me.role;
    this.actions = new Set(this.me.actions);
    this.clearError();
    $("#who").textContent = `${this.me.name} (${this.role})`;
    document.body.dataset.role = this.role;
    $("#login").hidden = true;
    $("#main").hidden = false;
    this.views = {
      rules: new RulesView(this, $("#panel")),
      sessions: new SessionsView(this, $("#panel")),
      robots: new RobotsView(this, $("#panel")),
    };
    this.stopEvents = api.listen(
      (kind, body) => this.onEvent(kind, body),
      (state) => {
        $("#live").textContent = state === "live" ? "● live" : state === "refused" ? "● refused" : "● reconnecting";
        $("#live").dataset.state = state;
      },
    );
    this.map.resize();
    await this.go(this.role === "viewer" ? "robots" : this.role === "operator" ? "sessions" : "rules");
  }

  logout() {
    this.stopEvents?.();
    sessionStorage.removeItem("prefleet-token");
    location.reload();
  }

  async go(view) {
    this.current = view;
    for (const tab of document.querySelectorAll("nav [data-view]")) {
      tab.classList.toggle("active", tab.dataset.view === view);
    }
    try {
      await this.views[view].show();
    } catch (err) {
      this.showError(describe(err));
    }
  }

  // What the server says this token may do (GET /whoami): the page shows only those controls.
  may(action) {
    return this.actions?.has(action) ?? false;
  }

  async showMap(hash) {
    if (!this.maps.has(hash)) this.maps.set(hash, await this.api.get(`/maps/${hash}`));
    this.map.setGrid(this.maps.get(hash));
  }

  onEvent(kind, body) {
    const safe = (p) => Promise.resolve(p).catch((err) => this.showError(describe(err)));
    if (kind === "session") safe(this.views.sessions.onEvent(body));
    else if (kind === "robot") this.views.robots.onEvent(body);
    else if (kind === "spec" && this.current === "rules") {
      const v = this.views.rules;
      if (v.spec?.spec_id === body.spec_id && !v.dirty && body.version !== v.spec.version) safe(v.load(body.spec_id));
    } else if (kind === "resync") safe(this.views[this.current].show());
  }

  showError(text) {
    $("#error-text").textContent = text;
    $("#error").hidden = false;
  }

  clearError() {
    $("#error").hidden = true;
  }

  notice(text) {
    $("#notice").textContent = text;
  }
}

window.prefleet = new App();
