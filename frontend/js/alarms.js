// A berth's alarm state and events as the overview and live pages show them.

import { alarmEvents, alarmState, ackEvent, getCriteria, getSource, sourceStatistics } from "./resources.js";
import { h, clear, errorBox, fmt, statusBadge } from "./dom.js";
import { DOFS, UNITS, factor } from "./plots.js";
import { atLeast } from "./session.js";

const RANK = { no_data: 0, unknown: 0, normal: 1, warning: 2, alarm: 3 };

/**
 * {state, dofs: {dof: {state, value, criterion, threshold, statistic, warning_fraction}}}
 * from the state endpoint's body (a map or a list of per-DOF entries).
 */
export function normalizeState(body) {
  const raw = body && (body.dofs || body.states || body.items || body);
  const dofs = {};
  const entries = Array.isArray(raw) ? raw.map((e) => [e.dof, e]) : Object.entries(raw || {});
  for (const [dof, e] of entries) {
    if (!DOFS.includes(dof) || !e || typeof e !== "object") continue;
    const ev = e.event || {};
    dofs[dof] = {
      state: e.state || e.to_state || "no_data",
      value: numberOrNull(e.value ?? ev.value),
      criterion: numberOrNull(e.criterion ?? e.limit ?? ev.criterion),
      threshold: numberOrNull(e.threshold ?? ev.threshold),
      statistic: e.statistic || ev.statistic || null,
      warning_fraction: numberOrNull(e.warning_fraction),
      acknowledged: e.acknowledged ?? null,
      since: e.since || e.at || null,
    };
  }
  const states = Object.values(dofs).map((d) => d.state);
  let state = body && typeof (body.worst || body.state) === "string" ? (body.worst || body.state) : null;
  if (!state) state = states.reduce((worst, s) => (RANK[s] > RANK[worst] ? s : worst), "no_data");
  return { state, dofs };
}

function numberOrNull(v) {
  return typeof v === "number" && Number.isFinite(v) ? v : null;
}

export async function berthState(berthId) {
  return normalizeState(await alarmState(berthId));
}

/**
 * The berth's state with, per judged DOF, the criterion and the current windowed statistic
 * of its live source (the statistics endpoint over the berth's window: window_s prototype
 * seconds, window_s / sqrt(N) on a 1:N model's clock, ending at the last stored sample),
 * in prototype values as the criteria are.
 */
export async function berthSummary(berthId, liveSourceId, scale = 1) {
  const [state, criteria] = await Promise.all([berthState(berthId), getCriteria(berthId)]);
  const limits = criteria.criteria || {};
  for (const dof of Object.keys(limits)) {
    const d = (state.dofs[dof] ||= { state: "no_data", value: null });
    d.criterion = limits[dof].limit;
    d.statistic = limits[dof].statistic;
    d.warning_fraction = criteria.settings ? criteria.settings.warning_fraction : 0.8;
    d.value = null;
  }
  if (!liveSourceId) return state;
  const source = await getSource(liveSourceId);
  const last = source.samples && source.samples.t_last_s;
  const settings = criteria.settings || {};
  const windowS = (settings.window_s || 600) / Math.sqrt(scale || 1);
  if (!last || Date.now() / 1000 - last > (settings.no_data_timeout_s || 60) / Math.sqrt(scale || 1) + 5) return state;
  const stats = await sourceStatistics(liveSourceId, { t0_s: last - windowS, t1_s: last + 1e-3 });
  const win = stats.windows && stats.windows[0];
  for (const dof of Object.keys(limits)) {
    const v = win && win.dofs[dof] ? win.dofs[dof][limits[dof].statistic] : null;
    state.dofs[dof].value = v === null || v === undefined ? null : v * factor(dof, true, scale);
  }
  return state;
}

/** Bars of value / criterion per DOF (the overview's and the live page's summary). */
export function stateBars(state, { warningFraction = 0.8 } = {}) {
  const rows = [];
  for (const dof of DOFS) {
    const d = state.dofs[dof];
    if (!d || d.criterion === null) {
      rows.push(h("span", {}, dof), h("div", { class: "bar", "aria-hidden": "true" }), h("span", { class: "muted small" }, "no criterion"));
      continue;
    }
    const ratio = d.value === null ? 0 : d.value / d.criterion;
    const wf = d.warning_fraction ?? warningFraction;
    const text = d.value === null ? "no data" : `${fmt(d.value, 3)} / ${fmt(d.criterion, 3)} ${UNITS[dof]}`;
    rows.push(
      h("span", {}, dof),
      h("div", { class: "bar", role: "img", "aria-label": `${dof}: ${text}, ${d.state.replace("_", " ")}` },
        h("span", { class: `s-${d.state}`, style: `width:${Math.min(100, ratio * 100 / 1.25).toFixed(1)}%` }),
        h("i", { class: "warn", style: `left:${(wf * 100 / 1.25).toFixed(1)}%`, title: "warning level" }),
        h("i", { style: `left:${(100 / 1.25).toFixed(1)}%`, title: "criterion" })),
      h("span", { class: `small s-${d.state}` }, d.value === null ? "no data" : `${Math.round(ratio * 100)} %`));
  }
  return h("div", { class: "bars" }, rows);
}

/** A note and an Acknowledge button (the API stores who, when and the note). */
function ackForm(e, onChange) {
  const note = h("input", { type: "text", maxlength: 2000, placeholder: "note (what was done)", "aria-label": `note for ${e.dof} ${e.to_state}`, size: 24 });
  const button = h("button", { type: "submit", class: "primary" }, `Acknowledge ${e.dof} ${e.to_state}`);
  return h("form", { class: "row ack-form", style: "margin-top:0.4rem", onsubmit: async (ev) => {
    ev.preventDefault();
    button.disabled = true;
    try {
      await ackEvent(e.id, note.value.trim() || "acknowledged on the dashboard");
      onChange && onChange();
    } catch (err) {
      button.disabled = false;
      ev.target.append(errorBox(err, "Not acknowledged"));
    }
  } }, note, button);
}

/** The berth's recent alarm events with Acknowledge buttons (operators and admins). */
export async function renderEvents(el, berthId, onChange) {
  let events;
  try {
    events = await alarmEvents({ berth_id: berthId, origin: "live", limit: 20 });
  } catch (err) {
    clear(el, errorBox(err, "Alarm events"));
    return;
  }
  // Drawn again only when something changed: a note being typed must survive the refresh.
  const signature = events.map((e) => `${e.id}:${e.ack_at || ""}`).join(",");
  if (el.dataset.signature === signature) return;
  el.dataset.signature = signature;
  if (!events.length) {
    clear(el, h("p", { class: "muted" }, "No alarm events yet."));
    return;
  }
  const canAck = atLeast("operator");
  clear(el, h("ul", { class: "alarm-list" }, events.map((e) => {
    const acked = Boolean(e.ack_at || e.acknowledged_at || e.acknowledged);
    const needsAck = !acked && e.to_state !== "normal";
    return h("li", { class: `s-${e.to_state}`, dataset: { eventId: e.id } },
      h("div", { class: "row spread" },
        h("strong", {}, `${e.dof}: `, statusBadge(e.to_state)),
        h("span", { class: "small muted" }, e.at ? new Date(e.at).toLocaleString() : "")),
      h("div", { class: "small" },
        e.value !== null && e.value !== undefined ? `${e.statistic || "value"} ${fmt(e.value, 3)} against ${fmt(e.criterion ?? e.threshold, 3)} ${e.unit || UNITS[e.dof] || ""}` : "no measurement",
        ` (was ${String(e.from_state || "").replace("_", " ")})`),
      acked ? h("div", { class: "small ok-text" }, `acknowledged${e.ack_by ? ` by ${e.ack_by}` : ""}${e.ack_note ? `: ${e.ack_note}` : ""}`)
        : needsAck && canAck ? ackForm(e, onChange) : needsAck ? h("div", { class: "small muted" }, "not acknowledged (sign in as an operator to acknowledge)") : null);
  })));
}
