// WMDS dashboard: submit a job, watch its live frames, read its results, compare two jobs.
// Plain browser JavaScript, no build step; plotting with the plotly.min.js bundle that the
// server serves from its installed `plotly` Python package (/vendor/plotly.min.js).
"use strict";

const KEY_STORE = "wmds_api_key";
const WINDOW_S = 10; // rolling window of the live time plots, s
const MAX_DRAWS_PER_S = 50; // the stream's frame rate: drawing faster shows nothing new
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
    roll: [], pitch: [], x: [], y: [], util: [0, 0, 0], all: [], start: null, duration: null,
    dirty: false, lastDraw: 0, drawStamps: [], ended: false };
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
    if (event.code === 1008) { // wrong or missing token
      banner("Wrong API key: the live stream was refused (close 1008).");
      sessionStorage.removeItem(KEY_STORE);
      state.key = null;
      await askKey("The server rejected this API key for the live stream.");
      banner("");
      if (!live.ended) openStream(jobId);
    } else if (event.code !== 1000 && !live.ended) {
      await checkHealth();
      if (state.serverUp) $("job-error").textContent = `stream closed: ${event.code} ${event.reason}`;
    }
  };
}

function onFrame(live, f) {
  window.wmdsStats.framesReceived += 1;
  if (live.start === null) live.start = [f.x, f.y];
  if (f.duration_s != null) live.duration = f.duration_s;
  live.t.push(f.t);
  for (const [axis] of AXES) { live.ref[axis].push(f[`${axis}_ref`]); live.sim[axis].push(f[axis]); }
  live.roll.push(f.roll_tilt);
  live.pitch.push(f.pitch_tilt);
  live.x.push(f.x);
  live.y.push(f.y);
  if (f.util_0 !== undefined) live.util = [f.util_0, f.util_1, f.util_2];
  live.all.push(f);
  live.pending = (live.pending || 0) + 1;
  if (live.x.length > PATH_POINTS) { // thin the older half of the floor path
    const half = Math.floor(PATH_POINTS / 2);
    live.x = live.x.filter((_, i) => i >= half || i % 2 === 0);
    live.y = live.y.filter((_, i) => i >= half || i % 2 === 0);
  }
  if (live.job.status !== "running" && !live.ended) { live.job.status = "running"; setStatus("running"); }
  live.dirty = true;
}

async function onEnd(live, msg) {
  live.ended = true;
  live.dirty = true;
  live.job.status = msg.status;
  setStatus(msg.status);
  $("job-error").textContent = msg.error || "";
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

function initLivePlots(job) {
  const accelTraces = [];
  AXES.forEach(([, label], i) => {
    const ax = i === 0 ? "" : String(i + 1);
    accelTraces.push({ x: [], y: [], name: `${label.split(" [")[0]} reference`, xaxis: `x${ax}`,
      yaxis: `y${ax}`, line: { color: "#1f77b4", width: 1.5 }, legendgroup: "ref",
      showlegend: i === 0, hoverinfo: "skip" });
    accelTraces.push({ x: [], y: [], name: "simulated", xaxis: `x${ax}`, yaxis: `y${ax}`,
      line: { color: "#ff7f0e", width: 1.5 }, legendgroup: "sim", showlegend: i === 0,
      hoverinfo: "skip" });
  });
  accelTraces[0].name = "reference";
  accelTraces.push({ x: [], y: [], name: "cabin roll (ay tilt)", xaxis: "x4", yaxis: "y4",
    line: { color: "#2ca02c", width: 1.5 }, hoverinfo: "skip" });
  accelTraces.push({ x: [], y: [], name: "cabin pitch (ax tilt)", xaxis: "x4", yaxis: "y4",
    line: { color: "#9467bd", width: 1.5 }, hoverinfo: "skip" });
  const layout = { margin: { l: 55, r: 10, t: 25, b: 35 }, showlegend: true,
    legend: { orientation: "h", y: 1.06 }, grid: { rows: 4, columns: 1, pattern: "independent" },
    xaxis4: { title: { text: "t [s]" } }, datarevision: 0, uirevision: "live" };
  AXES.forEach(([, label], i) => { layout[`yaxis${i === 0 ? "" : i + 1}`] = { title: { text: label } }; });
  layout.yaxis4 = { title: { text: "tilt [deg]" } };
  Plotly.react("plot-accel", accelTraces, layout, PLOT_CONFIG);

  const limit = job.spec.params["workspace.limit_m"];
  state.live.limit = limit == null ? null : Number(limit);
  Plotly.react("plot-floor", [
    { x: [], y: [], name: "WMDS path", mode: "lines", line: { color: "#1f77b4" }, hoverinfo: "skip" },
    { x: [], y: [], name: "start", mode: "markers", marker: { color: "#000", size: 9, symbol: "circle" } },
    { x: [], y: [], name: "now", mode: "markers", marker: { color: "#ff7f0e", size: 10, symbol: "diamond" } },
  ], { margin: { l: 45, r: 10, t: 30, b: 35 }, title: { text: "hall floor", font: { size: 13 } },
    xaxis: { title: { text: "x [m]" } }, yaxis: { title: { text: "y [m]" }, scaleanchor: "x" },
    legend: { orientation: "h", y: -0.2 }, shapes: [], datarevision: 0, uirevision: "floor",
    annotations: state.live.limit === null ? [{ text: "no hall limit set", showarrow: false,
      xref: "paper", yref: "paper", x: 1, y: 1, xanchor: "right" }] : [] }, PLOT_CONFIG);

  Plotly.react("plot-util", [{ type: "bar", x: ["wheel 0", "wheel 1", "wheel 2"], y: [0, 0, 0],
    marker: { color: ["#2ca02c", "#2ca02c", "#2ca02c"] }, hoverinfo: "y" }],
  { margin: { l: 45, r: 10, t: 30, b: 25 }, title: { text: "friction utilisation |F|/Fz", font: { size: 13 } },
    yaxis: { range: [0, 1.1] }, shapes: [{ type: "line", xref: "paper", x0: 0, x1: 1, y0: 1, y1: 1,
      line: { color: "#b3261e", dash: "dot" } }], datarevision: 0 }, PLOT_CONFIG);
  $("job-progress").value = 0;
  $("progress-text").textContent = "";
}

function drawLive(now) {
  requestAnimationFrame(drawLive);
  const live = state.live;
  if (!live || !live.dirty || now - live.lastDraw < 1000 / MAX_DRAWS_PER_S - 2) return;
  const t0 = performance.now();
  live.dirty = false;
  live.lastDraw = now;
  const from = windowStart(live);
  let i0 = live.t.length - 1;
  while (i0 > 0 && live.t[i0 - 1] >= from) i0 -= 1;
  const t = live.t.slice(Math.max(0, i0));
  const accel = document.getElementById("plot-accel");
  const data = accel.data;
  AXES.forEach(([axis], i) => {
    data[2 * i].x = t; data[2 * i].y = live.ref[axis].slice(i0);
    data[2 * i + 1].x = t; data[2 * i + 1].y = live.sim[axis].slice(i0);
  });
  const deg = 180 / Math.PI;
  data[6].x = t; data[6].y = live.roll.slice(i0).map((v) => v * deg);
  data[7].x = t; data[7].y = live.pitch.slice(i0).map((v) => v * deg);
  const range = [from, Math.max(from + WINDOW_S, t.length ? t[t.length - 1] : WINDOW_S)];
  for (const name of ["xaxis", "xaxis2", "xaxis3", "xaxis4"]) {
    accel.layout[name] = { ...(accel.layout[name] || {}), range };
  }
  accel.layout.datarevision += 1;
  Plotly.react(accel, data, accel.layout);

  const floor = document.getElementById("plot-floor");
  const fd = floor.data;
  fd[0].x = live.x; fd[0].y = live.y;
  if (live.start) { fd[1].x = [live.start[0]]; fd[1].y = [live.start[1]]; }
  if (live.x.length) { fd[2].x = [live.x[live.x.length - 1]]; fd[2].y = [live.y[live.y.length - 1]]; }
  if (live.start && live.limit !== null && floor.layout.shapes.length === 0) {
    const [sx, sy] = live.start;
    const r = live.limit;
    floor.layout.shapes = [{ type: "circle", x0: sx - r, x1: sx + r, y0: sy - r, y1: sy + r,
      line: { color: "#b3261e", dash: "dash" }, name: "hall limit" }];
    floor.layout.annotations = [{ text: `hall limit ${r} m`, showarrow: false, x: sx, y: sy + r,
      yanchor: "bottom", font: { color: "#b3261e" } }];
  }
  floor.layout.datarevision += 1;
  Plotly.react(floor, fd, floor.layout);

  const util = document.getElementById("plot-util");
  util.data[0].y = live.util.slice();
  util.data[0].marker.color = live.util.map((u) => (u > 0.9 ? "#b3261e" : u > 0.7 ? "#e6a700" : "#2ca02c"));
  util.layout.datarevision += 1;
  Plotly.react(util, util.data, util.layout);

  if (live.duration && t.length) {
    const p = Math.min(1, live.t[live.t.length - 1] / live.duration);
    $("job-progress").value = live.ended && live.job.status === "succeeded" ? 1 : p;
    $("progress-text").textContent = `${live.t[live.t.length - 1].toFixed(2)} / ${live.duration} s`;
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
