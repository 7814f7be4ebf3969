// Learning sessions: the list and the start form (startform.js), and one session at
// /ui/sessions/<id>: its query (query.js) or, once done, its result (result.js).

import { describe } from "./api.js";
import { askLeave, startCorrecting, unsentWork } from "./correct.js";
import { newerVersion } from "./proposals.js";
import { queryLayers, renderQuery } from "./query.js";
import { renderResult } from "./result.js";
import { renderList, showList } from "./startform.js";

// A constraint label is "<rule id>[/lane<k>]/<kind>"; the rule it belongs to is what the map highlights.
export const ruleOf = (label) => label.replace(/(\/lane\d+)?\/[a-z_]+$/, "");

export class SessionsView {
  constructor(app, panel) {
    this.app = app;
    this.panel = panel;
    this.canAnswer = app.may("session.answer");
    this.canStart = app.may("session.create");
    this.canAccept = app.may("session.accept");
    this.sessionId = null;
    this.listed = null;
    this.status = null;
    this.mode = "list";
    this.form = { spec: null, strategy: null, budget: 10, tasks: [] };
    this.busy = false;
    this.specCache = new Map();
  }

  title() {
    return this.sessionId ? `Session ${this.sessionId}` : "Sessions";
  }

  // A correction drawn and not sent, a proposal being edited: leaving asks (app.guard).
  get unsaved() {
    return unsentWork(this) !== null;
  }

  keeps = (next) => next.view === "sessions" && next.session === this.sessionId;
  askDiscard = () => askLeave(this);
  discard() {
    [this.fix, this.queryMode, this.editing, this.editForm] = [null, "compare", null, null];
  }

  async show(route = {}) {
    if (!route.session) {
      this.sessionId = null;
      return showList(this);
    }
    if (this.sessionId !== route.session) {
      this.accepted = null;
      this.preview = null;
      this.editing = this.editForm = null; // another session's proposal edit or correction
      this.fix = null;
      this.queryMode = "compare";
    }
    this.sessionId = route.session;
    const given = this.given?.session_id === route.session ? this.given : null;
    this.given = null;
    await this.present(given || (await this.app.api.get(`/sessions/${route.session}`)));
  }

  renderList() {
    renderList(this);
  }

  // The rules of a spec version, fetched once per version.
  async rulesOf(specId, version) {
    const key = `${specId}@${version}`;
    if (!this.specCache.has(key)) this.specCache.set(key, await this.app.api.get(`/specs/${specId}/versions/${version}`));
    return this.specCache.get(key);
  }

  // Show a session state the server sent (a reply or a push); a finished session shows its result.
  // Answer replies and push notices can overlap, and presenting a state waits for the server
  // (rules, map, report): a state older than one already asked for is dropped, and a
  // presentation overtaken by a newer one stops at its next wait instead of drawing stale data.
  async present(status) {
    const rank = 2 * status.iteration + (status.done ? 1 : 0);
    const newest = this.newest?.sid === status.session_id ? this.newest.rank : -1;
    if (rank < newest) return;
    const turn = (this.turn = (this.turn ?? 0) + 1);
    this.newest = { sid: status.session_id, rank };
    const stale = () => turn !== this.turn;
    const spec = await this.rulesOf(status.spec_id, status.spec_version);
    if (stale()) return;
    this.status = status;
    this.features = spec.geojson.features;
    await this.app.showMap(spec.map_hash);
    if (stale()) return;
    if (status.done || !status.pending) {
      this.mode = "result";
      const sid = status.session_id;
      const [report, revised] = await Promise.all([this.app.api.get(`/sessions/${sid}/report`), this.app.api.get(`/sessions/${sid}/revised-spec`)]);
      if (stale()) return;
      [this.report, this.revised] = [report, revised];
      await renderResult(this);
    } else {
      this.mode = "query";
      this.picked ??= "a";
      if (this.app.may("session.modify")) {
        const latest = (await this.app.api.get(`/specs/${status.spec_id}/versions`)).at(-1)?.version;
        if (stale()) return;
        this.latestVersion = latest;
      }
      renderQuery(this);
    }
    document.title = `Session ${status.session_id} — prefleet`;
  }

  // A push notice carries the session's new state: another answer, a new query, an acceptance.
  async onEvent(body) {
    if (body.session_id !== this.sessionId || this.app.current !== "sessions" || this.mode === "list") return;
    if (body.what === "accepted" && body.version) this.accepted = { version: body.version };
    if (this.status && body.iteration < this.status.iteration) return; // an older state, arrived late
    const v = body.view;
    const same = this.status && body.iteration === this.status.iteration && v?.spec_version === this.status.spec_version && JSON.stringify(v?.proposals) === JSON.stringify(this.status.proposals);
    if (this.mode === "query" && same && !body.done) return; // nothing new: another answer to this query's state
    if (this.mode === "result" && this.preview) return; // do not pull the preview away from under the manager
    this.app.notice(body.what === "answered" && body.done ? "The last query was answered." : "");
    await this.present(body.view);
  }

  onSpec(note) {
    newerVersion(this, note);
  }

  async answer(choice) {
    const q = this.status?.pending;
    if (!q || this.busy || !this.canAnswer) return;
    this.busy = true;
    this.panel.querySelectorAll(".answer").forEach((b) => (b.disabled = true));
    try {
      const next = await this.app.api.post(`/sessions/${this.sessionId}/answers`, { iteration: q.iteration, choice });
      this.app.notice(`Answer ${q.iteration} recorded.`);
      this.picked = "a";
      await this.present(next); // the reply carries the next query
    } catch (err) {
      this.app.showError(describe(err));
      this.panel.querySelectorAll(".answer").forEach((b) => (b.disabled = false));
    } finally {
      this.busy = false;
    }
  }

  rerender() {
    if (this.mode === "query" && this.status?.pending) renderQuery(this);
  }

  // The current page again (a query or a result), as it is.
  rerenderAny() {
    if (this.mode === "result") return renderResult(this);
    this.rerender();
  }

  layers() {
    if (this.mode === "query" && this.status?.pending) queryLayers(this);
  }

  strategyLabel(s) {
    return s.params.policy ? `${s.strategy} (${s.params.policy})` : s.strategy;
  }

  key(e) {
    if (this.mode !== "query" || !this.status?.pending) return;
    const k = e.key.toLowerCase();
    if (this.queryMode === "correct") {
      if (e.key === "Escape") this.app.map.tool?.key?.(e);
      else if (e.key === "Enter" && e.target === document.body) this.app.map.tool?.enter?.(e);
      return;
    }
    const single = !this.status.pending.b;
    if (k === "c" && this.canAnswer) {
      e.preventDefault();
      startCorrecting(this);
    } else if (single) {
      if (k === "f") this.answer("fine");
    } else if (k === "a" || k === "1") this.answer("a");
    else if (k === "b" || k === "2") this.answer("b");
    else if (k === "s" || k === "0" || k === "=") this.answer("same");
  }
}
