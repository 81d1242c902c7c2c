"use strict";
// The dashboard: token, mission list, start/abort, exports, and one mission watched live.
// Vehicles are numbered from 0 everywhere (the API's ids, the CSV's uav0_..., "vehicle 0").
const API = "api/v1";
const TOKEN_KEY = "swarm-isac-token";
const $ = (id) => document.getElementById(id);

const state = {
  token: localStorage.getItem(TOKEN_KEY),
  settings: { map_tile_url: null, metrics: {} },  // GET /dashboard/settings
  selected: null,      // mission id
  records: [],         // slot records of the selected mission, in slot order
  lastSlot: 0,         // the last slot received (a reconnecting stream asks for those after)
  trails: [],          // per vehicle, [{enu, geo}] in the order heard: slots and live reports
  socket: null,
  redraw: false,
  system: null,        // the mission's system_config (bs_geodetic, bs_position_m, gamma_min_db)
  vehiclesNow: [],     // the selected mission's vehicle reports, the latest heard
  ended: false,        // the selected mission has reached a final state
};

const FINAL_STATES = ["completed", "aborted", "failed", "interrupted"];
const TRAIL_STEP_M = 0.3;  // a live report this close to the trail's last point adds nothing
const TRAIL_POINTS = 5000;

class Unauthorized extends Error {}
class ApiError extends Error {
  constructor(status, detail, message) { super(message); this.status = status; this.detail = detail; }
}

async function request(path, options = {}) {
  const headers = { Authorization: `Bearer ${state.token}`, ...(options.headers || {}) };
  if (options.body) headers["Content-Type"] = "application/json";
  const response = await fetch(`${API}${path}`, { ...options, headers });
  if (response.status === 401) throw new Unauthorized("the token was refused");
  if (!response.ok) {
    const body = response.headers.get("content-type")?.includes("json") ? await response.json() : null;
    throw new ApiError(response.status, body && body.detail, describeError(response.status, body));
  }
  return response;
}

async function api(path, options = {}) {
  const response = await request(path, options);
  return response.headers.get("content-type")?.includes("json") ? response.json() : null;
}

function describeError(status, body) {
  const detail = body && body.detail;
  if (Array.isArray(detail)) {
    return detail.map((d) => `${d.loc.filter((p) => p !== "body").join(".")}: ${d.msg}`).join("\n");
  }
  return `${status}: ${detail || "request failed"}`;
}

// --- token -------------------------------------------------------------------
function askToken(message = "") {
  $("token-error").textContent = message;
  $("token-input").value = "";
  if (!$("token-dialog").open) $("token-dialog").showModal();
}

async function useToken(token) {
  state.token = token;
  try {
    await loadPolicies();
  } catch (err) {
    if (err instanceof Unauthorized) { askToken("That token was refused; try again."); return; }
    throw err;
  }
  localStorage.setItem(TOKEN_KEY, token);
  $("token-dialog").close();
  try { state.settings = await api("/dashboard/settings"); } catch (err) { console.error(err); }
  state.redraw = true;
  await refreshMissions();
}

function handle(err) {
  if (err instanceof Unauthorized) { localStorage.removeItem(TOKEN_KEY); askToken("The token was refused."); }
  else console.error(err);
}

// --- policies and missions ---------------------------------------------------
async function loadPolicies() {
  const policies = await api("/policies");
  const select = $("start-policy");
  const byDefault = document.createElement("option");
  byDefault.value = "";  // sent as no policy: the service picks, by the rule of every command
  byDefault.textContent = "default";
  select.replaceChildren(byDefault, ...policies.map((p) => {
    const option = document.createElement("option");
    option.value = p.name;
    option.textContent = p.n_uavs ? `${p.name} (N=${p.n_uavs})` : p.name;
    return option;
  }));
  select.value = "";
  await StartForm.showDefault();
}

async function refreshMissions() {
  const page = await api("/missions?limit=50");
  const body = $("missions").tBodies[0];
  body.replaceChildren(...page.items.map((m) => {
    const row = document.createElement("tr");
    row.dataset.id = m.id;
    row.className = m.id === state.selected ? "selected" : "";
    row.title = m.reason || "";  // e.g. "waiting for EKF origin: vehicles 0, 1" in preflight
    for (const text of [m.id, m.policy, m.state, `${m.slot}/${m.slots}`]) {
      const cell = document.createElement("td");
      cell.textContent = text;
      row.appendChild(cell);
    }
    row.addEventListener("click", () => select(m.id).catch(handle));
    return row;
  }));
  if (state.selected === null && page.items.length) await select(page.items[0].id);
}

async function abortMission() {
  if (state.selected === null) return;
  try {
    await api(`/missions/${state.selected}/abort`, { method: "POST",
      body: JSON.stringify({ reason: "aborted from the dashboard" }) });
  } catch (err) { if (err instanceof Unauthorized) handle(err); else $("mission-reason").textContent = err.message; }
}

// One of the selected mission's exports, fetched with the token (a plain link cannot carry
// the Authorization header) and saved under ``filename``.
async function download(path, filename) {
  if (state.selected === null) return;
  try {
    const response = await request(`/missions/${state.selected}/${path}`);
    const link = document.createElement("a");
    link.href = URL.createObjectURL(await response.blob());
    link.download = filename(state.selected);
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 60000);
  } catch (err) { if (err instanceof Unauthorized) handle(err); else $("mission-reason").textContent = err.message; }
}

// --- the selected mission, live ----------------------------------------------
async function select(id) {
  if (state.socket) { state.socket.onclose = null; state.socket.close(); }
  Object.assign(state, { selected: id, records: [], lastSlot: 0, trails: [], vehiclesNow: [] });
  document.querySelectorAll("#missions tbody tr").forEach((r) =>
    r.classList.toggle("selected", Number(r.dataset.id) === id));
  const mission = await api(`/missions/${id}`);
  if (state.selected !== id) return;
  state.system = mission.system_config;
  showMission(mission);
  $("mission-title").textContent = `Mission ${id} - ${mission.policy}, ${mission.link}`;
  $("mission-title").dataset.slots = mission.slots;
  $("tlog-button").disabled = mission.link === "kinematic";  // in-process: no MAVLink, no log
  $("csv-button").disabled = $("report-button").disabled = false;
  openStream(id);
}

// What GET /missions/{id} says: its state, vehicles and summary.
function showMission(mission) {
  state.vehiclesNow = mission.vehicle_states || [];
  showState(mission.state, mission.reason, mission.slot, mission.slots);
  showSummary(mission.summary);
  state.redraw = true;
}

function openStream(id) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const base = location.pathname.replace(/[^/]*$/, "");
  const url = `${scheme}://${location.host}${base}${API}/missions/${id}/stream` +
    `?token=${encodeURIComponent(state.token)}&after=${state.lastSlot}`;
  const socket = new WebSocket(url);
  state.socket = socket;
  socket.onmessage = (event) => {
    if (state.selected !== id) return;
    const message = JSON.parse(event.data);
    if (message.type === "slot") {
      const record = message.record;
      state.records.push(record);
      state.lastSlot = record.slot;
      (record.uav_positions || []).forEach((p, i) =>
        extendTrail(i, p, (record.uav_geodetic || [])[i], true));
      if (record.vehicles && record.vehicles.length) state.vehiclesNow = record.vehicles;
      showState(null, null, record.slot, Number($("mission-title").dataset.slots));
    } else if (message.type === "vehicles") {
      state.vehiclesNow = message.vehicles;
      message.vehicles.forEach((v) => extendTrail(v.id, v.position_enu_m, v.geodetic, false));
    } else if (message.type === "state") {
      showState(message.state, message.reason);
      if (message.summary) showSummary(message.summary);
      if (message.final) {
        refreshMissions().catch(handle);
        api(`/missions/${id}`).then((m) => { if (state.selected === id) showMission(m); }).catch(handle);
      }
    }
    state.redraw = true;
  };
  socket.onclose = () => {  // dropped before the end: pick up after the last slot received
    if (state.selected === id && !state.ended) setTimeout(() => {
      if (state.selected === id && state.socket === socket) openStream(id);
    }, 1000);
  };
}

function extendTrail(i, enu, geo, always) {
  if (!enu || enu.some((c) => c === null)) return;
  const trail = state.trails[i] || (state.trails[i] = []);
  const last = trail[trail.length - 1];
  if (!always && last && Math.hypot(...enu.map((c, k) => c - last.enu[k])) < TRAIL_STEP_M) return;
  trail.push({ enu, geo: geo || null });
  if (trail.length > TRAIL_POINTS) trail.splice(0, trail.length - TRAIL_POINTS);
}

function showState(missionState, reason, slot, slots) {
  if (missionState !== null) {
    $("mission-state").textContent = missionState;
    $("mission-state").className = `state ${missionState}`;
    state.ended = FINAL_STATES.includes(missionState);
    $("abort-button").disabled = state.ended;
  }
  if (reason !== null && reason !== undefined) $("mission-reason").textContent = reason;
  if (slot !== undefined) $("mission-slot").textContent = `slot ${slot} / ${slots}`;
}

// Should the stream be down while the mission flies, read its vehicles from the API.
async function refreshVehicles() {
  if (state.selected === null || state.ended) return;
  if (state.socket && state.socket.readyState === WebSocket.OPEN) return;
  const id = state.selected;
  const mission = await api(`/missions/${id}`);
  if (state.selected !== id) return;
  state.vehiclesNow = mission.vehicle_states;
  state.redraw = true;
}

// Every target of a slot record; a record stored before targets were a list has one.
function targetsOf(record) {
  return record.targets || [{ truth: record.target_truth, estimate: record.target_estimate,
    pcrb_trace: record.pcrb_trace }];
}

// The K targets over the records, each its truth and estimate (points by `truth(t)` and
// `estimate(t)`): a target not in the air has no truth (null: not drawn); with tracker
// gm-phd (records with `tracks`) a target slot's estimate is a prior until a track holds it,
// so no estimates: the confirmed tracks stand for them (tracksOf).
function targetPaths(recs, k, truth, estimate) {
  const gmphd = recs.length > 0 && Array.isArray(recs[recs.length - 1].tracks);
  return Array.from({ length: k }, (_, j) => ({
    truth: recs.map((r) => (targetsOf(r)[j].in_air === false ? null : truth(targetsOf(r)[j]))),
    estimate: gmphd ? [] : recs.map((r) => estimate(targetsOf(r)[j])),
  }));
}

// The last slot's confirmed tracks (gm-phd; none otherwise), each its label, existence and
// its path (points by `point(track)`) over the slots that held it: a deleted track is gone.
function tracksOf(recs, point) {
  const now = recs.length ? recs[recs.length - 1].tracks : null;
  if (!Array.isArray(now)) return [];
  return now.map((t) => ({ label: t.label, existence: t.existence, slot: t.target_slot,
    trail: recs.flatMap((r) => (r.tracks || []).filter((u) => u.label === t.label).map(point)) }));
}

function draw() {
  if (state.redraw && state.system) {
    state.redraw = false;
    const recs = state.records;
    const now = state.vehiclesNow;
    const n = Math.max(recs.length ? recs[recs.length - 1].uav_positions.length : 0, now.length,
      state.trails.length);
    const k = recs.length ? targetsOf(recs[recs.length - 1]).length : 0;
    const trail = (i, key, current) => [...(state.trails[i] || []).map((p) => p[key]), current]
      .filter((p) => p && p.every((c) => c !== null));
    GeoMap.draw($("map"), {
      bs: state.system.bs_geodetic,
      vehicles: Array.from({ length: n }, (_, i) => {
        const v = now[i] || { id: i, phase: "" };
        const path = trail(i, "geo", v.geodetic);
        return { id: v.id, phase: v.phase, height_m: v.height_m, trail: path,
          geodetic: path[path.length - 1] };
      }),
      targets: targetPaths(recs, k, (t) => t.truth_geodetic, (t) => t.estimate_geodetic),
      tracks: tracksOf(recs, (t) => t.geodetic),
    }, state.settings.map_tile_url);
    Plots.drawScene($("view-side"), [0, 2], {
      bs: state.system.bs_position_m,
      uavTrails: Array.from({ length: n }, (_, i) => trail(i, "enu", (now[i] || {}).position_enu_m)),
      targets: targetPaths(recs, k, (t) => t.truth.slice(0, 3), (t) => t.estimate.slice(0, 3)),
      tracks: tracksOf(recs, (t) => t.state.slice(0, 3)),
    });
    const perTarget = k > 1 ? Array.from({ length: k }, (_, j) => ({
      name: `target ${j}`, points: recs.map((r) => [r.slot, targetsOf(r)[j].pcrb_trace]) })) : [];
    Plots.drawChart($("chart-pcrb"), [
      { name: k > 1 ? "sum" : "pcrb", points: recs.map((r) => [r.slot, r.pcrb_trace]) },
      ...perTarget],
      { log: true, yLabel: k > 1 ? "trace(PCRB), m² + (m/s)²: sum, per target" : "trace(PCRB), m² + (m/s)²" });
    Plots.drawChart($("chart-sinr"), Array.from({ length: n }, (_, i) => ({
      name: `UAV ${i}`, points: recs.map((r) => [r.slot, r.sinr_comm_db[i]]) })),
      { yLabel: "SINR (dB)", refValue: state.system.gamma_min_db });
    showVehicles(now.length ? now : (recs.length ? recs[recs.length - 1].vehicles : []));
  }
  requestAnimationFrame(draw);
}

const fixed = (x, digits) => (x === null || x === undefined ? "-" : x.toFixed(digits));

function showVehicles(vehicles) {
  $("vehicles").tBodies[0].replaceChildren(...vehicles.map((v) => {
    const row = document.createElement("tr");
    row.dataset.vehicle = v.id;
    row.dataset.phase = v.phase || "";
    const [lat, lon, alt] = v.geodetic || [null, null, null];
    const age = v.link_age_s === null || v.link_age_s === undefined ? "" : `, ${v.link_age_s.toFixed(1)}`;
    const battery = v.battery_pct === null || v.battery_pct === undefined ? "-"
      : `${v.battery_pct.toFixed(0)} %` + (v.battery_v ? `, ${v.battery_v.toFixed(1)} V` : "");
    const cells = [v.id, v.phase || "-", v.mode, v.armed ? "yes" : "no",
      `${v.connected ? "ok" : "silent"}${age}`, fixed(lat, 6), fixed(lon, 6), fixed(v.height_m, 1),
      fixed(alt, 1), battery, v.left_mission || (v.lost ? "lost" : "")];
    cells.forEach((text, c) => {
      const cell = document.createElement("td");
      if (c === 1) {
        const badge = document.createElement("span");
        badge.className = `phase ${v.phase || ""}`;
        badge.textContent = text;
        cell.appendChild(badge);
      } else cell.textContent = text;
      if (c === 4) cell.className = v.connected ? "" : "bad";
      row.appendChild(cell);
    });
    return row;
  }));
}

// The summary's metrics, each with its unit and (on hover) what it measures.
function showSummary(summary) {
  const metrics = state.settings.metrics || {};
  const keys = summary ? Object.keys(metrics).filter((key) => key in summary) : [];
  $("summary").tBodies[0].replaceChildren(...keys.map((key) => {
    const row = document.createElement("tr");
    row.dataset.metric = key;
    row.title = metrics[key].meaning;
    const value = summary[key];
    const text = typeof value === "number" ? String(+value.toPrecision(4))
      : typeof value === "boolean" ? (value ? "yes" : "no") : value === null ? "-" : String(value);
    for (const cellText of [key, text, metrics[key].unit]) {
      const cell = document.createElement("td");
      cell.textContent = cellText;
      row.appendChild(cell);
    }
    return row;
  }));
}

// --- start -------------------------------------------------------------------
window.addEventListener("DOMContentLoaded", () => {
  $("token-form").addEventListener("submit", (event) => {
    event.preventDefault();
    useToken($("token-input").value.trim()).catch(handle);
  });
  $("forget-token").addEventListener("click", () => { localStorage.removeItem(TOKEN_KEY); askToken(); });
  StartForm.install();
  $("abort-button").addEventListener("click", abortMission);
  $("tlog-button").addEventListener("click", () => download("tlog", (id) => `mission-${id}-tlogs.zip`));
  $("csv-button").addEventListener("click", () => download("telemetry.csv", (id) => `mission-${id}.csv`));
  $("report-button").addEventListener("click",
    () => download("report.html", (id) => `mission-${id}-report.html`));
  setInterval(() => { if (state.token && !$("token-dialog").open) refreshMissions().catch(handle); }, 2000);
  setInterval(() => { if (state.token && !$("token-dialog").open) refreshVehicles().catch(handle); }, 1000);
  requestAnimationFrame(draw);

  const fromLink = new URLSearchParams(location.hash.slice(1)).get("token");
  if (fromLink) history.replaceState(null, "", location.pathname);
  if (fromLink || state.token) useToken(fromLink || state.token).catch(handle);
  else askToken();
});
