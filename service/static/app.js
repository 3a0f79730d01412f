// flowsentry dashboard: plain JS, no build step. Talks to the service's REST API and the
// per-stream WebSocket; the video is the MJPEG preview, the boxes are drawn here.
"use strict";

const COLORS = { moving: "#00c800", estimated: "#ffa500", zone: "#3b82f6", line: "#e040fb" };
const STALE_MS = 2000;      // no frame for this long: the picture is shown as not live
const CHART_SPAN_MS = 60000;

const $ = (id) => document.getElementById(id);
const state = {
  key: localStorage.getItem("flowsentry.key") || "",
  streams: [],
  selected: null,
  ws: null,
  wsFor: null,
  streamState: "",
  detail: "",
  lastFrame: null,
  lastFrameAt: 0,
  history: [],            // [t, tracks, latency_ms]
  shapes: "",             // the selected stream's zones and lines as last rendered
  drawing: null,          // {kind: "zone"|"line", points: [[x, y] relative]} while drawing
  events: new Map(),      // event id -> {ended, url}: the pictures already fetched
};
// Read by the browser tests; also handy from the console.
window.flowsentry = {
  overlay: { frame_index: -1, tracks: 0, drawn: 0, labels: [] },
  events: { listed: 0, pictures: 0 },
  nuisance: { pictures: 0 },
  state,
};

function notice(text) {
  const n = $("notice");
  n.hidden = !text;
  n.textContent = text || "";
}

// A WebSocket or an <img> cannot send the Authorization header: they get a single-use
// ticket (POST /v1/ws-ticket) in their URL, so that the key itself never appears in one.
async function withTicket(path) {
  if (!state.key) return path;
  const r = await api("/v1/ws-ticket", { method: "POST" });
  const t = (await r.json()).ticket;
  return path + (path.includes("?") ? "&" : "?") + "ticket=" + encodeURIComponent(t);
}

async function api(path, options = {}) {
  const headers = Object.assign({}, options.headers || {});
  if (state.key) headers["Authorization"] = "Bearer " + state.key;
  const r = await fetch(path, Object.assign({}, options, { headers }));
  if (r.status === 401) {
    notice(state.key ? "Wrong API key: the service refused it." :
      "This service requires an API key: enter it above.");
    throw new Error("unauthorized");
  }
  if (r.status === 429 && r.headers.get("Retry-After")) {
    // Too many failed authentications from this address (service/lockout.py).
    notice("Too many wrong API keys from this address: try again in " +
      r.headers.get("Retry-After") + " s.");
    throw new Error("locked out");
  }
  return r;
}

function errorText(body) {
  if (!body || body.detail === undefined) return "request failed";
  if (typeof body.detail === "string") return body.detail;
  return body.detail.map((d) => (d.loc ? d.loc.slice(1).join(".") + ": " : "") + d.msg).join("; ");
}

// --- streams table ------------------------------------------------------------------

async function refresh() {
  let r;
  try {
    r = await api("/v1/streams");
  } catch (e) {
    return;
  }
  if (!r.ok) return;
  notice("");
  state.streams = (await r.json()).streams;
  renderRows();
  const ids = state.streams.map((s) => s.id);
  const wanted = location.hash.slice(1);
  if (wanted && ids.includes(wanted) && wanted !== state.selected) select(wanted);
  else if (!state.selected && ids.length) select(ids[0]);
  else if (state.selected && !ids.includes(state.selected)) select(ids[0] || null);
  const s = state.streams.find((x) => x.id === state.selected);
  const shapes = JSON.stringify(s ? [s.id, s.zones, s.lines] : null);
  if (shapes !== state.shapes) { state.shapes = shapes; renderShapes(); draw(); }
  if (s) {
    const c = s.counters;
    $("live-stats").textContent =
      `fps in ${c.fps_in.toFixed(1)} / out ${c.fps_out.toFixed(1)} · dropped ${c.frames_dropped}` +
      ` · decode ${c.decode_ms.toFixed(1)} ms · track ${c.track_ms.toFixed(1)} ms` +
      ` · subscribers ${c.subscribers}`;
  }
}

// The MQTT bridge's state (GET /readyz, which needs no key), shown only when it is on.
async function refreshMqtt() {
  let body;
  try { body = await (await fetch("/readyz")).json(); } catch (e) { return; }
  const b = $("mqtt"), m = body.mqtt;
  b.hidden = !m;
  if (!m) return;
  b.className = "badge " + (m.connected ? "running" : "reconnecting");
  b.textContent = m.connected ? "MQTT connected" : "MQTT disconnected, reconnecting";
  if (m.dropped) b.textContent += ` · ${m.dropped} dropped`;
}

function cell(text, cls) {
  const td = document.createElement("td");
  td.textContent = text;
  if (cls) td.className = cls;
  return td;
}

function renderRows() {
  const body = $("stream-rows");
  body.replaceChildren();
  for (const s of state.streams) {
    const c = s.counters;
    const tr = document.createElement("tr");
    tr.dataset.id = s.id;
    if (s.id === state.selected) tr.className = "selected";
    tr.append(cell(s.name));
    const st = cell("");
    const badge = document.createElement("span");
    badge.className = "badge " + s.state;
    badge.textContent = s.state;
    st.append(badge);
    tr.append(st);
    tr.append(cell(`${c.fps_in.toFixed(1)} / ${c.fps_out.toFixed(1)}`));
    tr.append(cell(String(c.frames_dropped)));
    tr.append(cell(`${c.latency_ms.toFixed(1)} ms`));
    tr.append(cell(String(c.tracks)));
    const act = cell("");
    const del = document.createElement("button");
    del.textContent = "✕";
    del.title = `Delete ${s.name}`;
    del.className = "delete";
    del.onclick = (ev) => { ev.stopPropagation(); remove(s); };
    act.append(del);
    tr.append(act);
    tr.title = "Show this stream";
    tr.onclick = () => { location.hash = s.id; select(s.id); };
    body.append(tr);
    if (s.detail) {
      const dr = document.createElement("tr");
      dr.dataset.detailFor = s.id;
      const td = cell(s.detail, "detail");
      td.colSpan = 7;
      dr.append(td);
      body.append(dr);
    }
  }
}

async function remove(s) {
  if (!confirm(`Delete stream "${s.name}"?`)) return;
  try {
    await api(`/v1/streams/${s.id}`, { method: "DELETE" });
  } catch (e) {
    return;
  }
  if (state.selected === s.id) select(null);
  refresh();
}

$("add-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const f = ev.target;
  const body = { url: f.url.value.trim(), loop: f.loop.checked };
  if (f.name.value.trim()) body.name = f.name.value.trim();
  const tracker = {};
  for (const k of ["distance_threshold_px", "window_frames", "estimation_frames", "max_corners"]) {
    if (f[k].value !== "") tracker[k] = Number(f[k].value);
  }
  if (Object.keys(tracker).length) body.tracker = tracker;
  const err = $("add-error");
  let r;
  try {
    r = await api("/v1/streams", {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body),
    });
  } catch (e) {
    return;
  }
  if (!r.ok) {
    err.hidden = false;
    err.textContent = errorText(await r.json().catch(() => null));
    return;
  }
  err.hidden = true;
  const s = await r.json();
  f.reset();
  location.hash = s.id;
  await refresh();
  select(s.id);
});

$("key-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  state.key = $("api-key").value.trim();
  localStorage.setItem("flowsentry.key", state.key);
  state.wsFor = null;  // reconnect with the new key
  if (state.selected) select(state.selected, true);
  refresh();
});

// --- live view ----------------------------------------------------------------------

async function select(id, force = false) {
  if (id === state.selected && !force) return;
  state.selected = id;
  state.lastFrame = null;
  state.lastFrameAt = 0;
  state.history = [];
  window.flowsentry.overlay = { frame_index: -1, tracks: 0, drawn: 0, labels: [] };
  stopDrawing();
  renderShapes();
  refreshEvents();
  refreshNuisance();
  if (state.ws) { state.ws.onclose = null; state.ws.close(); state.ws = null; }
  const s = state.streams.find((x) => x.id === id);
  $("live-title").textContent = s ? s.name : "No stream selected";
  setStreamState(s ? s.state : "", s ? s.detail : "");
  renderRows();
  if (!id) { $("video").src = ""; return; }
  try {
    const src = await withTicket(`/v1/streams/${id}/preview.mjpg`);
    if (state.selected === id) $("video").src = src;
  } catch (e) { return; }  // refused: api() has said why
  connect(id);
}

async function connect(id) {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const points = $("show-points").checked ? "true" : "false";
  let url;
  try {
    url = await withTicket(`${proto}://${location.host}/v1/streams/${id}/ws?points=${points}`);
  } catch (e) { return; }
  if (state.selected !== id || state.ws) return;  // another stream was chosen meanwhile
  const ws = new WebSocket(url);
  state.ws = ws;
  state.wsFor = id;
  ws.onmessage = (ev) => onMessage(JSON.parse(ev.data));
  ws.onclose = (ev) => {
    if (state.ws !== ws) return;
    state.ws = null;
    if (ev.code === 4401) {
      notice(state.key ? "Wrong API key: the live view was refused." :
        "This service requires an API key: enter it above.");
      return;
    }
    if (ev.code === 4429 || ev.code === 4403) { notice(ev.reason); return; }
    if (ev.code === 4404 || ev.code === 1000) return;  // stream gone
    setTimeout(() => { if (state.selected === id && !state.ws) connect(id); }, 1000);
  };
}

function setStreamState(st, detail) {
  state.streamState = st;
  state.detail = detail || "";
  const b = $("live-state");
  b.className = "badge " + st;
  b.textContent = st;
}

function onMessage(m) {
  if (m.type === "status") {
    setStreamState(m.state, m.detail);
  } else if (m.type === "frame") {
    state.lastFrame = m;
    state.lastFrameAt = Date.now();
    if (state.streamState !== "running") setStreamState("running", "");
    const now = Date.now();
    state.history.push([now, m.tracks.length, m.latency_ms || 0]);
    while (state.history.length && now - state.history[0][0] > CHART_SPAN_MS) state.history.shift();
    const viewer = $("viewer");
    viewer.style.aspectRatio = `${m.width} / ${m.height}`;
    draw();
  }
}

function draw() {
  const m = state.lastFrame;
  const canvas = $("overlay");
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, w, h);
  if (!w || !h) return;
  const labels = drawShapes(ctx, w, h, m);
  if (!m) { window.flowsentry.overlay.labels = labels; return; }
  const sx = w / m.width, sy = h / m.height;
  if (m.points && $("show-points").checked) {
    const p = m.points;
    for (let i = 0; i < p.xy.length; i++) {
      ctx.fillStyle = p.estimator[i] > 0 ? COLORS.moving : "rgba(80,160,255,.8)";
      ctx.fillRect(p.xy[i][0] * sx - 1.5, p.xy[i][1] * sy - 1.5, 3, 3);
    }
  }
  ctx.lineWidth = 2;
  ctx.font = "12px system-ui, sans-serif";
  let drawn = 0;
  for (const t of m.tracks) {
    const [x1, y1, x2, y2] = t.box;
    const color = COLORS[t.state] || COLORS.moving;
    ctx.strokeStyle = color;
    ctx.strokeRect(x1 * sx, y1 * sy, (x2 - x1) * sx, (y2 - y1) * sy);
    const label = t.state === "estimated" ? `${t.id} (${t.estimator_frames_left})` : `${t.id}`;
    ctx.fillStyle = color;
    ctx.fillText(label, x1 * sx + 2, Math.max(12, y1 * sy - 3));
    drawn++;
  }
  window.flowsentry.overlay = { frame_index: m.frame_index, tracks: m.tracks.length, drawn, labels };
}

// --- zones and lines ----------------------------------------------------------------
// Drawn over the live view in relative coordinates (0-1, as the API takes them), with each
// zone's occupancy and each line's counts from the latest frame message; a line's arrow
// points to its inbound side. New ones are drawn with the mouse and saved with PATCH.

function selectedStream() {
  return state.streams.find((x) => x.id === state.selected) || null;
}

function label(ctx, text, x, y, color) {
  ctx.font = "bold 12px system-ui, sans-serif";
  const tw = ctx.measureText(text).width;
  ctx.fillStyle = "rgba(0, 0, 0, .6)";
  ctx.fillRect(x - 2, y - 12, tw + 4, 15);
  ctx.fillStyle = color;
  ctx.fillText(text, x, y);
}

function drawShapes(ctx, w, h, m) {
  const s = selectedStream();
  const labels = [];
  ctx.lineWidth = 2;
  for (const z of (s && s.zones) || []) {
    const mask = z.kind === "mask";
    ctx.beginPath();
    z.points.forEach(([x, y], i) => (i ? ctx.lineTo(x * w, y * h) : ctx.moveTo(x * w, y * h)));
    ctx.closePath();
    ctx.fillStyle = mask ? "rgba(0, 0, 0, .45)" : "rgba(59, 130, 246, .18)";
    ctx.fill();
    ctx.strokeStyle = mask ? "#888" : COLORS.zone;
    ctx.stroke();
    const occ = m && m.zones && m.zones[z.name] ? m.zones[z.name].occupancy : null;
    const text = mask ? `${z.name} (mask)` : `${z.name}: ${occ === null ? "–" : occ}`;
    const [lx, ly] = z.points.reduce((a, p) => (p[1] < a[1] ? p : a));
    label(ctx, text, lx * w + 3, Math.max(14, ly * h - 4), mask ? "#ddd" : "#9cc3ff");
    labels.push(text);
  }
  for (const ln of (s && s.lines) || []) {
    const ax = ln.a[0] * w, ay = ln.a[1] * h, bx = ln.b[0] * w, by = ln.b[1] * h;
    ctx.strokeStyle = COLORS.line;
    ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    // The inbound side: left of a->b in the picture (y down) is along (dy, -dx).
    const dx = bx - ax, dy = by - ay, len = Math.hypot(dx, dy) || 1;
    const sign = ln.inbound === "right" ? -1 : 1;
    const nx = (sign * dy) / len, ny = (-sign * dx) / len;
    const mx = (ax + bx) / 2, my = (ay + by) / 2;
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(mx - nx * 14, my - ny * 14); ctx.lineTo(mx + nx * 14, my + ny * 14);
    ctx.lineTo(mx + nx * 8 - ny * 5, my + ny * 8 + nx * 5);
    ctx.moveTo(mx + nx * 14, my + ny * 14); ctx.lineTo(mx + nx * 8 + ny * 5, my + ny * 8 - nx * 5);
    ctx.stroke();
    const c = m && m.lines && m.lines[ln.name];
    const text = c ? `${ln.name}: in ${c.in} / out ${c.out}` : `${ln.name}: –`;
    label(ctx, text, Math.min(mx + 6, w - 120), Math.max(14, my - 6), "#f5b4ff");
    labels.push(text);
  }
  const d = state.drawing;
  if (d && d.points.length) {
    ctx.strokeStyle = "#fff";
    ctx.setLineDash([5, 4]);
    ctx.beginPath();
    d.points.forEach(([x, y], i) => (i ? ctx.lineTo(x * w, y * h) : ctx.moveTo(x * w, y * h)));
    if (d.kind === "zone" && d.points.length > 2) ctx.closePath();
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = "#fff";
    for (const [x, y] of d.points) ctx.fillRect(x * w - 3, y * h - 3, 6, 6);
  }
  return labels;
}

function renderShapes() {
  const list = $("shapes");
  list.replaceChildren();
  const s = selectedStream();
  $("shape-tools").hidden = !s;
  if (!s) return;
  const items = [
    ...s.zones.map((z) => ["zones", z, `zone ${z.name}` + (z.kind === "mask" ? " (mask)" : "") +
      (z.loiter_s ? `, loitering after ${z.loiter_s} s` : "")]),
    ...s.lines.map((ln) => ["lines", ln, `line ${ln.name}, in = ${ln.inbound} of a→b`]),
  ];
  for (const [field, shape, text] of items) {
    const li = document.createElement("li");
    li.dataset.shape = shape.name;
    const span = document.createElement("span");
    span.textContent = text;
    const del = document.createElement("button");
    del.textContent = "✕";
    del.title = `Remove ${shape.name}`;
    del.className = "delete";
    del.onclick = () => saveShapes(field, s[field].filter((x) => x.name !== shape.name));
    li.append(span, del);
    list.append(li);
  }
}

function startDrawing(kind) {
  state.drawing = { kind, points: [] };
  $("draw-form").hidden = false;
  $("inbound-label").hidden = kind !== "line";
  $("mask-label").hidden = kind !== "zone";
  $("shape-save").disabled = true;
  $("viewer").classList.add("drawing");
  hint();
  draw();
}

function stopDrawing() {
  state.drawing = null;
  $("draw-form").hidden = true;
  $("draw-hint").hidden = true;
  $("shape-error").hidden = true;
  $("viewer").classList.remove("drawing");
}

function hint() {
  const d = state.drawing;
  const n = d.points.length;
  $("draw-hint").hidden = false;
  $("draw-hint").textContent = d.kind === "zone"
    ? `Click the zone's corners on the picture (${n} so far; 3 or more), name it, then Save.`
    : `Click the line's two ends on the picture, a then b (${n} of 2), name it, then Save.`;
  $("shape-save").disabled = (d.kind === "zone" ? n < 3 : n < 2) || !$("shape-name").value.trim();
}

$("overlay").addEventListener("click", (ev) => {
  const d = state.drawing;
  if (!d) return;
  const r = ev.target.getBoundingClientRect();
  const x = Math.min(1, Math.max(0, (ev.clientX - r.left) / r.width));
  const y = Math.min(1, Math.max(0, (ev.clientY - r.top) / r.height));
  if (d.kind === "line" && d.points.length === 2) d.points = [];
  d.points.push([Math.round(x * 1e4) / 1e4, Math.round(y * 1e4) / 1e4]);
  hint();
  draw();
});

async function saveShapes(field, shapes) {
  const s = selectedStream();
  if (!s) return false;
  const err = $("shape-error");
  let r;
  try {
    r = await api(`/v1/streams/${s.id}`, {
      method: "PATCH", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ [field]: shapes }),
    });
  } catch (e) {
    return false;
  }
  if (!r.ok) {
    err.hidden = false;
    err.textContent = errorText(await r.json().catch(() => null));
    return false;
  }
  err.hidden = true;
  Object.assign(s, await r.json());
  renderShapes();
  draw();
  return true;
}

$("draw-zone").addEventListener("click", () => startDrawing("zone"));
$("draw-line").addEventListener("click", () => startDrawing("line"));
$("shape-cancel").addEventListener("click", () => { stopDrawing(); draw(); });
$("shape-name").addEventListener("input", () => { if (state.drawing) hint(); });
$("shape-save").addEventListener("click", async () => {
  const d = state.drawing, s = selectedStream();
  if (!d || !s) return;
  const name = $("shape-name").value.trim();
  const shape = d.kind === "zone"
    ? { name, points: d.points, kind: $("shape-mask").checked ? "mask" : "zone" }
    : { name, a: d.points[0], b: d.points[1], inbound: $("shape-inbound").value };
  const field = d.kind === "zone" ? "zones" : "lines";
  if (await saveShapes(field, [...s[field].filter((x) => x.name !== name), shape])) {
    stopDrawing();
    $("shape-name").value = "";
    draw();
  }
});

// --- nuisance map ---------------------------------------------------------------------
// Where the picture moves without anything travelling (GET .../nuisance.png, one pixel a
// cell, stretched over the picture), and a suggested mask over it (GET .../nuisance) put
// into the zone tool, for the user to save or cancel: what other tools make users draw.

let nuisanceTimer = null;

async function refreshNuisance() {
  const img = $("nuisance"), s = selectedStream();
  if (!$("show-nuisance").checked || !s) { img.hidden = true; return; }
  let r;
  try { r = await api(`/v1/streams/${s.id}/nuisance.png`); } catch (e) { return; }
  if (!r.ok) { img.hidden = true; return; }
  const url = URL.createObjectURL(await r.blob());
  if (img.src.startsWith("blob:")) URL.revokeObjectURL(img.src);
  img.src = url;
  img.hidden = false;
  window.flowsentry.nuisance.pictures += 1;
}

$("show-nuisance").addEventListener("change", () => {
  clearInterval(nuisanceTimer);
  nuisanceTimer = $("show-nuisance").checked ? setInterval(refreshNuisance, 5000) : null;
  refreshNuisance();
});

$("suggest-mask").addEventListener("click", async () => {
  const s = selectedStream();
  if (!s) return;
  let r;
  try { r = await api(`/v1/streams/${s.id}/nuisance`); } catch (e) { return; }
  const body = await r.json().catch(() => null);
  if (!r.ok) { notice(errorText(body)); return; }
  const mask = body.suggested_masks[0];
  if (!mask) { notice("Nothing sways in this picture (yet): no mask to suggest."); return; }
  const taken = new Set(s.zones.map((z) => z.name));
  let name = mask.name, k = 1;
  while (taken.has(name)) name = `${mask.name}-${++k}`;
  startDrawing("zone");
  state.drawing.points = mask.points;
  $("shape-name").value = name;
  $("shape-mask").checked = true;
  hint();
  draw();
});

// --- events -------------------------------------------------------------------------
// The selected stream's latest events (GET /v1/events), each with its snapshot, fetched
// with the API key (an <img> cannot send it) once, and again when the event has ended
// (its final, best picture).

const EVENTS_SHOWN = 12;

function eventText(e) {
  const start = new Date(e.start_time * 1000).toLocaleTimeString();
  const secs = ((e.end_time || e.last_seen) - e.start_time).toFixed(1);
  const what = e.person === true ? "person" : e.person === false ? "object" : "";
  const parts = [`#${e.track_id}${what ? " " + what : ""} at ${start}, ${secs} s`];
  if (e.entered_zones.length) parts.push(`zones: ${e.entered_zones.join(", ")}`);
  for (const c of e.crossings) parts.push(`crossed ${c.line} ${c.direction}`);
  if (e.loitering.length) parts.push(`loitering in ${e.loitering.join(", ")}`);
  if (e.stationary) parts.push("stationary");
  return parts.join(" · ");
}

async function picture(e, img) {
  const known = state.events.get(e.id);
  const ended = e.end_time !== null;
  if (known && (known.ended || !ended)) { img.src = known.url; return; }
  let r;
  try { r = await api(`/v1/events/${e.id}/snapshot.jpg`); } catch (err) { return; }
  if (!r.ok) return;
  const url = URL.createObjectURL(await r.blob());
  if (known) URL.revokeObjectURL(known.url);
  state.events.set(e.id, { ended, url });
  img.src = url;
  window.flowsentry.events.pictures += 1;
}

async function refreshEvents() {
  const id = state.selected;
  const list = $("event-list");
  if (!id) { list.replaceChildren(); $("no-events").hidden = false; return; }
  let r;
  try { r = await api(`/v1/events?stream=${id}&limit=${EVENTS_SHOWN}`); } catch (e) { return; }
  if (!r.ok || state.selected !== id) return;
  const events = (await r.json()).events;
  list.replaceChildren();
  for (const e of events) {
    const li = document.createElement("li");
    li.dataset.event = e.id;
    const img = document.createElement("img");
    img.alt = `snapshot of object ${e.track_id}`;
    if (e.has_snapshot) picture(e, img);
    const p = document.createElement("div");
    const live = document.createElement("span");
    live.className = e.end_time === null ? "live" : "muted";
    live.textContent = e.end_time === null ? "live " : "ended ";
    p.append(live, document.createTextNode(eventText(e)));
    li.append(img, p);
    list.append(li);
  }
  $("no-events").hidden = events.length > 0;
  window.flowsentry.events.listed = events.length;
  const shown = new Set(events.map((e) => e.id));
  for (const [eid, known] of state.events) {  // pictures of events no longer listed
    if (!shown.has(eid)) { URL.revokeObjectURL(known.url); state.events.delete(eid); }
  }
}

function drawChart() {
  const c = $("chart");
  const w = c.clientWidth, h = c.clientHeight;
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const ctx = c.getContext("2d");
  ctx.clearRect(0, 0, w, h);
  const hist = state.history;
  if (hist.length < 2) return;
  const now = Date.now();
  const maxTracks = Math.max(1, ...hist.map((x) => x[1]));
  const maxLat = Math.max(10, ...hist.map((x) => x[2]));
  const line = (idx, max, color) => {
    ctx.strokeStyle = color;
    ctx.beginPath();
    hist.forEach((x, i) => {
      const px = w - ((now - x[0]) / CHART_SPAN_MS) * w;
      const py = h - 14 - (x[idx] / max) * (h - 24);
      if (i === 0) ctx.moveTo(px, py); else ctx.lineTo(px, py);
    });
    ctx.stroke();
  };
  ctx.lineWidth = 1.5;
  line(1, maxTracks, "#1f6fd1");
  line(2, maxLat, "#c2185b");
  ctx.fillStyle = "#666";
  ctx.font = "11px system-ui, sans-serif";
  ctx.fillText(`tracks (max ${maxTracks})`, 4, 11);
  ctx.fillText(`latency ms (max ${maxLat.toFixed(0)})`, 120, 11);
  ctx.fillText("-60 s", 4, h - 2);
  ctx.fillText("now", w - 24, h - 2);
}

// A picture is live only while frames arrive for a running stream; otherwise it is greyed
// and the state is written over it, so a frozen frame never looks live.
function updateStale() {
  const viewer = $("viewer");
  const banner = $("banner");
  const age = Date.now() - state.lastFrameAt;
  let text = "";
  if (!state.selected) text = "";
  else if (state.streamState && state.streamState !== "running") {
    text = state.streamState + (state.detail ? ": " + state.detail : "");
  } else if (!state.lastFrameAt) text = "waiting for frames…";
  else if (age > STALE_MS) text = `no frames for ${(age / 1000).toFixed(0)} s`;
  viewer.classList.toggle("stale", !!text);
  banner.hidden = !text;
  banner.textContent = text;
}

$("show-points").addEventListener("change", () => { if (state.selected) select(state.selected, true); });
window.addEventListener("resize", draw);
$("api-key").value = state.key;
refresh();
setInterval(refresh, 1000);
setInterval(updateStale, 250);
setInterval(drawChart, 1000);
setInterval(refreshEvents, 2000);
refreshMqtt();
setInterval(refreshMqtt, 2000);
