"use strict";
// The dashboard: token, mission list, start/abort, and one mission watched live.
const API = "api/v1";
const TOKEN_KEY = "swarm-isac-token";
const $ = (id) => document.getElementById(id);

const state = {
  token: localStorage.getItem(TOKEN_KEY),
  selected: null,      // mission id
  records: [],         // slot records of the selected mission, in slot order
  socket: null,
  redraw: false,
  gammaMinDb: null,    // the mission's SINR threshold, dB
  bsPosition: null,    // the mission's BS, ENU m
  vehiclesNow: [],     // the selected mission's vehicles as GET /missions/{id} last said
  ended: false,        // the selected mission has reached a final state
};

const FINAL_STATES = ["completed", "aborted", "failed", "interrupted"];

class Unauthorized extends Error {}

async function api(path, options = {}) {
  const headers = { Authorization: `Bearer ${state.token}`, ...(options.headers || {}) };
  if (options.body) headers["Content-Type"] = "application/json";
  const response = await fetch(`${API}${path}`, { ...options, headers });
  if (response.status === 401) throw new Unauthorized("the token was refused");
  const body = response.headers.get("content-type")?.includes("json") ? await response.json() : null;
  if (!response.ok) throw new Error(describeError(response.status, body));
  return body;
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
  await showDefaultPolicy();
}

// The start form's request as it stands (policy left out when "default" is chosen).
function startRequest() {
  const body = {
    scenario: $("start-scenario").value.trim() || "paper",
    vehicles: { stub: Number($("start-vehicles").value) },
    link: $("start-link").value,
    slots: Number($("start-slots").value),
    time_scale: Number($("start-time-scale").value),
  };
  if ($("start-policy").value) body.policy = $("start-policy").value;
  return body;
}

// Names what "default" flies for the form's N, scenario and link (POST /policies/default).
// Answers can arrive out of order: only the latest question's answer is shown.
let defaultAsked = 0;
async function showDefaultPolicy() {
  const hint = $("start-default");
  const asked = ++defaultAsked;
  let text;
  try {
    const pick = await api("/policies/default",
      { method: "POST", body: JSON.stringify(startRequest()) });
    text = `default: ${pick.policy} (the best judged for N = ${pick.n_uavs} ` +
      `on this geometry, flying ${pick.vehicle_response} vehicles)`;
  } catch (err) {
    if (err instanceof Unauthorized) { handle(err); return; }
    text = `default: none for this form (${err.message})`;
  }
  if (asked === defaultAsked) hint.textContent = text;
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

async function startMission(event) {
  event.preventDefault();
  $("start-error").textContent = "";
  const body = startRequest();
  try {
    const mission = await api("/missions", { method: "POST", body: JSON.stringify(body) });
    await select(mission.id);
    await refreshMissions();
  } catch (err) {
    if (err instanceof Unauthorized) handle(err);
    else $("start-error").textContent = err.message;
  }
}

async function abortMission() {
  if (state.selected === null) return;
  try {
    await api(`/missions/${state.selected}/abort`, { method: "POST",
      body: JSON.stringify({ reason: "aborted from the dashboard" }) });
  } catch (err) { if (err instanceof Unauthorized) handle(err); else $("mission-reason").textContent = err.message; }
}

// The selected mission's MAVLink logs (GET /missions/{id}/tlog, a zip of vehicle-I.tlog);
// fetched with the token, since a plain link cannot carry the Authorization header.
async function downloadFlightLog() {
  if (state.selected === null) return;
  const id = state.selected;
  try {
    const response = await fetch(`${API}/missions/${id}/tlog`,
      { headers: { Authorization: `Bearer ${state.token}` } });
    if (response.status === 401) throw new Unauthorized("the token was refused");
    if (!response.ok) {
      const body = response.headers.get("content-type")?.includes("json") ? await response.json() : null;
      throw new Error(describeError(response.status, body));
    }
    const link = document.createElement("a");
    link.href = URL.createObjectURL(await response.blob());
    link.download = `mission-${id}-tlogs.zip`;
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 60000);
  } catch (err) { if (err instanceof Unauthorized) handle(err); else $("mission-reason").textContent = err.message; }
}

// --- the selected mission, live ----------------------------------------------
async function select(id) {
  if (state.socket) { state.socket.onclose = null; state.socket.close(); }
  state.selected = id;
  state.records = [];
  document.querySelectorAll("#missions tbody tr").forEach((r) =>
    r.classList.toggle("selected", Number(r.dataset.id) === id));
  const mission = await api(`/missions/${id}`);
  state.vehiclesNow = mission.vehicle_states;
  state.ended = FINAL_STATES.includes(mission.state);
  state.redraw = true;
  state.gammaMinDb = mission.system_config.gamma_min_db;
  state.bsPosition = mission.system_config.bs_position_m;
  showState(mission.state, mission.reason, mission.slot, mission.slots);
  $("mission-title").textContent = `Mission ${id} - ${mission.policy}, ${mission.link}`;
  $("tlog-button").disabled = mission.link === "kinematic";  // in-process: no MAVLink, no log
  $("mission-title").dataset.slots = mission.slots;
  openStream(id);
}

function openStream(id) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const base = location.pathname.replace(/[^/]*$/, "");
  const url = `${scheme}://${location.host}${base}${API}/missions/${id}/stream?token=${encodeURIComponent(state.token)}`;
  const socket = new WebSocket(url);
  state.socket = socket;
  socket.onmessage = (event) => {
    if (state.selected !== id) return;
    const message = JSON.parse(event.data);
    if (message.type === "slot") {
      state.records.push(message.record);
      state.vehiclesNow = message.record.vehicles;
      showState(null, null, message.record.slot, Number($("mission-title").dataset.slots));
      state.redraw = true;
    } else if (message.type === "state") {
      showState(message.state, message.reason);
      if (message.final) refreshMissions().catch(handle);
    }
  };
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

// The vehicles between slots too (taking off, returning): poll the mission while it flies.
async function refreshVehicles() {
  if (state.selected === null || state.ended) return;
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

function draw() {
  if (state.redraw) {
    state.redraw = false;
    const recs = state.records;
    const now = state.vehiclesNow.map((v) => v.position_enu_m);
    const n = Math.max(recs.length ? recs[recs.length - 1].uav_positions.length : 0, now.length);
    const k = recs.length ? targetsOf(recs[recs.length - 1]).length : 0;
    const scene = {
      bs: state.bsPosition,
      uavTrails: Array.from({ length: n }, (_, i) => [...recs.map((r) => r.uav_positions[i]), now[i]]
        .filter((p) => p && p.every((c) => c !== null))),
      targets: Array.from({ length: k }, (_, j) => ({
        truth: recs.map((r) => targetsOf(r)[j].truth.slice(0, 3)),
        estimate: recs.map((r) => targetsOf(r)[j].estimate.slice(0, 3)),
      })),
    };
    Plots.drawScene($("view-top"), [0, 1], scene);
    Plots.drawScene($("view-side"), [0, 2], scene);
    const perTarget = k > 1 ? Array.from({ length: k }, (_, j) => ({
      name: `t${j + 1}`, points: recs.map((r) => [r.slot, targetsOf(r)[j].pcrb_trace]) })) : [];
    Plots.drawChart($("chart-pcrb"), [
      { name: k > 1 ? "sum" : "pcrb", points: recs.map((r) => [r.slot, r.pcrb_trace]) },
      ...perTarget],
      { log: true, yLabel: k > 1 ? "trace(PCRB): sum, per target" : "trace(PCRB)" });
    Plots.drawChart($("chart-sinr"), Array.from({ length: n }, (_, i) => ({
      name: `u${i + 1}`, points: recs.map((r) => [r.slot, r.sinr_comm_db[i]]) })),
      { yLabel: "SINR (dB)", refValue: state.gammaMinDb });
    showVehicles(state.vehiclesNow.length ? state.vehiclesNow
      : (recs.length ? recs[recs.length - 1].vehicles : []));
  }
  requestAnimationFrame(draw);
}

function showVehicles(vehicles) {
  $("vehicles").tBodies[0].replaceChildren(...vehicles.map((v) => {
    const row = document.createElement("tr");
    const out = v.left_mission || (v.lost ? "lost" : "");  // why it is out of the mission
    for (const text of [v.id, v.connected ? "yes" : "no", v.armed ? "yes" : "no", v.mode, out]) {
      const cell = document.createElement("td");
      cell.textContent = text;
      row.appendChild(cell);
    }
    return row;
  }));
}

// --- start -------------------------------------------------------------------
$("token-form").addEventListener("submit", (event) => {
  event.preventDefault();
  useToken($("token-input").value.trim()).catch(handle);
});
$("forget-token").addEventListener("click", () => { localStorage.removeItem(TOKEN_KEY); askToken(); });
$("start-form").addEventListener("submit", startMission);
for (const id of ["start-scenario", "start-vehicles", "start-link"]) {
  $(id).addEventListener("change", () => showDefaultPolicy().catch(handle));
}
$("abort-button").addEventListener("click", abortMission);
$("tlog-button").addEventListener("click", downloadFlightLog);
setInterval(() => { if (state.token && !$("token-dialog").open) refreshMissions().catch(handle); }, 2000);
setInterval(() => { if (state.token && !$("token-dialog").open) refreshVehicles().catch(handle); }, 1000);
requestAnimationFrame(draw);

const fromLink = new URLSearchParams(location.hash.slice(1)).get("token");
if (fromLink) history.replaceState(null, "", location.pathname);
if (fromLink || state.token) useToken(fromLink || state.token).catch(handle);
else askToken();
