// Background style learning jobs in the Driving styles view: the gateway's unfinished jobs
// (GET /style-jobs, so a reload shows and follows them again) and the ones this page sent, each
// followed until it ends (GET /style-jobs/{id}?wait_s=…: the answer comes when it starts or
// ends). A lost gateway ends the following; the page catches up once it is back (show() calls
// load() again), and a job the restarted gateway no longer knows was forgotten with it: the page
// says so, and whether its style was stored before.

import { ApiError, NetworkError, describe } from "./api.js";
import { fill, h } from "./dom.js";

const WAIT_S = 30;
const unfinished = (job) => job.status === "queued" || job.status === "running";
const clock = (iso) => new Date(iso).toLocaleTimeString();

// What a job is doing, in a sentence (the notice of the page that sent it, the list's line).
export function jobLine(job) {
  const what = `Learning the style of ${job.robot_type} from ${job.drives} drive${job.drives === 1 ? "" : "s"}`;
  if (job.status === "queued") return `${what}: queued since ${clock(job.submitted_at)}, until a style learning slot is free (job ${job.job_id}).`;
  return `${what}: running since ${clock(job.started_at)}; a planner worker estimates the weights and picks the control set, a minute or more with the default neighbourhood (job ${job.job_id}).`;
}

export class StyleJobs {
  constructor(view) {
    this.view = view;
    this.jobs = new Map(); // job id -> the job as last seen: unfinished ones, and the ones this page sent
    this.mine = new Map(); // job id -> what the page that sent it does when it ends: {done(job), failed(error)}
    this.following = new Map(); // job id -> the promise of its end
    this.el = h("ul", { id: "style-jobs", "aria-live": "polite", hidden: true });
  }

  // The gateway's jobs now (each showing of the view): follow the unfinished ones.
  async load() {
    const listed = new Map((await this.view.app.api.get("/style-jobs")).map((j) => [j.job_id, j]));
    for (const job of [...this.jobs.values()]) if (unfinished(job) && !listed.has(job.job_id)) this.forgotten(job);
    for (const job of listed.values()) if (unfinished(job)) this.jobs.set(job.job_id, job);
    for (const job of this.jobs.values()) if (unfinished(job)) this.follow(job);
  }

  // A job this page sent: `outcome` says what to do once it has ended.
  sent(job, outcome) {
    this.mine.set(job.job_id, outcome);
    return this.follow(job);
  }

  // Resolves to the job once it has ended, or null when the gateway was lost meanwhile.
  follow(job) {
    if (!this.following.has(job.job_id)) {
      const end = this.watch(job).finally(() => this.following.delete(job.job_id));
      this.following.set(job.job_id, end);
    }
    return this.following.get(job.job_id);
  }

  async watch(job) {
    try {
      while (unfinished(job)) {
        this.set(job);
        job = await this.view.app.api.get(`/style-jobs/${job.job_id}?wait_s=${WAIT_S}&status=${job.status}`);
      }
    } catch (err) {
      if (err instanceof NetworkError || err.status === 503) return null; // the page catches up once it is back
      if (err.status === 404) await this.refresh(); // restarted meanwhile: load() says what became of it
      else this.view.app.showError(describe(err));
      return null;
    }
    this.set(job);
    try {
      await this.ended(job);
    } catch (err) {
      this.view.app.showError(describe(err));
    }
    return job;
  }

  refresh() {
    return this.view.show().catch((err) => this.view.app.showError(describe(err)));
  }

  set(job) {
    this.jobs.set(job.job_id, job);
    if (this.mine.has(job.job_id) && unfinished(job) && this.view.app.current === "styles") this.view.app.notice(jobLine(job));
    this.draw();
  }

  async ended(job) {
    this.jobs.delete(job.job_id);
    this.draw();
    const mine = this.mine.get(job.job_id);
    this.mine.delete(job.job_id);
    if (job.status === "failed") {
      const err = new ApiError(422, job.error.code, job.error.message, job.error.field);
      return mine ? mine.failed(err) : null;
    }
    await this.view.show(); // the new version in the table
    if (mine) await mine.done(job);
  }

  // The gateway no longer knows the job: it restarted (jobs live in its memory) before the job ended.
  forgotten(job) {
    this.jobs.delete(job.job_id);
    this.draw();
    const stored = this.view.styles.find((s) => s.robot_type === job.robot_type && s.created_at >= job.submitted_at);
    const then = `The gateway restarted while it learned the style of ${job.robot_type} (job ${job.job_id}) and forgot the job`;
    this.view.app.notice(
      stored ? `${then}; the style was stored before, as ${stored.robot_type} v${stored.version}.` : `${then}; no style was stored: learn it again.`,
    );
    this.mine.delete(job.job_id);
  }

  // The list under the styles table: one line per unfinished job.
  draw() {
    const open = [...this.jobs.values()].filter(unfinished);
    fill(this.el, open.map((j) => h("li", { "data-job": j.job_id, "data-status": j.status }, jobLine(j))));
    this.el.hidden = !open.length;
  }

  // Whether a robot type has a job unfinished (learning it again would be refused until it ends).
  busy(robotType) {
    return [...this.jobs.values()].find((j) => unfinished(j) && j.robot_type === robotType) || null;
  }
}
