// Set-up tabs: vessels and targets, criteria per berth, webhooks (with a test button), users.

import {
  addAllowlist, createUser, createVessel, createWebhook, deleteAllowlist, deleteVessel, deleteWebhook, getCriteria,
  listAllowlist, listBerths, listPresets, listUsers, listVessels, listWebhooks, putCriteria, testWebhook, updateUser,
  webhookDeliveries,
} from "../resources.js";
import { clear, demoBadge, errorBox, fmt, h, select, spinner, table } from "../dom.js";
import { DOFS, UNITS } from "../plots.js";
import { attempt } from "./setup.js";

export function render(tab, el) {
  const tabs = { vessels: vesselsTab, criteria: criteriaTab, webhooks: webhooksTab, users: usersTab };
  if (!tabs[tab]) return clear(el, errorBox(`there is no set-up tab ${tab}`));
  return tabs[tab](el);
}

// ---------------------------------------------------------------- vessels
async function vesselsTab(el) {
  const vessels = await listVessels();
  const msg = h("div", { "aria-live": "polite" });
  const name = h("input", { id: "vessel-name", maxlength: 200, placeholder: "(the vessel.json's name)" });
  const scale = h("input", { id: "vessel-scale", type: "number", step: "any", min: 1, value: 1 });
  const file = h("input", { id: "vessel-file", type: "file", accept: ".json" });
  const meshes = h("input", { id: "vessel-meshes", type: "file", multiple: true, accept: ".obj,.ply" });
  const cubes = h("div", { id: "vessel-cubes" });
  const addCube = () => cubes.append(cubeRow(cubes.children.length + 1));
  addCube();
  const form = h("form", { class: "stack panel", onsubmit: async (e) => {
    e.preventDefault();
    let doc;
    try {
      doc = file.files[0] ? JSON.parse(await file.files[0].text()) : { name: name.value.trim(), scale: Number(scale.value) || 1, targets: readCubes(cubes) };
    } catch (err) {
      clear(msg, errorBox(`the vessel.json file is not valid JSON: ${err.message}`));
      return;
    }
    if (name.value.trim()) doc.name = name.value.trim();
    if (!file.files[0] || scale.value !== "1") doc.scale = Number(scale.value) || doc.scale || 1;
    if (await attempt(msg, () => createVessel(doc, [...meshes.files]), `vessel ${doc.name} added`)) vesselsTab(el);
  } }, h("h2", {}, "Add a vessel"),
  h("div", { class: "row" }, h("label", { for: "vessel-name" }, "Name", name), h("label", { for: "vessel-scale" }, "Scale N of 1:N (1 = full size)", scale)),
  h("label", { for: "vessel-file" }, "vessel.json (its targets; or describe cuboid targets below)", file),
  h("label", { for: "vessel-meshes" }, "Meshes the vessel.json names (OBJ/PLY, optional)", meshes),
  h("fieldset", {}, h("legend", {}, "Cuboid targets: size and placement in vessel axes (x forward, y port, z up; m, deg)"), cubes,
    h("button", { type: "button", onclick: addCube }, "Another cuboid")),
  h("div", {}, h("button", { type: "submit", class: "primary" }, "Add vessel")), msg);
  clear(el, table(vessels, [
    { label: "Vessel", value: (v) => h("span", {}, v.name, " ", demoBadge(v)) },
    { label: "Scale", value: (v) => (v.scale && v.scale !== 1 ? `1:${v.scale}` : "full size") },
    { label: "Targets", value: (v) => (v.targets || []).map((t) => `${t.name} (${t.kind}, ${t.n_points} points, ${t.measured_by})`).join("; ") },
    { label: "", value: (v) => h("button", { type: "button", class: "danger", onclick: async () => {
      if (confirm(`Delete vessel ${v.name}?`) && await attempt(msg, () => deleteVessel(v.id))) vesselsTab(el);
    } }, "Delete") },
  ]), form);
}

function cubeRow(n) {
  const num = (label, value) => h("label", {}, label, h("input", { type: "number", step: "any", value, style: "width:6rem", "data-field": label }));
  return h("div", { class: "row cube-row" }, h("label", {}, "Name", h("input", { value: `cube_${n}`, "data-field": "name", style: "width:8rem" })),
    num("L", 0.08), num("W", 0.08), num("H", 0.08), num("x", 0), num("y", 0), num("z", 0), num("roll", 0), num("pitch", 0), num("yaw", 0));
}

function readCubes(container) {
  return [...container.querySelectorAll(".cube-row")].map((row) => {
    const v = (f) => row.querySelector(`[data-field="${f}"]`).value;
    return { name: v("name"), kind: "cuboid", size: ["L", "W", "H"].map((f) => Number(v(f))),
      position: ["x", "y", "z"].map((f) => Number(v(f))), rpy_deg: ["roll", "pitch", "yaw"].map((f) => Number(v(f))) };
  });
}

// ---------------------------------------------------------------- criteria
const STATISTICS = [["peak_to_peak", "peak-to-peak"], ["zero_to_peak", "zero-to-peak"], ["significant_amplitude", "significant amplitude"]];
const SETTINGS = [["warning_fraction", "warning at (fraction of the limit)"], ["window_s", "window, s"], ["hold_s", "hold before raising, s"],
  ["clear_hold_s", "hold before clearing, s"], ["hysteresis", "hysteresis (fraction)"], ["no_data_timeout_s", "no data after, s"], ["min_coverage", "window coverage needed"]];

async function criteriaTab(el) {
  const berths = await listBerths();
  if (!berths.length) return clear(el, h("p", {}, "Add a berth first."));
  const wanted = new URLSearchParams(location.hash.split("?")[1] || "").get("berth");
  const berthSel = select(berths.map((b) => [b.id, b.name]), wanted || berths[0].id, { id: "crit-berth", "aria-label": "berth" });
  const area = h("div", {});
  const presets = await listPresets().catch(() => []);
  const show = async () => {
    clear(area, spinner());
    try {
      clear(area, criteriaForm(Number(berthSel.value), await getCriteria(berthSel.value), presets, show));
    } catch (err) {
      clear(area, errorBox(err));
    }
  };
  berthSel.addEventListener("change", show);
  clear(el, h("label", { class: "inline", for: "crit-berth" }, "Berth", berthSel),
    h("p", { class: "muted small" }, "Limits and durations are prototype values (a 1:N model is judged by Froude's law)."), area);
  show();
}

function criteriaForm(berthId, current, presets, refresh) {
  const msg = h("div", { "aria-live": "polite" });
  const presetSel = select([["", "no preset"], ...presets.map((p) => [p.key, p.key])], current.preset || "", { id: "crit-preset" });
  const rows = DOFS.map((dof) => {
    const override = current.overrides ? current.overrides[dof] : undefined;
    const effective = current.criteria ? current.criteria[dof] : null;
    const limit = h("input", { type: "number", step: "any", min: 0, style: "width:8rem", "aria-label": `${dof} limit`, id: `crit-${dof}`,
      value: override === undefined ? "" : typeof override === "number" ? override : override && override.limit });
    const stat = select([["", "(preset's)"], ...STATISTICS], override && override.statistic ? override.statistic : "", { "aria-label": `${dof} statistic` });
    return { dof, limit, stat, effective };
  });
  const settingInputs = SETTINGS.map(([key, label]) => ({ key, input: h("input", { type: "number", step: "any", style: "width:8rem", id: `crit-set-${key}`,
    value: current.settings_set && current.settings_set[key] !== undefined ? current.settings_set[key] : "",
    placeholder: current.settings ? String(current.settings[key]) : "" }), label }));
  const save = async (e) => {
    e.preventDefault();
    const overrides = {};
    for (const r of rows) {
      if (r.limit.value === "") continue;
      overrides[r.dof] = r.stat.value ? { limit: Number(r.limit.value), statistic: r.stat.value } : Number(r.limit.value);
    }
    const settings = {};
    for (const s of settingInputs) if (s.input.value !== "") settings[s.key] = Number(s.input.value);
    if (await attempt(msg, () => putCriteria(berthId, { preset: presetSel.value || null, overrides, settings }), "criteria saved")) setTimeout(refresh, 800);
  };
  return h("form", { class: "panel", onsubmit: save },
    h("label", { for: "crit-preset" }, "PIANC preset", presetSel),
    h("h3", {}, "Per DOF (empty: the preset's)"),
    table(rows, [
      { label: "DOF", value: (r) => `${r.dof} (${UNITS[r.dof]})` },
      { label: "in force", value: (r) => (r.effective ? `${fmt(r.effective.limit, 3)} ${r.effective.statistic.replace(/_/g, " ")}` : "none") },
      { label: "limit", value: (r) => r.limit }, { label: "statistic", value: (r) => r.stat },
    ]),
    h("h3", {}, "Alarm settings (empty: the default shown)"),
    h("div", { class: "grid cols-2" }, settingInputs.map((s) => h("label", { for: s.input.id }, s.label, s.input))),
    h("div", { style: "margin-top:0.8rem" }, h("button", { type: "submit", class: "primary" }, "Save criteria")), msg);
}

// ---------------------------------------------------------------- webhooks
const EVENT_TYPES = ["motion.no_data", "motion.normal", "motion.warning", "motion.alarm", "motion.acknowledged", "webhook.test"];

async function webhooksTab(el) {
  const [hooks, berths, allowed] = await Promise.all([listWebhooks(), listBerths(), listAllowlist()]);
  const msg = h("div", { "aria-live": "polite" });
  const url = h("input", { id: "hook-url", required: true, placeholder: "https://scada.example/hooks/vesselmotion", size: 50 });
  const berthSel = select([["", "every berth"], ...berths.map((b) => [b.id, b.name])], "", { id: "hook-berth" });
  const types = EVENT_TYPES.map((t) => h("label", { class: "inline" }, h("input", { type: "checkbox", value: t }), t));
  const description = h("input", { id: "hook-description" });
  const form = h("form", { class: "stack panel", onsubmit: async (e) => {
    e.preventDefault();
    const body = { url: url.value.trim(), berth_id: berthSel.value ? Number(berthSel.value) : null, description: description.value.trim() || null,
      event_types: types.map((l) => l.firstChild).filter((c) => c.checked).map((c) => c.value) };
    let created;
    if (await attempt(msg, async () => { created = await createWebhook(body); })) {
      await webhooksTab(el);
      el.append(h("div", { class: "panel", role: "alert" }, h("p", {}, h("strong", {}, "Signing secret (shown once — store it now): ")),
        h("pre", { class: "mono", id: "hook-secret" }, created.secret)));
    }
  } }, h("h2", {}, "Add a webhook"), h("label", { for: "hook-url" }, "URL", url), h("label", { for: "hook-berth" }, "Berth", berthSel),
  h("fieldset", { class: "row" }, h("legend", {}, "Events (none ticked: all)"), types),
  h("label", { for: "hook-description" }, "Description", description), h("div", {}, h("button", { type: "submit", class: "primary" }, "Add webhook")), msg);
  const deliveries = h("div", { id: "hook-deliveries" });
  clear(el, table(hooks, [
    { label: "URL", value: (w) => h("span", { class: "mono small" }, w.url) },
    { label: "Berth", value: (w) => (w.berth_id ? (berths.find((b) => b.id === w.berth_id) || {}).name || w.berth_id : "every berth") },
    { label: "Events", value: (w) => (w.event_types.length ? w.event_types.join(", ") : "all") },
    { label: "State", value: (w) => (w.active ? "active" : h("span", { class: "s-alarm" }, `disabled${w.disabled_reason ? `: ${w.disabled_reason}` : ""}`)) },
    { label: "", value: (w) => h("div", { class: "row" },
      h("button", { type: "button", onclick: async () => {
        if (await attempt(msg, () => testWebhook(w.id), `test event queued for ${w.url}`)) showDeliveries(deliveries, w);
      } }, "Send a test"),
      h("button", { type: "button", onclick: () => showDeliveries(deliveries, w) }, "Deliveries"),
      h("button", { type: "button", class: "danger", onclick: async () => {
        if (confirm(`Delete the webhook to ${w.url}?`) && await attempt(msg, () => deleteWebhook(w.id))) webhooksTab(el);
      } }, "Delete")) },
  ]), msg, deliveries, form, allowPanel(allowed, () => webhooksTab(el)));
}

/** The SSRF allow-list: internal receivers (a CIDR or a host name) webhooks may reach. */
function allowPanel(allowed, refresh) {
  const msg = h("div", { "aria-live": "polite" });
  const entry = h("input", { id: "allow-entry", required: true, placeholder: "10.20.0.0/16, 127.0.0.1 or scada.local" });
  const note = h("input", { id: "allow-note", placeholder: "why" });
  return h("section", { class: "panel", style: "margin-top:1rem" }, h("h2", {}, "Internal receivers allowed"),
    h("p", { class: "muted small" }, "Webhooks go only to public addresses unless the address is listed here."),
    table(allowed, [
      { label: "Allowed", value: (a) => h("span", { class: "mono" }, a.entry) }, { label: "Note", value: (a) => a.note || "" },
      { label: "", value: (a) => h("button", { type: "button", class: "danger", onclick: async () => {
        if (await attempt(msg, () => deleteAllowlist(a.id))) refresh();
      } }, "Remove") },
    ]),
    h("form", { class: "row", style: "margin-top:0.6rem", onsubmit: async (e) => {
      e.preventDefault();
      if (await attempt(msg, () => addAllowlist(entry.value.trim(), note.value.trim()))) refresh();
    } }, h("label", { for: "allow-entry" }, "CIDR or host", entry), h("label", { for: "allow-note" }, "Note", note),
    h("button", { type: "submit", id: "allow-add" }, "Allow")), msg);
}

async function showDeliveries(el, hook) {
  clear(el, spinner());
  try {
    const rows = await webhookDeliveries(hook.id);
    clear(el, h("h3", {}, `Deliveries to ${hook.url}`), table(rows, [
      { label: "Event", value: (d) => d.event_type }, { label: "Status", value: (d) => d.status },
      { label: "Attempts", num: true, value: (d) => d.attempt }, { label: "HTTP", num: true, value: (d) => d.status_code ?? "–" },
      { label: "Error", value: (d) => d.error || "" },
      { label: "When", value: (d) => new Date(d.created_at).toLocaleString() },
    ]), h("button", { type: "button", onclick: () => showDeliveries(el, hook) }, "Refresh"));
  } catch (err) {
    clear(el, errorBox(err));
  }
}

// ---------------------------------------------------------------- users
async function usersTab(el) {
  const users = await listUsers();
  const msg = h("div", { "aria-live": "polite" });
  const email = h("input", { id: "user-email", type: "email", required: true, autocomplete: "off" });
  const password = h("input", { id: "user-password", type: "password", required: true, minlength: 12, autocomplete: "new-password" });
  const role = select([["viewer", "viewer"], ["operator", "operator"], ["admin", "admin"]], "operator", { id: "user-role" });
  const form = h("form", { class: "stack panel", onsubmit: async (e) => {
    e.preventDefault();
    if (await attempt(msg, () => createUser({ email: email.value.trim(), password: password.value, role: role.value }), "user added")) usersTab(el);
  } }, h("h2", {}, "Add a user"), h("label", { for: "user-email" }, "E-mail", email),
  h("label", { for: "user-password" }, "Password (at least 12 characters)", password), h("label", { for: "user-role" }, "Role", role),
  h("div", {}, h("button", { type: "submit", class: "primary" }, "Add user")), msg);
  clear(el, table(users, [
    { label: "E-mail", value: (u) => u.email },
    { label: "Role", value: (u) => select([["viewer", "viewer"], ["operator", "operator"], ["admin", "admin"]], u.role, {
      "aria-label": `role of ${u.email}`, onchange: (e) => attempt(msg, () => updateUser(u.id, { role: e.target.value }), `${u.email} is now ${e.target.value}`) }) },
    { label: "Active", value: (u) => h("button", { type: "button", onclick: async () => {
      if (await attempt(msg, () => updateUser(u.id, { active: !u.active }))) usersTab(el);
    } }, u.active ? "Deactivate" : "Reactivate") },
    { label: "Since", value: (u) => new Date(u.created_at).toLocaleDateString() },
  ]), form);
}
