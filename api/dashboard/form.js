"use strict";
// The start form: the request it makes (stub vehicles or connection strings, the target's
// start, slots, time scale), the policy "default" would fly for it, and each refusal's
// message next to the field it is about (a 422's detail: [{loc: ["body", ...], msg}]).
const StartForm = (() => {
  const VECTORS = {
    "target-position": ["start-target-x", "start-target-y", "start-target-z"],
    "target-velocity": ["start-target-vx", "start-target-vy", "start-target-vz"],
  };
  const CONFIG_FIELDS = { target_start_position_m: "target-position",
    target_start_velocity_mps: "target-velocity" };
  const TOP_FIELDS = { policy: "policy", scenario: "scenario", vehicles: "vehicles",
    link: "vehicles", slots: "slots", time_scale: "time_scale" };
  const INPUTS = { policy: ["start-policy"], scenario: ["start-scenario"],
    vehicles: ["start-connections", "start-vehicles"], slots: ["start-slots"],
    time_scale: ["start-time-scale"], ...VECTORS };

  class Problem extends Error {
    constructor(field, message) { super(message); this.field = field; }
  }

  const connections = () => $("start-connections").value.split("\n").map((s) => s.trim())
    .filter(Boolean);

  function number(id, field) {
    const text = $(id).value.trim();  // a number input reads "" while its text is no number
    if (text === "" || !Number.isFinite(Number(text))) throw new Problem(field, "give a number");
    return Number(text);
  }

  // Three numbers, or null when all three are empty (the scenario's own value).
  function vector(field, names) {
    const texts = VECTORS[field].map((id) => $(id).value.trim());
    if (texts.every((t) => t === "")) return null;
    if (texts.some((t) => t === "" || !Number.isFinite(Number(t)))) {
      throw new Problem(field, `give all of ${names} as numbers, or none for the scenario's`);
    }
    return texts.map(Number);
  }

  // {body, problems}: the request as the form stands, and what the form itself can tell is
  // wrong with it (the service checks the rest).
  function request() {
    const problems = [];
    const attempt = (read) => {
      try { return read(); } catch (err) { if (!(err instanceof Problem)) throw err; problems.push(err); }
      return undefined;
    };
    const list = connections();
    const body = {
      scenario: $("start-scenario").value.trim() || "paper",
      vehicles: list.length ? list : { stub: attempt(() => number("start-vehicles", "vehicles")) },
      link: $("start-link").value,
      slots: attempt(() => number("start-slots", "slots")),
      time_scale: attempt(() => number("start-time-scale", "time_scale")),
    };
    const position = attempt(() => vector("target-position", "x, y, z (m)"));
    const velocity = attempt(() => vector("target-velocity", "vx, vy, vz (m/s)"));
    const config = {};
    if (position) config.target_start_position_m = position;
    if (velocity) config.target_start_velocity_mps = velocity;
    if (Object.keys(config).length) body.config = config;
    if ($("start-policy").value) body.policy = $("start-policy").value;
    return { body, problems };
  }

  // Where a 422 entry belongs: a field's name, or null (the form's general error line).
  function fieldOf(loc) {
    const [head, next] = loc[0] === "body" ? loc.slice(1) : loc;
    return head === "config" ? CONFIG_FIELDS[next] || null : TOP_FIELDS[head] || null;
  }

  // pydantic reports both forms ``vehicles`` may take; keep the one the form sent.
  function concerns(entry, body) {
    const [, head, branch] = entry.loc;
    if (head !== "vehicles" || branch === undefined) return true;
    if (branch === "StubVehicles") return !Array.isArray(body.vehicles);
    if (String(branch).startsWith("list[")) return Array.isArray(body.vehicles);
    return true;
  }

  function wording(entry) {
    const msg = entry.msg.replace(/^Value error, /, "");
    const [, head, branch, index] = entry.loc;
    const line = head === "vehicles" && String(branch).startsWith("list[") && Number.isInteger(index);
    return line ? `line ${index + 1}: ${msg}` : msg;
  }

  function clearErrors() {
    document.querySelectorAll("#start-form .field-error").forEach((p) => { p.textContent = ""; });
    document.querySelectorAll("#start-form [aria-invalid]").forEach((i) => i.removeAttribute("aria-invalid"));
    $("start-error").textContent = "";
  }

  // entries: [{field (or null), msg}]: each message under its field, the rest at the bottom.
  function showErrors(entries) {
    clearErrors();
    const general = [];
    for (const { field, msg } of entries) {
      const slot = field && document.querySelector(`#start-form .field-error[data-field="${field}"]`);
      if (!slot) { general.push(msg); continue; }
      slot.textContent = slot.textContent ? `${slot.textContent}\n${msg}` : msg;
      (INPUTS[field] || []).forEach((id) => $(id).setAttribute("aria-invalid", "true"));
    }
    $("start-error").textContent = general.join("\n");
  }

  function showRefusal(err, body) {
    if (!Array.isArray(err.detail)) { showErrors([{ field: null, msg: err.message }]); return; }
    showErrors(err.detail.filter((e) => concerns(e, body))
      .map((e) => ({ field: fieldOf(e.loc), msg: wording(e) })));
  }

  // Names what "default" flies for the form as it stands (POST /policies/default). Answers
  // can arrive out of order: only the latest question's answer is shown.
  let asked = 0;
  async function showDefault() {
    const hint = $("start-default");
    const option = $("start-policy").querySelector("option[value='']");
    const mine = ++asked;
    const { body, problems } = request();
    let text, name = null;
    if (problems.length) {
      text = `default: none for this form (${problems.map((p) => `${p.field}: ${p.message}`).join("; ")})`;
    } else {
      try {
        const pick = await api("/policies/default", { method: "POST", body: JSON.stringify(body) });
        name = pick.policy;
        text = `default: ${pick.policy} (the best judged for N = ${pick.n_uavs} ` +
          `on this geometry, flying ${pick.vehicle_response} vehicles)`;
      } catch (err) {
        if (err instanceof Unauthorized) { handle(err); return; }
        text = `default: none for this form (${err.message})`;
      }
    }
    if (mine !== asked) return;
    hint.textContent = text;
    if (option) option.textContent = name ? `default (${name})` : "default";
  }

  async function submit(event) {
    event.preventDefault();
    const { body, problems } = request();
    if (problems.length) { showErrors(problems.map((p) => ({ field: p.field, msg: p.message }))); return; }
    clearErrors();
    try {
      const mission = await api("/missions", { method: "POST", body: JSON.stringify(body) });
      await select(mission.id);
      await refreshMissions();
    } catch (err) {
      if (err instanceof Unauthorized) handle(err);
      else showRefusal(err, body);
    }
  }

  // With connection strings, N is their count.
  function followConnections() {
    const list = connections();
    $("start-vehicles").disabled = list.length > 0;
    if (list.length) $("start-vehicles").value = list.length;
  }

  function install() {
    $("start-form").addEventListener("submit", submit);
    $("start-connections").addEventListener("input", followConnections);
    const asks = ["start-scenario", "start-vehicles", "start-link", "start-connections",
      ...VECTORS["target-position"], ...VECTORS["target-velocity"]];
    for (const id of asks) $(id).addEventListener("change", () => showDefault().catch(handle));
  }

  return { install, showDefault, request };
})();
