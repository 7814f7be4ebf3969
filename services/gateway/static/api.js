// The gateway's HTTP API, with errors turned into readable messages.

export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field;
  }
}

// The request never got an answer: the gateway is down or restarting, or the network is.
export class NetworkError extends Error {}

const PLAIN = {
  401: "Your token was not accepted. Log in again with a valid token.",
  403: "Your role may not do this.",
  409: "Someone changed this meanwhile.",
  422: "The server refused the input.",
  503: "A fleet service is not answering right now.",
};

// A sentence for a person. The server's message already names the field and what was expected,
// so it is shown as it is; only where the server says nothing useful does a plain sentence stand in.
export function describe(err) {
  if (err instanceof NetworkError)
    return "The gateway did not answer: the connection is lost, or it is restarting. Try again once the page says it is connected again; it then shows what the server has.";
  if (!(err instanceof ApiError)) return `Something went wrong in this page: ${err?.message || err}`;
  if (err.status === 401) return PLAIN[401];
  const head = PLAIN[err.status] || `The gateway answered ${err.status}.`;
  if (err.status === 503) return err.retryAfter ? `${head} Retry in ${err.retryAfter} s.` : head;
  if (!err.message) return head;
  // a message that starts with its field (a file name, "tasks[0].to") keeps the field's spelling
  const named = err.field && err.message.startsWith(err.field);
  const sentence = `${named ? err.message[0] : err.message[0].toUpperCase()}${err.message.slice(1)}.`;
  // an id that is taken is no edit by someone else: the server's sentence says it all
  return err.status === 409 && err.code !== "already_exists" ? `${head} ${sentence}` : sentence;
}

export class Api {
  // onDone() after every change the server accepted: an error banner about an earlier attempt is stale then.
  // onRefused() when the gateway refuses the token (401): it may have been replaced meanwhile.
  // onForbidden() when it refuses the token's role (403): the role may have changed meanwhile.
  constructor(token, onDone = null) {
    this.token = token;
    this.onDone = onDone;
    this.onRefused = null;
    this.onForbidden = null;
  }

  async request(method, path, body) {
    const headers = { Authorization: `Bearer ${this.token}` };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    let res;
    try {
      res = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    } catch (e) {
      throw new NetworkError(`network error (${e.message})`);
    }
    const text = await res.text();
    let doc = null;
    try {
      doc = text ? JSON.parse(text) : null;
    } catch {
      doc = null;
    }
    if (!res.ok) {
      if (res.status === 401) this.onRefused?.();
      if (res.status === 403) this.onForbidden?.();
      const e = (doc && doc.error) || {};
      const err = new ApiError(res.status, e.code || "http_error", e.message || text.slice(0, 200), e.field || null);
      err.retryAfter = res.headers.get("Retry-After");
      throw err;
    }
    if (method !== "GET") this.onDone?.();
    return doc;
  }

  get(path) {
    return this.request("GET", path);
  }

  post(path, body) {
    return this.request("POST", path, body ?? {});
  }

  put(path, body) {
    return this.request("PUT", path, body ?? {});
  }

  // A multipart upload with progress (fetch reports none): onProgress(fraction) while sending.
  upload(path, form, onProgress) {
    return new Promise((resolve, reject) => {
      const xhr = new XMLHttpRequest();
      xhr.open("POST", path);
      xhr.setRequestHeader("Authorization", `Bearer ${this.token}`);
      xhr.upload.addEventListener("progress", (e) => e.lengthComputable && onProgress?.(e.loaded / e.total));
      xhr.addEventListener("error", () => reject(new NetworkError("network error (the upload did not reach the gateway)")));
      xhr.addEventListener("load", () => {
        let doc = null;
        try {
          doc = xhr.responseText ? JSON.parse(xhr.responseText) : null;
        } catch {
          doc = null;
        }
        if (xhr.status >= 200 && xhr.status < 300) {
          this.onDone?.();
          return resolve(doc);
        }
        const e = (doc && doc.error) || {};
        if (xhr.status === 401) this.onRefused?.();
        if (xhr.status === 403) this.onForbidden?.();
        const err = new ApiError(xhr.status, e.code || "http_error", e.message || xhr.statusText, e.field || null);
        err.retryAfter = xhr.getResponseHeader("Retry-After");
        reject(err);
      });
      xhr.send(form);
    });
  }

  // Server-Sent Events read with fetch, so the token travels in the header, not the URL.
  // onEvent(kind, data) for each event; onState(state, retryInS). After a lost stream it
  // reconnects with a doubling pause (1 s up to 30 s, reset once a stream has lived 10 s) and
  // then sends a "resync" event, since notices may have been missed meanwhile.
  listen(onEvent, onState) {
    let stopped = false;
    const controller = new AbortController();
    const run = async () => {
      let pause = 1;
      let lost = false;
      while (!stopped) {
        const opened = Date.now();
        try {
          const res = await fetch("/events", {
            headers: { Authorization: `Bearer ${this.token}`, Accept: "text/event-stream" },
            signal: controller.signal,
          });
          if (!res.ok) throw new ApiError(res.status, "events", "the event stream was refused", null);
          onState("live");
          if (lost) onEvent("resync", { reason: "the event stream was reconnected" });
          const reader = res.body.getReader();
          const decoder = new TextDecoder();
          let buf = "";
          for (;;) {
            const { value, done } = await reader.read();
            if (done) break;
            buf += decoder.decode(value, { stream: true });
            let cut;
            while ((cut = buf.indexOf("\n\n")) >= 0) {
              const block = buf.slice(0, cut);
              buf = buf.slice(cut + 2);
              let kind = "message";
              const data = [];
              for (const line of block.split("\n")) {
                if (line.startsWith("event:")) kind = line.slice(6).trim();
                else if (line.startsWith("data:")) data.push(line.slice(5).trim());
              }
              if (data.length) onEvent(kind, JSON.parse(data.join("\n")));
            }
          }
        } catch (e) {
          if (stopped) return;
          if (e instanceof ApiError && e.status === 401) {
            onState("refused");
            return;
          }
        }
        if (stopped) return;
        lost = true;
        if (Date.now() - opened > 10_000) pause = 1;
        onState("reconnecting", pause);
        await new Promise((r) => setTimeout(r, pause * 1000));
        pause = Math.min(30, pause * 2);
      }
    };
    run();
    return () => {
      stopped = true;
      controller.abort();
    };
  }
}
