// The operator's page: sign in, submit a reach, watch it live (stages, tip views with the
// detections, plans, waypoints, the 3-D view), stop it, and reopen past jobs.

import { ApiError, call, follow, storeKey, storedKey } from "/ui/api.js";

const $ = (id) => document.getElementById(id);
const TERMINAL = new Set(["DONE", "FAILED", "CANCELLED"]);
const STATE_MARK = { DONE: "\u2714", FAILED: "\u2716", CANCELLED: "\u25A0" }; // shapes, not colour alone
const PAGE = 10;

// What the tests and the curious read: window.hyreachPage
const page = (window.hyreachPage = { events: [], job: null, state: null, scene3d: null, views: 0 });
performance.mark("hyreach:module"); // the marks: where a replay's first paint spends its time

let stream = null;
let view3d = null; // made when there is a first scene to draw (WebGL is slow to start)
let view3dModule = null; // three.js and the viewer, loaded apart so the first paint need not wait

function loadViewer() {
  view3dModule ??= import("/ui/view3d.js");
  return view3dModule;
}

async function viewer() {
  const { View3D } = await loadViewer();
  if (!view3d) {
    $("view3d").replaceChildren(); // the placeholder
    view3d = new View3D($("view3d"));
    for (const box of $("layers").querySelectorAll("input[data-layer]")) view3d.setVisible(box.dataset.layer, box.checked);
    performance.mark("hyreach:webgl-ready");
  }
  return view3d;
}

async function drawScene(buf) {
  const { decodeScene } = await loadViewer();
  page.scene3d = (await viewer()).show(decodeScene(buf));
}

let historyOffset = 0;
let options = {}; // ReachOptions properties from the gateway's OpenAPI document

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("data-")) e.setAttribute(k, v);
    else e[k] = v;
  }
  for (const c of children) e.append(c);
  return e;
}

function show(id, on) {
  $(id).hidden = !on;
}

function fmt(x, digits = 2) {
  return typeof x === "number" ? x.toFixed(digits) : String(x ?? "-");
}

// ------------------------------------------------------------------------------ sign in
async function signIn(key) {
  try {
    await call("GET", "/workers", { key });
  } catch (e) {
    const why = e instanceof ApiError && e.status === 401 ? "The gateway refused this key (401): " : "Could not reach the gateway: ";
    $("signin-error").textContent = why + (e.detail ?? e.message);
    show("signin-error", true);
    return false;
  }
  storeKey(key);
  performance.mark("hyreach:signed-in");
  show("signin-error", false);
  await enterConsole().catch((e) => signOut(`The gateway did not answer: ${e.detail ?? e.message}`));
  return true;
}

function signOut(message) {
  storeKey(null);
  if (stream) stream.close();
  stream = null;
  show("console", false);
  show("signin", true);
  show("signout", false);
  $("link").textContent = "signed out";
  if (message) {
    $("signin-error").textContent = message;
    show("signin-error", true);
  }
}

async function enterConsole() {
  show("signin", false);
  show("console", true);
  show("signout", true);
  $("link").textContent = "signed in";
  const m = location.hash.match(/^#job=([0-9a-f]{32})$/);
  const loads = [m ? watch(m[1]) : null, loadOptions(), loadWorkers(), loadHistory()];
  await Promise.all(loads);
}

// ------------------------------------------------------------------------------ submit form
async function loadOptions() {
  const doc = await call("GET", "/openapi.json");
  options = doc.components.schemas.ReachOptions.properties;
  const host = $("option-fields");
  host.replaceChildren();
  for (const [name, spec] of Object.entries(options)) {
    if (name === "idempotency_key" || name === "score_object") continue;
    host.append(optionField(name, spec));
  }
}

function optionField(name, spec) {
  const id = `o-${name}`;
  const types = spec.anyOf ? spec.anyOf.map((s) => s.type) : [spec.type];
  const inner = spec.anyOf ? spec.anyOf.find((s) => s.type !== "null") : spec;
  let input;
  if (spec.enum || inner.enum) {
    input = el("select", { id, name });
    for (const v of spec.enum ?? inner.enum) input.append(el("option", { value: v, textContent: v, selected: v === spec.default }));
  } else if (types.includes("boolean") && types.includes("null")) {
    input = el("select", { id, name });
    for (const [v, t] of [["", "default (by arm)"], ["true", "on"], ["false", "off"]]) input.append(el("option", { value: v, textContent: t }));
  } else if (types.includes("boolean")) {
    input = el("input", { id, name, type: "checkbox", checked: !!spec.default });
  } else {
    const numeric = types.includes("integer") || types.includes("number");
    input = el("input", { id, name, type: numeric ? "number" : "text" });
    if (numeric) {
      input.step = types.includes("integer") ? "1" : "any";
      const b = inner ?? spec;
      if (b.minimum !== undefined) input.min = b.minimum;
      if (b.maximum !== undefined) input.max = b.maximum;
      if (b.exclusiveMinimum !== undefined) input.min = b.exclusiveMinimum;
    }
    input.value = spec.default ?? "";
    if (spec.default === null || spec.default === undefined) input.placeholder = "none";
  }
  input.dataset.kind = types.includes("integer") ? "int" : types.includes("number") ? "float" : types.includes("boolean") ? "bool" : "text";
  input.dataset.nullable = String(types.includes("null"));
  const label = el("label", { htmlFor: id, textContent: name.replace(/_/g, " ") });
  const hint = el("p", { class: "hint", textContent: spec.description ?? "" });
  return el("div", { class: "field" }, label, input, hint, el("p", { class: "field-error", "data-for": `options.${name}`, role: "alert" }));
}

function readForm() {
  const body = { goal: $("f-goal").value, arm_id: $("f-arm_id").value || "arm0" };
  if ($("f-scene").value) body.scene = $("f-scene").value;
  const seed = $("f-seed").value;
  if (seed !== "") body.seed = Number(seed);
  const opts = {};
  for (const input of $("option-fields").querySelectorAll("input, select")) {
    const { kind, nullable } = input.dataset;
    let v;
    if (input.type === "checkbox") v = input.checked;
    else if (input.value === "" && nullable === "true") v = null;
    else if (kind === "bool") v = input.value === "true";
    else if (kind === "int" || kind === "float") v = input.value === "" ? undefined : Number(input.value);
    else v = input.value;
    if (v !== undefined) opts[input.name] = v;
  }
  body.options = opts;
  return body;
}

function clearFieldErrors() {
  for (const p of document.querySelectorAll(".field-error")) p.textContent = "";
  show("submit-error", false);
}

function showFieldErrors(detail) {
  const general = [];
  for (const e of detail) {
    const loc = (e.loc ?? []).filter((x) => x !== "body");
    const slot = document.querySelector(`.field-error[data-for="${loc.join(".")}"]`);
    if (slot) {
      slot.textContent = e.msg;
      slot.closest("details")?.setAttribute("open", "");
    } else general.push(`${loc.join(".") || "body"}: ${e.msg}`);
  }
  if (general.length) {
    $("submit-error").textContent = general.join("; ");
    show("submit-error", true);
  }
}

async function submit(ev) {
  ev.preventDefault();
  clearFieldErrors();
  $("submit").disabled = true;
  try {
    const job = await call("POST", "/reach", { body: readForm() });
    await watch(job.id);
    loadHistory();
  } catch (e) {
    if (e instanceof ApiError && e.status === 422 && Array.isArray(e.detail)) showFieldErrors(e.detail);
    else if (e instanceof ApiError && e.status === 401) signOut("The gateway no longer accepts this key (401).");
    else {
      $("submit-error").textContent = `Refused (${e.status ?? "network"}): ${e.detail ?? e.message}`;
      show("submit-error", true);
    }
  } finally {
    $("submit").disabled = false;
  }
}

// ------------------------------------------------------------------------------ one job
const views = new Map(); // view index -> {canvas, bitmap, boxes}
const deferred = []; // a replay's image loads, started once its first paint is done

function resetJob(job) {
  page.events = [];
  page.job = job.id;
  page.state = job.state;
  page.views = 0;
  page.scene3d = null;
  page.replayPaintedMs = undefined;
  page.final = null;
  page.replayScene = null;
  deferred.length = 0;
  views.clear();
  for (const id of ["timeline", "views", "pictures", "plans", "events"]) $(id).replaceChildren();
  $("detection").replaceChildren();
  $("event-count").textContent = "0";
  $("waypoints").value = 0;
  $("waypoints").max = 1;
  $("waypoints-text").textContent = "";
  show("result", false);
  $("job-title").textContent = `Reach ${job.id.slice(0, 8)}`;
  const r = job.request;
  $("job-goal").textContent = `\u201c${r.goal}\u201d on ${r.arm_id}${r.scene ? ` in ${r.scene} (seed ${r.seed})` : ""}, ${r.options.method}, tau ${r.options.tau}`;
  setBadge(job.state); // the timeline fills from the replayed state events
  view3d?.clear();
  show("job-card", true);
}

let generation = 0; // which watch() is current: the answers of an older one are dropped

async function watch(id) {
  if (stream) stream.close();
  const mine = ++generation;
  let job;
  let names;
  try {
    [job, names] = await Promise.all([call("GET", `/reach/${id}`), call("GET", `/reach/${id}/artifacts`)]);
  } catch (e) {
    $("submit-error").textContent = `Cannot open job ${id}: ${e.detail ?? e.message}`;
    show("submit-error", true);
    return;
  }
  if (mine !== generation) return;
  history.replaceState(null, "", `#job=${id}`);
  performance.mark("hyreach:job");
  resetJob(job);
  const replay = TERMINAL.has(job.state);
  // a finished job's last 3-D view is already stored: fetch it while the events replay
  page.replayScene = replay && names.includes("scene3d.bin") ? call("GET", `/reach/${id}/artifacts/scene3d.bin`, { as: "buffer" }) : null;
  page.replayScene?.catch(() => null); // (its error is shown where it is awaited)
  if (page.replayScene) viewer(); // three.js and WebGL start while the events come in
  const t0 = performance.now();
  stream = follow(
    id,
    0,
    (ev) => mine === generation && onEvent(ev, replay, t0),
    (text) => ($("link").textContent = `events: ${text}`),
    (why) => (why.includes("key") ? signOut(`The event stream refused the key: ${why}.`) : ($("link").textContent = why)),
  );
}

function setBadge(state) {
  page.state = state;
  const p = $("job-state");
  p.dataset.state = state;
  p.textContent = `${STATE_MARK[state] ?? "\u25B6"} ${state}`;
}

/** A `state` event: the badge, and the timeline (the stage before it gets its duration). */
function setState(state, time) {
  setBadge(state);
  const items = $("timeline").children;
  const last = items[items.length - 1];
  if (last && last.dataset.state === state) return;
  if (last && !last.dataset.end) {
    last.dataset.end = String(time);
    last.querySelector(".dur").textContent = `${fmt(time - Number(last.dataset.start), 1)} s`;
    last.classList.remove("current");
  }
  const terminal = TERMINAL.has(state);
  const li = el("li", { class: terminal ? `terminal ${state.toLowerCase()}` : "current", "data-state": state, "data-start": String(time) });
  li.append(el("span", { class: "name", textContent: `${STATE_MARK[state] ?? ""} ${state}`.trim() }), el("span", { class: "dur", textContent: terminal ? "" : "running" }));
  if (terminal) li.dataset.end = String(time);
  $("timeline").append(li);
}

function onEvent(ev, replay, t0) {
  page.events.push({ seq: ev.seq, type: ev.type });
  $("event-count").textContent = String(page.events.length);
  $("events").append(el("li", { "data-seq": String(ev.seq), textContent: `#${ev.seq} ${ev.type} ${summary(ev)}` }));
  const d = ev.data;
  switch (ev.type) {
    case "state":
      setState(d.state, ev.time);
      if (!replay) loadHistory(); // the list shows the job's state as it goes
      if (d.state === "EXPLORING" && d.round) addNote("plans", `exploration round ${d.round}`);
      break;
    case "view":
      addView(d.index, d.artifact, replay);
      break;
    case "detection":
      showDetection(d);
      break;
    case "look_again":
      addNote("plans", `look again, round ${d.round}: ${d.reason}`);
      break;
    case "plan_failed":
      addNote("plans", `attempt ${d.attempt} (${d.candidates}): no plan, ${d.reason}`, "bad");
      break;
    case "plan":
      addNote("plans", `attempt ${d.attempt} (${d.candidates}): plan, ${d.waypoints} waypoints, cost ${fmt(d.cost)}, soft contacts ${d.soft_hits_max}${d.within_controller_range ? "" : ", outside the controller's range"}`, "good");
      break;
    case "correcting":
      addNote("plans", `correction round ${d.round}: ${d.why}`);
      break;
    case "correction_failed":
      addNote("plans", `correction round ${d.round} failed: ${d.reason}`, "bad");
      break;
    case "waypoint":
      $("waypoints").max = d.of;
      $("waypoints").value = d.index + 1;
      $("waypoints-text").textContent = `${d.index + 1} of ${d.of}${d.position_error_m != null ? `, tip ${fmt(100 * d.position_error_m, 1)} cm off` : ""}`;
      break;
    case "artifact":
      if (d.name === "scene3d.bin") {
        if (!replay) loadScene(d.artifact); // a replay draws the stored one once, at the end
      }
      else if (!d.name.startsWith("view_")) {
        if (replay) deferred.push(() => addPicture(d.name, d.artifact));
        else addPicture(d.name, d.artifact);
      }
      break;
    case "final_check":
      addNote("plans", `final check: ${d.reached ? "reached" : "not reached"}${d.reason ? `, ${d.reason}` : ""}`, d.reached ? "good" : "bad");
      break;
    case "final":
      showResult(d, ev.time);
      performance.mark("hyreach:final");
      if (replay) paintedAfterReplay(t0);
      else loadHistory();
      break;
    default:
      break;
  }
}

function summary(ev) {
  const d = ev.data;
  switch (ev.type) {
    case "state":
      return d.state + (d.reason ? `: ${d.reason}` : "");
    case "view":
      return `view ${d.index}`;
    case "detection":
      return d.found ? `found ${d.label}` : "not found";
    case "artifact":
      return d.name;
    case "final":
      return `${d.state} ${d.reason ?? ""}`;
    case "plan_failed":
      return d.reason;
    default:
      return "";
  }
}

function addNote(list, text, kind = "") {
  $(list).append(el("li", { class: kind, textContent: `${kind === "good" ? "\u2714 " : kind === "bad" ? "\u2716 " : ""}${text}` }));
}

async function addView(index, url, replay = false) {
  const canvas = el("canvas", { class: "view", title: `view ${index}` });
  canvas.setAttribute("aria-label", `tip-camera view ${index}`);
  const item = { canvas, bitmap: null, boxes: [] };
  views.set(index, item);
  $("views").append(el("figure", {}, canvas, el("figcaption", { textContent: `view ${index}` })));
  if (replay) {
    deferred.push(() => loadView(item, index, url));
    return;
  }
  await loadView(item, index, url);
}

async function loadView(item, index, url) {
  const { canvas } = item;
  try {
    const blob = await call("GET", url, { as: "blob" });
    item.bitmap = await createImageBitmap(blob);
    canvas.width = item.bitmap.width;
    canvas.height = item.bitmap.height;
    drawView(item);
    page.views += 1;
  } catch (e) {
    canvas.replaceWith(el("p", { class: "error", textContent: `view ${index}: ${e.detail ?? e.message}` }));
  }
}

function drawView(item) {
  if (!item.bitmap) return;
  const g = item.canvas.getContext("2d");
  g.drawImage(item.bitmap, 0, 0);
  g.lineWidth = Math.max(2, item.canvas.width / 160);
  g.font = `${Math.max(11, item.canvas.width / 22)}px sans-serif`;
  for (const b of item.boxes) {
    const [x0, y0, x1, y1] = b.box;
    g.strokeStyle = b.best ? "#ffeb3b" : "#00e5ff";
    g.setLineDash(b.best ? [] : [6, 4]);
    g.strokeRect(x0, y0, x1 - x0, y1 - y0);
    const text = `${b.label} ${b.score.toFixed(2)}`;
    g.fillStyle = "rgba(0,0,0,0.65)";
    g.fillRect(x0, Math.max(0, y0 - 16), g.measureText(text).width + 6, 16);
    g.fillStyle = "#fff";
    g.fillText(text, x0 + 3, Math.max(12, y0 - 4));
  }
}

function showDetection(d) {
  const host = $("detection");
  host.replaceChildren();
  if (!d.found) {
    host.append(el("p", { textContent: "\u2716 the goal is not in these views" }));
  } else {
    const t = d.target;
    host.append(el("p", { textContent: `\u2714 ${d.label}${t ? ` at (${t.position.map((x) => fmt(x, 3)).join(", ")}) m, radius ${fmt(100 * t.radius, 1)} cm, from ${t.n_views} views` : ""}` }));
    if (d.runner_up) host.append(el("p", { textContent: `runner-up ${d.runner_up.label}, margin ${fmt(d.margin)}${d.ambiguous ? " (ambiguous)" : ""}` }));
    host.append(el("p", { textContent: `${d.candidates} stand-off and ${d.touch} touch approaches` }));
  }
  // the candidates by label: how many views saw each, its best score and where
  const byLabel = new Map();
  for (const x of d.detections) {
    const g = byLabel.get(x.label) ?? { n: 0, best: 0, views: [] };
    g.n += 1;
    g.best = Math.max(g.best, x.score);
    g.views.push(x.view);
    byLabel.set(x.label, g);
  }
  const list = el("ul", { class: "list" });
  for (const [label, g] of [...byLabel].sort((a, b) => b[1].best - a[1].best)) {
    list.append(el("li", { textContent: `${label}: best ${g.best.toFixed(2)}, in ${g.n} view(s) (${g.views.slice(0, 8).join(", ")}${g.views.length > 8 ? ", ..." : ""})` }));
  }
  host.append(list);
  const best = Math.max(0, ...d.detections.map((x) => x.score));
  for (const item of views.values()) item.boxes = [];
  for (const x of d.detections) {
    const item = views.get(x.view);
    if (item) item.boxes.push({ ...x, best: x.score === best });
  }
  for (const item of views.values()) drawView(item);
}

async function addPicture(name, url) {
  try {
    const blob = await call("GET", url, { as: "blob" });
    const img = el("img", { src: URL.createObjectURL(blob), alt: name });
    const old = $("pictures").querySelector(`[data-name="${name}"]`);
    const fig = el("figure", { "data-name": name }, img, el("figcaption", { textContent: name }));
    if (old) old.replaceWith(fig);
    else $("pictures").append(fig);
  } catch {
    /* a picture that went away is not worth an error */
  }
}

// the newest scene3d.bin only: a replay announces each stage's at once, and only the last one
// is worth fetching and drawing
let sceneWanted = null;
let sceneFetch = Promise.resolve();
function loadScene(url) {
  sceneWanted = url;
  sceneFetch = sceneFetch.then(async () => {
    if (sceneWanted === null) return;
    const want = sceneWanted;
    sceneWanted = null;
    try {
      const buf = await call("GET", want, { as: "buffer" });
      performance.mark("hyreach:scene-fetched");
      await drawScene(buf);
      performance.mark("hyreach:scene-drawn");
    } catch (e) {
      $("view3d-legend").textContent = `3-D view: ${e.detail ?? e.message}`;
    }
  });
  return sceneFetch;
}

function showResult(d, time) {
  setState(d.state, time);
  page.final = d;
  const r = d.result;
  const box = $("result");
  box.replaceChildren();
  box.dataset.state = d.state;
  box.append(el("p", { class: "verdict", textContent: `${STATE_MARK[d.state]} ${d.state}${d.reason ? `: ${d.reason}` : ""}` }));
  if (r) {
    const rows = [
      ["tip to the plan's end", r.tip_error_m != null ? `${fmt(100 * r.tip_error_m, 2)} cm` : "-"],
      ["tip to the perceived target", r.target_distance_m != null ? `${fmt(100 * r.target_distance_m, 2)} cm` : "-"],
      ["views", r.views],
      ["waypoints", r.waypoints],
      ["total time", r.timings_s?.total != null ? `${fmt(r.timings_s.total, 1)} s` : "-"],
    ];
    if (r.trans_err_cm != null) rows.push(["truth: tip to goal surface", `${fmt(r.trans_err_cm, 2)} cm`]);
    const table = el("table", { class: "small" });
    for (const [k, v] of rows.filter(([, v]) => v !== "-")) table.append(el("tr", {}, el("th", { textContent: k }), el("td", { textContent: String(v) })));
    box.append(table);
    if (r.profile_s && Object.keys(r.profile_s).length) box.append(profileTable(r.timings_s, r.profile_s));
  }
  show("result", true);
}

// resolves once the frame with the DOM as it is now has been painted
const afterPaint = () => new Promise((done) => requestAnimationFrame(() => setTimeout(done, 0)));

/** A replay's two times (ms since navigation start): `replayFirstPaintMs`, the frame with the
 * timeline, the events and the result on screen; `replayPaintedMs`, the frame after the 3-D
 * view was drawn too. Then the tip views load. */
/** Where the reach's time went: each section, its total and its parts, largest first. */
function profileTable(timings, profile) {
  const details = el("details", { class: "profile" }, el("summary", { textContent: "Where the time went" }));
  const table = el("table", { class: "small" });
  table.append(el("tr", {}, el("th", { textContent: "section" }), el("th", { textContent: "s" }), el("th", { textContent: "parts (s)" })));
  for (const [name, total] of Object.entries(timings).sort((a, b) => b[1] - a[1])) {
    if (name === "total") continue;
    const parts = Object.entries(profile[name] ?? {})
      .filter(([, v]) => v >= 0.05)
      .sort((a, b) => b[1] - a[1])
      .map(([k, v]) => `${k} ${fmt(v, 2)}`)
      .join(", ");
    table.append(el("tr", {}, el("td", { textContent: name }), el("td", { textContent: fmt(total, 2) }), el("td", { textContent: parts })));
  }
  details.append(table);
  return details;
}

async function paintedAfterReplay(t0) {
  const mine = generation;
  await afterPaint();
  if (mine !== generation) return;
  performance.mark("hyreach:first-paint");
  page.replayFirstPaintMs = performance.now();
  if (page.replayScene) {
    try {
      const buf = await page.replayScene;
      if (mine !== generation) return;
      await drawScene(buf);
      performance.mark("hyreach:scene-drawn");
    } catch (e) {
      $("view3d-legend").textContent = `3-D view: ${e.detail ?? e.message}`;
    }
  }
  await afterPaint();
  if (mine !== generation) return;
  performance.mark("hyreach:painted");
  page.replayPaintedMs = performance.now();
  page.replayMs = performance.now() - t0;
  for (const load of deferred.splice(0)) load(); // the tip views, now the rest is on screen
}

// ------------------------------------------------------------------------------ stop
async function stop() {
  const out = $("stop-outcome");
  if (!storedKey()) {
    out.textContent = "Sign in first: stopping needs the key.";
    show("stop-outcome", true);
    return;
  }
  const arm = page.job ? null : $("f-arm_id").value || "arm0";
  const parts = [];
  let armId = arm;
  try {
    if (page.job) {
      const job = await call("DELETE", `/reach/${page.job}`);
      armId = job.request.arm_id;
      parts.push(`job ${job.id.slice(0, 8)} is ${job.state}`);
    }
  } catch (e) {
    parts.push(`cancel refused: ${e.detail ?? e.message}`);
  }
  try {
    const r = await call("POST", `/arms/${armId}/stop`);
    parts.push(`${r.arm_id} ${r.arm_stopped ? "halted" : "not halted"}, ${r.control_workers_stopped} control worker(s) stopped`);
  } catch (e) {
    parts.push(`arm ${armId}: ${e.detail ?? e.message}`);
  }
  out.textContent = `\u25A0 Stop: ${parts.join("; ")}.`;
  show("stop-outcome", true);
}

// ------------------------------------------------------------------------------ history
let historyRequest = 0; // the latest history request: an older one's late reply is dropped

async function loadHistory() {
  const mine = ++historyRequest;
  const state = $("h-state").value;
  const q = `/reach?offset=${historyOffset}&limit=${PAGE}${state ? `&state=${state}` : ""}`;
  let pageData;
  try {
    pageData = await call("GET", q);
  } catch (e) {
    if (mine === historyRequest) $("h-page").textContent = e.detail ?? e.message;
    return;
  }
  if (mine !== historyRequest) return; // a newer request (another filter or page) owns the list
  const body = $("history").querySelector("tbody");
  body.replaceChildren();
  for (const j of pageData.items) {
    const open = el("button", { type: "button", class: "quiet", textContent: "Open" });
    open.addEventListener("click", () => watch(j.id));
    body.append(
      el(
        "tr",
        { "data-job": j.id },
        el("td", { textContent: new Date(j.created * 1000).toLocaleTimeString() }),
        el("td", { textContent: j.request.goal }),
        el("td", { textContent: j.request.scene ?? "-" }),
        el("td", { textContent: `${STATE_MARK[j.state] ?? "\u25B6"} ${j.state}` }),
        el("td", {}, open),
      ),
    );
  }
  const end = Math.min(pageData.total, historyOffset + pageData.items.length);
  $("h-page").textContent = pageData.total ? `${historyOffset + 1}-${end} of ${pageData.total}` : "no jobs";
  $("h-prev").disabled = historyOffset === 0;
  $("h-next").disabled = end >= pageData.total;
}

async function loadWorkers() {
  let reply;
  try {
    reply = await call("GET", "/workers");
  } catch {
    return;
  }
  const list = $("workers");
  list.replaceChildren();
  const arms = $("f-arm_id");
  const chosen = arms.value;
  arms.replaceChildren();
  for (const [kind, ids] of Object.entries(reply.workers)) {
    list.append(el("li", { textContent: `${kind}: ${ids.length ? ids.map((i) => `${i} (live)`).join(", ") : "none live \u26A0"}` }));
  }
  for (const id of reply.workers.arm?.length ? reply.workers.arm : ["arm0"]) arms.append(el("option", { value: id, textContent: id, selected: id === chosen }));
}

// ------------------------------------------------------------------------------ wiring
function wire() {
  $("signin-form").addEventListener("submit", (e) => {
    e.preventDefault();
    signIn($("key").value);
  });
  $("signout").addEventListener("click", () => signOut());
  $("reach-form").addEventListener("submit", submit);
  $("stop").addEventListener("click", stop);
  $("h-state").addEventListener("change", () => {
    historyOffset = 0;
    loadHistory();
  });
  $("h-refresh").addEventListener("click", loadHistory);
  $("h-prev").addEventListener("click", () => {
    historyOffset = Math.max(0, historyOffset - PAGE);
    loadHistory();
  });
  $("h-next").addEventListener("click", () => {
    historyOffset += PAGE;
    loadHistory();
  });
  for (const box of $("layers").querySelectorAll("input[data-layer]")) {
    box.addEventListener("change", () => view3d?.setVisible(box.dataset.layer, box.checked));
  }
  setInterval(() => {
    if (storedKey() && !$("console").hidden) loadWorkers();
  }, 5000);
}

wire();
if (storedKey()) {
  // checked by the console's first calls: a refused key signs out with the reason
  performance.mark("hyreach:signed-in");
  enterConsole().catch((e) => signOut(e.status === 401 ? "The stored key was refused; sign in again." : `The gateway did not answer: ${e.detail ?? e.message}`));
}
