// Learning sessions: the list and the start form (startform.js), and one session at
// /ui/sessions/<id>: its query (query.js) or, once done, its result (result.js).

import { describe } from "./api.js";
import { askLeave, reconcileFix, startCorrecting, unsentWork } from "./correct.js";
import { markBusy, repeated } from "./dom.js";
import { elsewhere, queryKey, stateKey } from "./meanwhile.js";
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
    this.sessionId = null;
    this.listed = null;
    this.status = null;
    this.mode = "list";
    this.form = { spec: null, strategy: null, budget: 10, tasks: [] };
    // What of this page's is on its way (act): the queries whose answer (or correction) is,
    // as "<session>/<iteration>", and `changing` for any other change of the session. An answer's
    // push often comes before its reply and shows the next query: that one may be answered at
    // once, only the one answered not again.
    this.answering = new Set();
    this.changing = false;
    this.marked = null; // restores the buttons a drawing marked busy (markShown)
    this.specCache = new Map();
  }

  // What the token's role may do, asked when drawn: a role can change under the page (app.checkRole).
  get canAnswer() {
    return this.app.may("session.answer");
  }

  get canStart() {
    return this.app.may("session.create");
  }

  get canAccept() {
    return this.app.may("session.accept");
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
  // The state shown stays `status` until the new one is drawn: what is pressed meanwhile answers
  // the query on the screen, never the one not shown yet. `said` goes to the notice line with it.
  async present(status, said = null) {
    const rank = 2 * status.iteration + (status.done ? 1 : 0);
    const newest = this.newest?.sid === status.session_id ? this.newest.rank : -1;
    if (rank < newest) return;
    const turn = (this.turn = (this.turn ?? 0) + 1);
    this.newest = { sid: status.session_id, rank };
    const stale = () => turn !== this.turn || this.app.current !== "sessions"; // overtaken, or another view shown
    const spec = await this.rulesOf(status.spec_id, status.spec_version);
    if (stale()) return;
    await this.app.showMap(spec.map_hash);
    if (stale()) return;
    const result = status.done || !status.pending;
    let [report, revised, latest] = [this.report, this.revised, this.latestVersion];
    if (result) {
      const sid = status.session_id;
      [report, revised] = await Promise.all([this.app.api.get(`/sessions/${sid}/report`), this.app.api.get(`/sessions/${sid}/revised-spec`)]);
    } else if (this.app.may("session.modify")) {
      latest = (await this.app.api.get(`/specs/${status.spec_id}`)).version; // the latest alone, not the history
    }
    if (stale()) return;
    if (queryKey(status) !== queryKey(this.status)) this.picked = "a"; // a new query: nothing picked in it yet
    [this.status, this.features, this.report, this.revised, this.latestVersion] = [status, spec.geojson.features, report, revised, latest];
    this.mode = result ? "result" : "query";
    if (said !== null) this.app.notice(said); // before drawing: a correction it drops says more
    if (result) {
      reconcileFix(this); // a correction being drawn is not sent: say so
      await renderResult(this);
    } else renderQuery(this);
    document.title = `Session ${status.session_id} — prefleet`;
  }

  // A push notice carries the session's new state: another answer, a new query, an accept, a close.
  // What someone else did is said (the notice line is a status region: screen readers read it);
  // a change of this page's own, whose reply is on its way, is said by that reply.
  async onEvent(body) {
    if (body.session_id !== this.sessionId || this.app.current !== "sessions" || this.mode === "list") return;
    await this.follow(body);
    this.heard = { what: body.what, iteration: body.iteration, version: body.view?.spec_version }; // dealt with
  }

  async follow(body) {
    const shown = this.status?.session_id === body.session_id ? this.status : null; // not another session's, still shown
    if (shown && body.iteration < shown.iteration) return; // an older state, arrived late
    const v = body.view;
    const key = stateKey(v);
    if (key === stateKey(shown)) return; // nothing new: this page's own change, or one like it
    if (this.mode === "result" && this.preview) return; // do not pull the preview away from under the manager
    // on its way (a change, or the answer to the query this push is of), or its reply is being drawn
    const answer = body.what === "answered" || body.what === "corrected";
    const mine = this.changing || (answer && this.sending(body.iteration)) || key === this.replied;
    await this.present(v, mine || !shown ? null : elsewhere(shown, body));
  }

  onSpec(note) {
    newerVersion(this, note);
  }

  // Something of this page's on its way, for a test or a reader of the page.
  get busy() {
    return this.changing || this.answering.size > 0;
  }

  // Whether the answer (or correction) to query `iteration` of the session shown is on its way.
  sending(iteration) {
    return this.answering.has(`${this.sessionId}/${iteration}`);
  }

  // Whether the buttons shown wait: a change of the session is on its way, or the answer to the
  // query shown. A query shown since (by push, before that answer's reply) is answered at once.
  blocked() {
    const q = this.status?.pending;
    return this.changing || (q != null && this.sending(q.iteration));
  }

  // The buttons of what changes the session: while one request runs, the others wait.
  actions() {
    return [...this.panel.querySelectorAll("button.answer, #proposals button, #modify button, #accept-block button, #close-session")];
  }

  // After a drawing: its buttons wait while blocked (the drawing replaced the ones act marked),
  // and are freed when what they waited for is done (unmark).
  markShown() {
    this.marked = this.blocked() ? markBusy(this.actions()) : null;
  }

  unmark() {
    if (!this.marked || this.blocked()) return;
    const restore = this.marked;
    this.marked = null;
    restore();
  }

  // One change of the session at a time (a correction, a decision, a move to another version),
  // and one answer per query: presses while one is on its way are ignored, and the buttons say
  // so (markBusy). `iteration` names the query an answer or correction is of: only it waits for
  // the answer's reply, not the next query its push may show first. `work` resolves to the next
  // state, or null when it failed (it said why).
  async act(pressed, text, work, iteration = null) {
    if (this.blocked()) return null;
    const on = iteration === null ? null : `${this.sessionId}/${iteration}`;
    if (on) this.answering.add(on);
    else this.changing = true;
    const restore = markBusy(this.actions(), pressed, text);
    let next = null;
    try {
      next = await work();
      if (next?.session_id) this.replied = stateKey(next); // its push is no news from elsewhere
    } catch (err) {
      this.app.showError(describe(err));
    } finally {
      if (on) this.answering.delete(on);
      else this.changing = false;
      restore();
      this.unmark();
    }
    return next;
  }

  // Answer the query shown. `e` is the press: the second click of a double click, or a key held
  // down, would otherwise answer the next query as soon as it is shown.
  async answer(choice, e = null) {
    const q = this.status?.pending;
    if (!q || !this.canAnswer || this.blocked() || repeated(e)) return;
    const words = { a: "prefer A", b: "prefer B", same: "about the same", fine: "fine" }[choice];
    const pressed = e?.currentTarget instanceof HTMLButtonElement ? e.currentTarget : null;
    const next = await this.act(
      pressed,
      "Sending…",
      async () => {
        this.app.notice(`Sending the answer to iteration ${q.iteration} (${words}): the learner plans the next query…`);
        const reply = await this.app.api.post(`/sessions/${this.sessionId}/answers`, { iteration: q.iteration, choice });
        this.app.notice(`Answer to iteration ${q.iteration} recorded.`);
        return reply;
      },
      q.iteration,
    );
    if (!next) return this.app.notice(""); // not sent: the error says why
    await this.present(next); // the reply carries the next query
    if (this.status === next) this.focusTop(); // not when overtaken: the query shown since has the focus
  }

  // After a change of this page's own, the focus goes to what is asked now (the query, or the
  // result), so that the keyboard goes on from there and a screen reader reads it.
  focusTop() {
    this.panel.querySelector("#query-task, #result-title")?.focus({ preventScroll: true });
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

  // What the session learns on: its specification version, and a robot type's learned lattice.
  sessionLabel(s) {
    const on = `${this.strategyLabel(s)} on ${s.spec_id} v${s.spec_version}`;
    const type = s.params.robot_type;
    return type ? `${on}, planned on the learned control set of robot type ${type} (driving style v${s.params.style_version})` : on;
  }

  key(e) {
    if (this.mode !== "query" || !this.status?.pending || e.repeat) return;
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
      if (k === "f") this.answer("fine", e);
    } else if (k === "a" || k === "1") this.answer("a", e);
    else if (k === "b" || k === "2") this.answer("b", e);
    else if (k === "s" || k === "0" || k === "=") this.answer("same", e);
  }
}
