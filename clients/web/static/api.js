// The gateway's API as the page uses it: REST calls with the X-API-Key header, and the event
// stream of a job over a WebSocket that carries the key as a subprotocol (never in the URL).

const KEY_SLOT = "hyreach.apiKey";

export class ApiError extends Error {
  constructor(status, detail) {
    super(typeof detail === "string" ? detail : `HTTP ${status}`);
    this.status = status;
    this.detail = detail;
  }
}

export function storedKey() {
  return sessionStorage.getItem(KEY_SLOT);
}

export function storeKey(key) {
  if (key === null) sessionStorage.removeItem(KEY_SLOT);
  else sessionStorage.setItem(KEY_SLOT, key);
}

function base64url(text) {
  const bytes = new TextEncoder().encode(text);
  let bin = "";
  for (const b of bytes) bin += String.fromCharCode(b);
  return btoa(bin).replace(/\+/g, "-").replace(/\//g, "_").replace(/=+$/, "");
}

/** One REST call; resolves to the parsed JSON (or an ArrayBuffer/Blob when asked), rejects
 * with an ApiError holding the gateway's `detail`. */
export async function call(method, path, { body, as = "json", key = storedKey() } = {}) {
  const headers = { "X-API-Key": key ?? "" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const r = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : JSON.stringify(body),
    cache: "no-store",
  });
  if (!r.ok) {
    let detail = `HTTP ${r.status}`;
    try {
      detail = (await r.json()).detail ?? detail;
    } catch {
      /* not JSON: keep the status */
    }
    throw new ApiError(r.status, detail);
  }
  if (as === "blob") return r.blob();
  if (as === "buffer") return r.arrayBuffer();
  return r.json();
}

/** Follow job `id`'s events from `after` on: `onEvent(ev)` once per event, in order, none
 * twice; reconnects with `?after=` (the last seq seen) when the connection drops before the
 * final event. `onLink(text)` tells the connection's state. Returns `{close()}`. */
export function follow(id, after, onEvent, onLink, onRefused) {
  let last = after;
  let closed = false;
  let ws = null;
  let delay = 500;
  let ended = false;

  const open = () => {
    if (closed) return;
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const url = `${proto}//${location.host}/reach/${id}/events?after=${last}`;
    ws = new WebSocket(url, ["hyreach", `hyreach.key.${base64url(storedKey() ?? "")}`]);
    ws.onopen = () => {
      delay = 500;
      onLink("live");
    };
    ws.onmessage = (msg) => {
      const ev = JSON.parse(msg.data);
      if (ev.seq <= last) return;
      last = ev.seq;
      if (ev.type === "final") ended = true;
      onEvent(ev);
    };
    ws.onclose = (e) => {
      ws = null;
      if (closed) return;
      if (e.code === 1008 || e.code === 4404) {
        closed = true;
        onRefused(e.code === 1008 ? "the gateway refused the key" : `no job ${id}`);
        return;
      }
      if (ended || (e.code === 1000 && e.reason.startsWith("the job has ended"))) {
        closed = true;
        onLink("ended");
        return;
      }
      onLink(`reconnecting in ${(delay / 1000).toFixed(1)} s`);
      setTimeout(open, delay);
      delay = Math.min(delay * 2, 8000);
    };
  };
  open();
  return {
    close() {
      closed = true;
      if (ws) ws.close(1000);
    },
    get last() {
      return last;
    },
  };
}
