// flowsentry dashboard: plain JS, no build step. Talks to the service's REST API and the
// per-stream WebSocket; the video is the MJPEG preview, the boxes are drawn here.
"use strict";

const COLORS = { moving: "#00c800", estimated: "#ffa500" };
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
};
// Read by the browser tests; also handy from the console.
window.flowsentry = { overlay: { frame_index: -1, tracks: 0, drawn: 0 }, state };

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
  if (s) {
    const c = s.counters;
    $("live-stats").textContent =
      `fps in ${c.fps_in.toFixed(1)} / out ${c.fps_out.toFixed(1)} · dropped ${c.frames_dropped}` +
      ` · decode ${c.decode_ms.toFixed(1)} ms · track ${c.track_ms.toFixed(1)} ms` +
      ` · subscribers ${c.subscribers}`;
  }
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
  window.flowsentry.overlay = { frame_index: -1, tracks: 0, drawn: 0 };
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
  if (!m || !w || !h) return;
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
  window.flowsentry.overlay = { frame_index: m.frame_index, tracks: m.tracks.length, drawn };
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
