// WMDS dashboard: submit a job, watch its live frames, read its results, compare two jobs.
// Plain browser JavaScript, no build step; plotting with the plotly.min.js bundle that the
// server serves from its installed `plotly` Python package (/vendor/plotly.min.js).
"use strict";

const KEY_STORE = "wmds_api_key";
const WINDOW_S = 10; // rolling window of the live time plots, s
const PATH_POINTS = 4000; // floor path points kept (older ones thinned by 2)
const HEADLINE = [
  ["errors.ax.rms", "RMS Δax", "m/s²"], ["errors.ay.rms", "RMS Δay", "m/s²"],
  ["errors.yaw_acc.rms", "RMS Δψ̈", "rad/s²"], ["errors.ax.p95_abs", "p95 |Δax|", "m/s²"],
  ["errors.ay.p95_abs", "p95 |Δay|", "m/s²"], ["errors.yaw_acc.p95_abs", "p95 |Δψ̈|", "rad/s²"],
  ["errors.ax.max_abs", "max |Δax|", "m/s²"], ["errors.ay.max_abs", "max |Δay|", "m/s²"],
  ["errors.yaw_acc.max_abs", "max |Δψ̈|", "rad/s²"],
  ["workspace.max_distance_m", "max distance from start", "m"],
  ["workspace.max_tilt_rad", "max cabin tilt", "rad"],
  ["actuators.friction_utilization_max", "max friction utilisation", "–"],
  ["actuators.power_peak_w", "peak power", "W"], ["actuators.energy_j", "energy", "J"],
  ["perception.score", "perception score", "–"],
  ["simulated.jerk_p99_abs", "p99 jerk (simulated)", "m/s³"],
];
const AXES = [["ax", "ax [m/s²]"], ["ay", "ay [m/s²]"], ["yaw_acc", "yaw acc [rad/s²]"]];
const PLOT_CONFIG = { displayModeBar: false, responsive: true, staticPlot: false };

// ---- state -------------------------------------------------------------------------------
const state = {
  key: sessionStorage.getItem(KEY_STORE),
  keyWaiters: [],
  serverUp: null,
  socket: null,
  live: null, // the job being watched
  jobsCursors: [null], // cursor of each page shown so far
  jobsPage: 0,
  checked: new Set(),
  scenarios: [],
};
// read by the browser tests and the frame-rate measurement
window.wmdsStats = { framesReceived: 0, framesDrawn: 0, draws: 0, drawTimesMs: [],
  status: null, jobId: null, metricsShown: null, ended: false };

const $ = (id) => document.getElementById(id);

// ---- messages ----------------------------------------------------------------------------
function banner(text) {
  const el = $("banner");
  el.textContent = text || "";
  el.hidden = !text;
}

function setServerState(up, text) {
  state.serverUp = up;
  const pill = $("server-state");
  pill.textContent = text;
  pill.className = "pill " + (up ? "ok" : "bad");
}

class HttpError extends Error {
  constructor(status, body) {
    super(`HTTP ${status}`);
    this.status = status;
    this.body = body;
  }
}

// ---- API key -----------------------------------------------------------------------------
function askKey(reason) {
  return new Promise((resolve) => {
    state.keyWaiters.push(resolve);
    if (state.keyWaiters.length > 1) return; // the dialog is already open
    $("key-reason").textContent = reason;
    $("key-input").value = "";
    const dialog = $("key-dialog");
    if (!dialog.open) dialog.showModal();
    $("key-input").focus();
  });
}

function keyEntered(event) {
  event.preventDefault();
  const key = $("key-input").value.trim();
  if (!key) return;
  state.key = key;
  sessionStorage.setItem(KEY_STORE, key);
  $("key-dialog").close();
  const waiters = state.keyWaiters;
  state.keyWaiters = [];
  waiters.forEach((resolve) => resolve(key));
}

function authHeaders() {
  return state.key ? { Authorization: `Bearer ${state.key}` } : {};
}

// fetch with the key; a 401 asks for the key (once per wrong key) and retries
async function api(path, options = {}) {
  for (;;) {
    let response;
    const used = state.key;
    try {
      response = await fetch(path, { ...options,
        headers: { ...(options.headers || {}), ...authHeaders() } });
    } catch (error) {
      serverGone();
      throw error;
    }
    if (response.status === 401) {
      if (state.key && state.key !== used) continue; // a new key came in meanwhile
      if (used) {
        banner("Wrong API key: the server answered 401 (missing or wrong API key).");
        sessionStorage.removeItem(KEY_STORE);
        state.key = null;
      }
      await askKey(used
        ? "The server rejected this API key (401): enter the right WMDS_API_KEY."
        : "This server needs an API key (WMDS_API_KEY).");
      banner("");
      continue;
    }
    const type = response.headers.get("content-type") || "";
    const body = type.includes("json") ? await response.json() : await response.text();
    if (!response.ok) throw new HttpError(response.status, body);
    return body;
  }
}

function serverGone() {
  setServerState(false, "server unreachable");
  banner(`Cannot reach the WMDS server at ${location.origin} — is \`wmds serve\` still ` +
    "running? Retrying every 3 s.");
}

async function checkHealth() {
  try {
    const response = await fetch("/healthz", { cache: "no-store" });
    if (!response.ok) throw new Error(`healthz ${response.status}`);
    const health = await response.json();
    const wasDown = state.serverUp === false;
    state.authRequired = Boolean(health.auth_required);
    setServerState(true, `server ${health.version}: ${health.running}/${health.max_workers} ` +
      `running, ${health.queued} queued`);
    if (wasDown) banner("");
  } catch (error) {
    serverGone();
  }
}

// ---- catalogue and form ------------------------------------------------------------------
async function loadCatalog() {
  const [scenarios, setups] = await Promise.all([api("/v1/scenarios"), api("/v1/setups")]);
  state.scenarios = scenarios;
  const sel = $("scenario");
  sel.replaceChildren(...scenarios.map((s) => new Option(`${s.name} (${s.source})`, s.name)));
  const h8 = scenarios.find((s) => s.name === "horizontal8");
  if (h8) sel.value = h8.name;
  $("setup").replaceChildren(...setups.map((s) => new Option(s.name, s.name)));
  if (setups.some((s) => s.name === "dynCLC")) $("setup").value = "dynCLC";
  describeScenario();
  try {
    const schema = await api("/openapi.json");
    const keys = schema.components.schemas.JobRequest.properties.params.propertyNames.enum;
    $("param-keys").replaceChildren(...keys.map((k) => new Option(k)));
  } catch (error) {
    // the key list only helps typing; the server still validates every key
  }
}

function describeScenario() {
  const s = state.scenarios.find((x) => x.name === $("scenario").value);
  $("scenario-desc").textContent = s ? `${s.description} (${s.duration_s} s)` : "";
  $("duration").placeholder = s ? `${s.duration_s} (scenario's own)` : "scenario's own";
}

function addParamRow(key = "", value = "") {
  const row = document.createElement("div");
  row.className = "param-row";
  const k = Object.assign(document.createElement("input"),
    { className: "key", placeholder: "dotted.key", value: key });
  k.setAttribute("list", "param-keys");
  const v = Object.assign(document.createElement("input"),
    { className: "value", placeholder: "value", value: value, inputMode: "decimal" });
  const rm = Object.assign(document.createElement("button"), { type: "button", textContent: "×" });
  rm.addEventListener("click", () => row.remove());
  const err = Object.assign(document.createElement("span"), { className: "err" });
  row.append(k, v, rm, err);
  $("param-rows").append(row);
  return row;
}

function clearErrors() {
  document.querySelectorAll(".err").forEach((el) => { if (el.id !== "job-error") el.textContent = ""; });
  document.querySelectorAll(".invalid").forEach((el) => el.classList.remove("invalid"));
}

// the server's 422 details, each next to the field it names
function showErrors(details) {
  for (const d of details) {
    const text = d.msg + (d.choices ? ` (valid: ${d.choices.slice(0, 12).join(", ")}` +
      `${d.choices.length > 12 ? ", …" : ""})` : "");
    let slot = document.querySelector(`[data-error-for="${CSS.escape(d.field)}"]`);
    let input = null;
    if (!slot && d.field.startsWith("params.")) {
      const key = d.field.slice("params.".length);
      const row = [...document.querySelectorAll(".param-row")]
        .find((r) => r.querySelector(".key").value.trim() === key);
      if (row) { slot = row.querySelector(".err"); input = row.querySelector(".value"); }
    }
    if (!slot) slot = d.field.startsWith("params") ? document.querySelector('[data-error-for="params"]')
      : $("form-error");
    if (!input) input = document.querySelector(`[data-field="${CSS.escape(d.field)}"] input, ` +
      `[data-field="${CSS.escape(d.field)}"] select`);
    if (input) input.classList.add("invalid");
    slot.textContent = (slot.textContent ? slot.textContent + "; " : "") +
      (slot.id === "form-error" || slot.dataset.errorFor === "params" ? `${d.field}: ` : "") + text;
  }
}

// a number as typed (the server judges its range); text that is no number goes as text
function numberOrText(text) {
  const t = text.trim();
  if (t === "") return undefined;
  const n = Number(t);
  return Number.isFinite(n) ? n : t;
}

async function submitJob(event) {
  event.preventDefault();
  clearErrors();
  const body = { scenario: $("scenario").value, setup: $("setup").value, params: {} };
  const duration = numberOrText($("duration").value);
  if (duration !== undefined) body.duration_s = duration;
  const limit = numberOrText($("hall-limit").value);
  if (limit !== undefined) body.params["workspace.limit_m"] = limit;
  for (const row of document.querySelectorAll(".param-row")) {
    const key = row.querySelector(".key").value.trim();
    const value = numberOrText(row.querySelector(".value").value);
    if (key) body.params[key] = value === undefined ? null : value;
  }
  $("submit").disabled = true;
  try {
    const job = await api("/v1/jobs", { method: "POST", body: JSON.stringify(body),
      headers: { "Content-Type": "application/json" } });
    watchJob(job);
    refreshJobs();
  } catch (error) {
    if (error instanceof HttpError && error.status === 422 && Array.isArray(error.body.detail)) {
      showErrors(error.body.detail);
    } else if (error instanceof HttpError) {
      $("form-error").textContent = `${error.status}: ${JSON.stringify(error.body.detail ?? error.body)}`;
    }
  } finally {
    $("submit").disabled = false;
  }
}

// ---- live view ---------------------------------------------------------------------------
function emptyLive(job) {
  return { job, t: [], ref: { ax: [], ay: [], yaw_acc: [] }, sim: { ax: [], ay: [], yaw_acc: [] },
    roll: [], pitch: [], x: [], y: [], util: [0, 0, 0], all: [], queue: [], clock: null,
    start: null, duration: null, dirty: false, lastDraw: 0, drawStamps: [], ended: false,
    endMsg: null };
}

function watchJob(job) {
  if (state.socket) { state.socket.onclose = null; state.socket.close(); }
  state.live = emptyLive(job);
  Object.assign(window.wmdsStats, { framesReceived: 0, framesDrawn: 0, draws: 0,
    drawTimesMs: [], status: job.status, jobId: job.id, metricsShown: null, ended: false });
  $("job-id").textContent = job.id;
  $("job-title").textContent = `${job.spec.scenario} / ${job.spec.setup}`;
  $("job-error").textContent = job.error || "";
  $("results").hidden = true;
  setStatus(job.status);
  initLivePlots(job);
  openStream(job.id);
}

function setStatus(status) {
  $("job-status").textContent = status;
  $("job-status").dataset.status = status;
  window.wmdsStats.status = status;
}

function streamUrl(jobId, rate) {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  const token = state.key ? `&token=${encodeURIComponent(state.key)}` : "";
  return `${proto}//${location.host}/v1/jobs/${encodeURIComponent(jobId)}/stream` +
    `?rate_hz=${rate}&format=json${token}`;
}

function openStream(jobId) {
  const socket = new WebSocket(streamUrl(jobId, 50));
  state.socket = socket;
  const live = state.live;
  socket.onmessage = (event) => {
    const msg = JSON.parse(event.data);
    if (msg.type === "frame") onFrame(live, msg);
    else if (msg.type === "end") onEnd(live, msg);
  };
  socket.onclose = async (event) => {
    if (state.socket !== socket) return;
    state.socket = null;
    if (live.endMsg) return;
    if (event.code === 1008) { // wrong or missing token
      banner("Wrong API key: the live stream was refused (close 1008).");
      sessionStorage.removeItem(KEY_STORE);
      state.key = null;
      await askKey("The server rejected this API key for the live stream.");
      banner("");
      openStream(jobId);
    } else if (event.code !== 1000) {
      await checkHealth();
      if (state.serverUp) $("job-error").textContent = `stream closed: ${event.code} ${event.reason}`;
    }
  };
}

// frames wait in a queue and are shown at their simulated pace (the playback speed): the
// simulation runs many times faster than real time and sends its frames in bursts
function onFrame(live, f) {
  window.wmdsStats.framesReceived += 1;
  live.all.push(f);
  live.queue.push(f);
  if (live.job.status !== "running" && !live.endMsg) { live.job.status = "running"; setStatus("running"); }
}

function ingest(live, f) {
  if (live.start === null) live.start = [f.x, f.y];
  if (f.duration_s != null) live.duration = f.duration_s;
  live.t.push(f.t);
  for (const [axis] of AXES) { live.ref[axis].push(f[`${axis}_ref`]); live.sim[axis].push(f[axis]); }
  live.roll.push(f.roll_tilt);
  live.pitch.push(f.pitch_tilt);
  live.x.push(f.x);
  live.y.push(f.y);
  if (f.util_0 !== undefined) live.util = [f.util_0, f.util_1, f.util_2];
  live.pending = (live.pending || 0) + 1;
  if (live.x.length > PATH_POINTS) { // thin the older half of the floor path
    const half = Math.floor(PATH_POINTS / 2);
    live.x = live.x.filter((_, i) => i >= half || i % 2 === 0);
    live.y = live.y.filter((_, i) => i >= half || i % 2 === 0);
  }
  live.dirty = true;
}

// frames whose simulated time the playback clock has reached
function reveal(live, now) {
  if (!live.queue.length) return 0;
  const speed = Number($("speed").value);
  if (live.clock === null) live.clock = { wall: now, t: live.queue[0].t };
  const target = live.clock.t + ((now - live.clock.wall) / 1000) * speed;
  let n = 0;
  while (live.queue.length && (!Number.isFinite(speed) || live.queue[0].t <= target)) {
    ingest(live, live.queue.shift());
    n += 1;
  }
  // caught up with the stream: the clock restarts at the next frame (a slow run is shown as
  // it comes, without a jump)
  if (!live.queue.length) live.clock = null;
  return n;
}

function onEnd(live, msg) {
  live.endMsg = msg;
  live.job.status = msg.status;
  setStatus(msg.status);
  $("job-error").textContent = msg.error || "";
}

// the end, once every frame has been shown
async function finish(live, msg) {
  live.ended = true;
  live.dirty = true;
  if (msg.status === "succeeded") {
    $("job-progress").value = 1;
    await showResults(live);
  }
  window.wmdsStats.ended = true;
  refreshJobs();
}

function windowStart(live) {
  const tEnd = live.t.length ? live.t[live.t.length - 1] : 0;
  return Math.max(0, tEnd - WINDOW_S);
}

// ---- live plots: canvas, redrawn on animation frames ---------------------------------------
// Plotly redraws a whole SVG figure per update (hundreds of ms a frame on a loaded machine
// without GPU); the live plots are plain canvas lines instead, a millisecond or two a frame.
const COLORS = { ref: "#1f77b4", sim: "#ff7f0e", roll: "#2ca02c", pitch: "#9467bd",
  limit: "#b3261e", grid: "#e3e5ea", text: "#445" };
const FONT = "11px system-ui, sans-serif";

function niceTicks(lo, hi, count = 5) {
  const span = hi - lo || 1;
  const raw = span / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((m) => m >= raw) || raw;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) ticks.push(+v.toPrecision(12));
  return ticks;
}

function canvasFor(id) {
  const canvas = $(id);
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = FONT;
  return { ctx, w, h };
}

function frame(ctx, box, xr, yr, xLabel, yLabel, xTicks = true) {
  const { l, t, r, b } = box;
  ctx.strokeStyle = COLORS.grid;
  ctx.fillStyle = COLORS.text;
  ctx.lineWidth = 1;
  const X = (v) => l + ((v - xr[0]) / (xr[1] - xr[0])) * (r - l);
  const Y = (v) => b - ((v - yr[0]) / (yr[1] - yr[0])) * (b - t);
  ctx.textAlign = "center";
  ctx.textBaseline = "top";
  if (xTicks) for (const v of niceTicks(xr[0], xr[1], 6)) {
    ctx.beginPath(); ctx.moveTo(X(v), t); ctx.lineTo(X(v), b); ctx.stroke();
    ctx.fillText(+v.toPrecision(4), X(v), b + 2);
  }
  ctx.textAlign = "right";
  ctx.textBaseline = "middle";
  for (const v of niceTicks(yr[0], yr[1], 4)) {
    ctx.beginPath(); ctx.moveTo(l, Y(v)); ctx.lineTo(r, Y(v)); ctx.stroke();
    ctx.fillText(+v.toPrecision(4), l - 3, Y(v));
  }
  ctx.strokeStyle = "#99a";
  ctx.strokeRect(l, t, r - l, b - t);
  if (xLabel) { ctx.textAlign = "center"; ctx.textBaseline = "bottom"; ctx.fillText(xLabel, (l + r) / 2, box.h - 1); }
  if (yLabel) {
    ctx.save(); ctx.translate(10, (t + b) / 2); ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText(yLabel, 0, 0); ctx.restore();
  }
  return { X, Y };
}

function polyline(ctx, xs, ys, X, Y, color, i0 = 0) {
  ctx.strokeStyle = color;
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  let started = false;
  for (let i = i0; i < xs.length; i += 1) {
    const y = ys[i];
    if (y == null || !Number.isFinite(y)) { started = false; continue; }
    if (started) ctx.lineTo(X(xs[i]), Y(y)); else { ctx.moveTo(X(xs[i]), Y(y)); started = true; }
  }
  ctx.stroke();
}

function range(arrays, i0, pad = 0.08, minSpan = 1e-3) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const a of arrays) for (let i = i0; i < a.length; i += 1) {
    const v = a[i];
    if (v != null && Number.isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; }
  }
  if (!Number.isFinite(lo)) return [-1, 1];
  const span = Math.max(hi - lo, minSpan);
  const mid = (hi + lo) / 2;
  return [mid - (span / 2) * (1 + pad), mid + (span / 2) * (1 + pad)];
}

function legend(ctx, x, y, items) {
  ctx.textAlign = "left";
  ctx.textBaseline = "middle";
  for (const [label, color] of items) {
    ctx.fillStyle = color;
    ctx.fillRect(x, y - 2, 14, 3);
    ctx.fillStyle = COLORS.text;
    ctx.fillText(label, x + 18, y);
    x += 26 + ctx.measureText(label).width;
  }
}

const DEG = 180 / Math.PI;

function drawAccel(live, i0, xr) {
  const { ctx, w, h } = canvasFor("plot-accel");
  const rows = [...AXES.map(([axis, label]) => ({ label, lines: [[live.ref[axis], COLORS.ref], [live.sim[axis], COLORS.sim]] })),
    { label: "tilt [deg]", lines: [[live.roll.map((v) => v * DEG), COLORS.roll], [live.pitch.map((v) => v * DEG), COLORS.pitch]] }];
  legend(ctx, 60, 8, [["reference", COLORS.ref], ["simulated", COLORS.sim],
    ["cabin roll (ay tilt)", COLORS.roll], ["cabin pitch (ax tilt)", COLORS.pitch]]);
  const top = 18;
  const rowH = (h - top - 16) / rows.length;
  rows.forEach((row, k) => {
    const box = { l: 55, r: w - 8, t: top + k * rowH + 6, b: top + (k + 1) * rowH - 16, h };
    const yr = range(row.lines.map(([a]) => a), i0);
    const { X, Y } = frame(ctx, box, xr, yr, k === rows.length - 1 ? "t [s]" : "", row.label);
    for (const [a, color] of row.lines) polyline(ctx, live.t, a, X, Y, color, i0);
  });
}

function drawFloor(live) {
  const { ctx, w, h } = canvasFor("plot-floor");
  const xs = live.x.slice();
  const ys = live.y.slice();
  const pts = [[xs, ys]];
  let xr = range([xs], 0, 0.1, 2);
  let yr = range([ys], 0, 0.1, 2);
  if (live.start && live.limit !== null) {
    const [sx, sy] = live.start;
    xr = [Math.min(xr[0], sx - live.limit * 1.05), Math.max(xr[1], sx + live.limit * 1.05)];
    yr = [Math.min(yr[0], sy - live.limit * 1.05), Math.max(yr[1], sy + live.limit * 1.05)];
  }
  const box = { l: 45, r: w - 8, t: 32, b: h - 30, h };
  // equal scale on both axes
  const sx = (box.r - box.l) / (xr[1] - xr[0]);
  const sy = (box.b - box.t) / (yr[1] - yr[0]);
  const s = Math.min(sx, sy);
  const cx = (xr[0] + xr[1]) / 2;
  const cy = (yr[0] + yr[1]) / 2;
  xr = [cx - (box.r - box.l) / s / 2, cx + (box.r - box.l) / s / 2];
  yr = [cy - (box.b - box.t) / s / 2, cy + (box.b - box.t) / s / 2];
  ctx.fillStyle = COLORS.text;
  ctx.textAlign = "left";
  ctx.textBaseline = "top";
  ctx.fillText("hall floor", box.l, 3);
  const { X, Y } = frame(ctx, box, xr, yr, "x [m]", "y [m]");
  if (live.start && live.limit !== null) {
    ctx.strokeStyle = COLORS.limit;
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    ctx.arc(X(live.start[0]), Y(live.start[1]), live.limit * s, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = COLORS.limit;
    ctx.textAlign = "right";
    ctx.fillText(`hall limit ${live.limit} m`, box.r - 2, 3);
  } else {
    ctx.textAlign = "right";
    ctx.fillText("no hall limit set", box.r - 2, 3);
  }
  for (const [a, b] of pts) polyline(ctx, a, b, X, Y, COLORS.ref);
  if (live.start) { ctx.fillStyle = "#000"; ctx.beginPath(); ctx.arc(X(live.start[0]), Y(live.start[1]), 4.5, 0, 2 * Math.PI); ctx.fill(); }
  if (xs.length) { ctx.fillStyle = COLORS.sim; ctx.beginPath(); ctx.arc(X(xs[xs.length - 1]), Y(ys[ys.length - 1]), 5, 0, 2 * Math.PI); ctx.fill(); }
  legend(ctx, box.l, 24, [["WMDS path", COLORS.ref], ["start", "#000"], ["now", COLORS.sim]]);
}

function drawUtil(live) {
  const { ctx, w, h } = canvasFor("plot-util");
  const box = { l: 40, r: w - 8, t: 20, b: h - 20, h };
  ctx.fillStyle = COLORS.text;
  ctx.textAlign = "left";
  ctx.textBaseline = "top";
  ctx.fillText("friction utilisation |F|/Fz per wheel", box.l, 3);
  const { Y } = frame(ctx, box, [0, 3], [0, 1.1], "", "", false);
  const bw = (box.r - box.l) / 3;
  live.util.forEach((u, i) => {
    const v = Math.max(0, Math.min(1.1, u || 0));
    ctx.fillStyle = u > 0.9 ? "#b3261e" : u > 0.7 ? "#e6a700" : "#2ca02c";
    ctx.fillRect(box.l + i * bw + bw * 0.2, Y(v), bw * 0.6, Y(0) - Y(v));
    ctx.fillStyle = COLORS.text;
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    ctx.fillText(`wheel ${i}: ${(u || 0).toFixed(2)}`, box.l + (i + 0.5) * bw, box.b + 3);
  });
  ctx.strokeStyle = COLORS.limit;
  ctx.setLineDash([3, 3]);
  ctx.beginPath(); ctx.moveTo(box.l, Y(1)); ctx.lineTo(box.r, Y(1)); ctx.stroke();
  ctx.setLineDash([]);
}

function initLivePlots(job) {
  const limit = job.spec.params["workspace.limit_m"];
  state.live.limit = limit == null ? null : Number(limit);
  drawAccel(state.live, 0, [0, WINDOW_S]);
  drawFloor(state.live);
  drawUtil(state.live);
  $("job-progress").value = 0;
  $("progress-text").textContent = "";
}

function drawLive(now) {
  requestAnimationFrame(drawLive);
  const live = state.live;
  if (!live) return;
  reveal(live, now);
  if (!live.queue.length && live.endMsg && !live.ended) finish(live, live.endMsg);
  if (!live.dirty) return;
  const t0 = performance.now();
  live.dirty = false;
  live.lastDraw = now;
  const from = windowStart(live);
  let i0 = live.t.length - 1;
  while (i0 > 0 && live.t[i0 - 1] >= from) i0 -= 1;
  i0 = Math.max(0, i0);
  const tEnd = live.t.length ? live.t[live.t.length - 1] : 0;
  drawAccel(live, i0, [from, Math.max(from + WINDOW_S, tEnd)]);
  drawFloor(live);
  drawUtil(live);
  if (live.duration && live.t.length) {
    const p = Math.min(1, tEnd / live.duration);
    $("job-progress").value = live.ended && live.job.status === "succeeded" ? 1 : p;
    $("progress-text").textContent = `${tEnd.toFixed(2)} / ${live.duration} s`;
  }
  const stats = window.wmdsStats;
  stats.framesDrawn += live.pending || 0;
  live.pending = 0;
  stats.draws += 1;
  stats.drawTimesMs.push(performance.now() - t0);
  if (stats.drawTimesMs.length > 500) stats.drawTimesMs.shift();
  live.drawStamps.push(now);
  while (live.drawStamps.length && live.drawStamps[0] < now - 1000) live.drawStamps.shift();
  $("frames-received").textContent = stats.framesReceived;
  $("frames-drawn").textContent = stats.framesDrawn;
  $("draw-rate").textContent = live.drawStamps.length;
}

// ---- results -----------------------------------------------------------------------------
function getPath(tree, dotted) {
  return dotted.split(".").reduce((node, part) => (node == null ? undefined : node[part]), tree);
}

function score(m) {
  const parts = ["errors.ax.rms", "errors.ay.rms", "errors.yaw_acc.rms"].map((k) => getPath(m, k) ?? m[k]);
  return parts.every((v) => typeof v === "number") ? parts[0] + parts[1] + parts[2] : null;
}

function fmt(v) {
  if (typeof v !== "number") return v == null ? "–" : String(v);
  const a = Math.abs(v);
  return a !== 0 && (a >= 1e5 || a < 1e-3) ? v.toExponential(3) : v.toPrecision(4);
}

function metricsRows(metrics) {
  return HEADLINE.map(([key, label, unit]) => [key, label, unit, getPath(metrics, key)])
    .filter((row) => row[3] !== undefined);
}

// error CDF per axis from frames (the stream's 50 Hz samples)
function cdfTraces(frames, suffix = "", dash = "solid") {
  return AXES.map(([axis], i) => {
    const e = frames.map((f) => Math.abs(f[`${axis}_ref`] - f[axis])).filter(Number.isFinite)
      .sort((a, b) => a - b);
    const n = e.length;
    return { x: e, y: e.map((_, j) => (n > 1 ? (100 * j) / (n - 1) : 100)), mode: "lines",
      name: `|Δ${axis}|${suffix}`, xaxis: `x${i === 0 ? "" : i + 1}`, yaxis: `y${i === 0 ? "" : i + 1}`,
      line: { dash } };
  });
}

function cdfLayout() {
  const layout = { margin: { l: 50, r: 10, t: 30, b: 40 }, grid: { rows: 1, columns: 3, pattern: "independent" },
    title: { text: "error CDF per axis (streamed frames, 50 Hz)", font: { size: 13 } },
    legend: { orientation: "h", y: -0.3 } };
  AXES.forEach(([axis, label], i) => {
    const s = i === 0 ? "" : String(i + 1);
    layout[`xaxis${s}`] = { title: { text: `|Δ${label.split(" [")[0]}| [${label.split("[")[1]}` } };
    layout[`yaxis${s}`] = { title: { text: i === 0 ? "CDF [%]" : "" }, range: [0, 100] };
  });
  return layout;
}

async function showResults(live) {
  const id = live.job.id;
  const [metrics, artifacts] = await Promise.all([api(`/v1/jobs/${id}/metrics`),
    api(`/v1/jobs/${id}/artifacts`)]);
  if (state.live !== live) return;
  const body = $("metrics-table").querySelector("tbody");
  const rows = metricsRows(metrics);
  const shown = {};
  body.replaceChildren(...rows.map(([key, label, unit, value]) => {
    shown[key] = value;
    const tr = document.createElement("tr");
    tr.dataset.key = key;
    tr.dataset.value = JSON.stringify(value);
    tr.innerHTML = `<td title="${key}"></td><td class="num"></td>`;
    tr.children[0].textContent = `${label} [${unit}]`;
    tr.children[1].textContent = fmt(value);
    return tr;
  }));
  let frames = live.all;
  if (frames.length < 2) frames = await recordedFrames(id);
  Plotly.react("plot-cdf", cdfTraces(frames), cdfLayout(), PLOT_CONFIG);
  const list = $("artifacts");
  list.replaceChildren(...artifacts.artifacts.map((a) => {
    const li = document.createElement("li");
    const link = Object.assign(document.createElement("a"), {
      href: `/v1/jobs/${id}/artifacts/${a.name}`, textContent: a.name });
    link.addEventListener("click", (event) => openArtifact(event, link, a.name));
    li.append(link, ` (${(a.size_bytes / 1024).toFixed(1)} KiB)`);
    return li;
  }));
  $("results").hidden = false;
  window.wmdsStats.metricsShown = shown;
}

// with a key, a plain link cannot send the Bearer header: fetch the file and hand over a blob
async function openArtifact(event, link, name) {
  if (!state.key) return;
  event.preventDefault();
  try {
    const response = await fetch(link.href, { headers: authHeaders() });
    if (!response.ok) throw new HttpError(response.status, await response.text());
    const url = URL.createObjectURL(await response.blob());
    const a = Object.assign(document.createElement("a"), { href: url, download: name.split("/").pop() });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60000);
  } catch (error) {
    $("job-error").textContent = `download of ${name} failed: ${error.message}`;
  }
}

// every recorded frame of a finished job (replay as fast as read)
function recordedFrames(jobId) {
  return new Promise((resolve, reject) => {
    const frames = [];
    const socket = new WebSocket(streamUrl(jobId, 0));
    socket.onmessage = (event) => {
      const msg = JSON.parse(event.data);
      if (msg.type === "frame") frames.push(msg);
      else if (msg.type === "end") { socket.close(1000); resolve(frames); }
    };
    socket.onclose = (event) => { if (event.code !== 1000 && event.code !== 1005) reject(new Error(`stream ${event.code}`)); else resolve(frames); };
  });
}

// ---- job list, comparison ----------------------------------------------------------------
async function refreshJobs() {
  const cursor = state.jobsCursors[state.jobsPage];
  const query = new URLSearchParams({ limit: "10" });
  if (cursor) query.set("cursor", cursor);
  let page;
  try {
    page = await api(`/v1/jobs?${query}`);
  } catch (error) {
    return;
  }
  state.jobsCursors[state.jobsPage + 1] = page.next_cursor;
  $("jobs-next").disabled = !page.next_cursor;
  $("jobs-prev").disabled = state.jobsPage === 0;
  $("jobs-page").textContent = `page ${state.jobsPage + 1}`;
  const body = $("jobs-table").querySelector("tbody");
  body.replaceChildren(...page.items.map((job) => {
    const tr = document.createElement("tr");
    tr.dataset.jobId = job.id;
    const s = job.metrics ? score(job.metrics) : null;
    tr.innerHTML = "<td><input type=checkbox></td><td></td><td></td><td></td><td></td><td class=num></td>";
    const box = tr.querySelector("input");
    box.checked = state.checked.has(job.id);
    box.disabled = job.status !== "succeeded";
    box.addEventListener("click", (event) => {
      event.stopPropagation();
      if (box.checked) state.checked.add(job.id); else state.checked.delete(job.id);
      $("compare").disabled = state.checked.size !== 2;
    });
    [job.id.slice(0, 12), job.status, job.spec.scenario, job.spec.setup, s === null ? "–" : fmt(s)]
      .forEach((text, i) => { tr.children[i + 1].textContent = text; });
    tr.addEventListener("click", () => watchJob(job));
    return tr;
  }));
  $("compare").disabled = state.checked.size !== 2;
}

async function compareJobs() {
  const ids = [...state.checked];
  if (ids.length !== 2) return;
  const [jobs, metrics, frames] = await Promise.all([
    Promise.all(ids.map((id) => api(`/v1/jobs/${id}`))),
    Promise.all(ids.map((id) => api(`/v1/jobs/${id}/metrics`))),
    Promise.all(ids.map((id) => recordedFrames(id))),
  ]);
  const head = $("compare-table").querySelector("thead");
  head.innerHTML = "<tr><th>metric</th><th></th><th></th><th>B − A</th></tr>";
  jobs.forEach((job, i) => {
    head.rows[0].cells[i + 1].textContent =
      `${"AB"[i]}: ${job.spec.scenario} / ${job.spec.setup} (${job.id.slice(0, 8)})`;
  });
  const rows = HEADLINE.filter(([key]) => metrics.some((m) => getPath(m, key) !== undefined));
  const extra = [["score", "score RMS Δax+Δay+1 m·Δψ̈", "m/s²"]];
  $("compare-table").querySelector("tbody").replaceChildren(...[...extra, ...rows].map(([key, label, unit]) => {
    const values = metrics.map((m) => (key === "score" ? score(m) : getPath(m, key)));
    const tr = document.createElement("tr");
    tr.dataset.key = key;
    tr.innerHTML = "<td></td><td class=num></td><td class=num></td><td class=num></td>";
    tr.children[0].textContent = `${label} [${unit}]`;
    tr.children[1].textContent = fmt(values[0]);
    tr.children[2].textContent = fmt(values[1]);
    tr.children[3].textContent = typeof values[0] === "number" && typeof values[1] === "number"
      ? fmt(values[1] - values[0]) : "–";
    return tr;
  }));
  const traces = [...cdfTraces(frames[0], " A"), ...cdfTraces(frames[1], " B", "dash")];
  $("compare-panel").hidden = false;
  Plotly.react("plot-compare", traces, cdfLayout(), PLOT_CONFIG);
}

// ---- start -------------------------------------------------------------------------------
async function main() {
  $("key-form").addEventListener("submit", keyEntered);
  $("key-dialog").addEventListener("cancel", (event) => event.preventDefault());
  $("job-form").addEventListener("submit", submitJob);
  $("scenario").addEventListener("change", describeScenario);
  $("add-param").addEventListener("click", () => addParamRow());
  $("jobs-prev").addEventListener("click", () => { state.jobsPage = Math.max(0, state.jobsPage - 1); refreshJobs(); });
  $("jobs-next").addEventListener("click", () => { state.jobsPage += 1; refreshJobs(); });
  $("jobs-refresh").addEventListener("click", refreshJobs);
  $("compare").addEventListener("click", compareJobs);
  requestAnimationFrame(drawLive);
  await checkHealth();
  setInterval(checkHealth, 3000);
  // asked once, before the first request that needs it (no 401 round trip)
  if (state.authRequired && !state.key) await askKey("This server needs an API key (WMDS_API_KEY).");
  for (;;) {
    try {
      await loadCatalog();
      break;
    } catch (error) {
      await new Promise((resolve) => setTimeout(resolve, 3000));
    }
  }
  await refreshJobs();
  const wanted = new URLSearchParams(location.search).get("job");
  if (wanted) {
    try { watchJob(await api(`/v1/jobs/${encodeURIComponent(wanted)}`)); } catch (error) {
      $("job-error").textContent = `job ${wanted}: ${error.message}`;
    }
  }
  document.body.dataset.ready = "1";
}

main();
