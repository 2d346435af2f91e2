// Berth, live: the six motions fed by the live channel (Server-Sent Events), window 1, 5,
// 15 or 60 min, model / prototype values, criteria lines; the camera's latest frame with
// the tracked model drawn on it; stream health; the berth's alarms with acknowledge.

import { getBerth, getCriteria, getVessel, liveUrl, listStreams, overlay, sourceMotions } from "../resources.js";
import { berthSummary, renderEvents, stateBars } from "../alarms.js";
import { clear, demoBadge, every, errorBox, fmt, h, spinner, statusBadge } from "../dom.js";
import { drawFrameView, describeView } from "../frame_view.js";
import { LivePlot } from "../live_plot.js";
import { DOFS } from "../plots.js";
import { ukcPanel } from "../ukc_panel.js";

const WINDOWS_MIN = [1, 5, 15, 60];

export async function render(view, { berthId }, query) {
  view.append(spinner("Loading the berth…"));
  const [berth, streams] = await Promise.all([getBerth(berthId), listStreams(berthId).catch(() => [])]);
  const live = streams.filter((s) => s.status === "live");
  const wanted = Number(query.get("source"));
  let source = streams.find((s) => s.id === wanted) || live[0] || streams[0] || null;
  const vessel = source ? await getVessel(source.vessel_id).catch(() => null) : null;
  const scale = vessel && vessel.scale ? vessel.scale : 1;
  clear(view);

  const state = { windowS: 300, prototype: false };
  const headerState = h("span", { class: "big" });
  const followBtn = h("button", { type: "button", hidden: true }, "Follow live");
  const plotEl = h("div", { class: "plot six", id: "live-plot", role: "img", "aria-label": "six motions, live" });
  const plot = new LivePlot(plotEl, { windowS: state.windowS, prototype: false, scale });
  const note = h("p", { class: "small muted", "aria-live": "polite" });
  const frameCanvas = h("canvas", { id: "live-frame", "aria-label": "latest camera frame with the tracked model" });
  const frameNote = h("p", { class: "small muted" });
  const healthEl = h("div", { class: "health" }, h("p", { class: "muted" }, source ? "waiting for the stream's figures…" : "no live stream at this berth"));
  const statesEl = h("div", {});
  const eventsEl = h("div", { id: "live-events" }, spinner());
  const ukc = ukcPanel(berthId);

  const windowSeg = h("div", { class: "seg", role: "group", "aria-label": "time window" },
    WINDOWS_MIN.map((m) => h("button", { type: "button", "aria-pressed": String(m * 60 === state.windowS),
      onclick: (e) => { setPressed(windowSeg, e.currentTarget); state.windowS = m * 60; plot.setWindow(state.windowS); backfill(); } }, `${m} min`)));
  const scaleSeg = h("div", { class: "seg", role: "group", "aria-label": "values" },
    [["model", false], ["prototype", true]].map(([label, proto]) => h("button", { type: "button", "aria-pressed": String(proto === state.prototype),
      disabled: scale === 1 && proto, title: scale === 1 ? "a full-size vessel: model and prototype are the same" : `Froude scaling 1:${scale}`,
      onclick: (e) => { setPressed(scaleSeg, e.currentTarget); state.prototype = proto; plot.setPrototype(proto, scale); } }, label)));
  followBtn.addEventListener("click", () => plot.setFollow(true));
  plot.onFollowChange = (follow) => { followBtn.hidden = follow; };
  const sourceSelect = streams.length > 1 ? h("label", { class: "inline" }, "Camera",
    h("select", { onchange: (e) => { location.hash = `#/berths/${berthId}/live?source=${e.target.value}`; } },
      streams.map((s) => h("option", { value: s.id, selected: source && s.id === source.id }, `${s.name || `stream ${s.id}`} (${s.status})`)))) : null;

  view.append(
    h("div", { class: "row spread" },
      h("h1", {}, berth.name, " ", demoBadge(berth), h("span", { class: "muted small" }, " live")), headerState),
    h("div", { class: "row" }, windowSeg, scaleSeg, followBtn, sourceSelect,
      h("a", { class: "button", href: `#/berths/${berthId}/history` }, "History")),
    h("div", { class: "live-layout" },
      h("section", { class: "panel", "aria-label": "motions" }, plotEl, note,
        h("p", { class: "small muted" }, "Dashed red: each criterion around the mean of the samples shown (± half a peak-to-peak limit, ± a zero-to-peak or significant-amplitude limit); dotted amber: the warning level. The alarm state itself is judged over the berth's window, on the server.")),
      h("aside", { class: "grid" },
        h("section", { class: "panel", "aria-label": "camera" }, h("h2", {}, "Camera"), h("div", { class: "frame-box" }, frameCanvas), frameNote),
        h("section", { class: "panel", "aria-label": "alarms" }, h("h2", {}, "Alarms"), statesEl, h("h3", {}, "Events"), eventsEl),
        ukc.panel,
        h("section", { class: "panel health", "aria-label": "stream health" }, h("h2", {}, "Stream health"), healthEl))));

  try {
    await plot.start();
  } catch (err) {
    clear(plotEl, errorBox(err));
  }
  loadCriteria(berthId, plot, note);

  // ---- the live channel
  let windowEnded = false;
  const events = new EventSource(liveUrl(berthId));
  events.addEventListener("sample", (e) => {
    const m = JSON.parse(e.data);
    if (!source) source = { id: m.source_id };
    if (m.source_id === source.id) plot.add(m);
  });
  events.addEventListener("gap", (e) => {
    const m = JSON.parse(e.data);
    if (source && m.source_id === source.id) plot.addGap(m.t_before);
  });
  events.addEventListener("health", (e) => {
    const m = JSON.parse(e.data);
    if (source && m.source_id === source.id) showHealth(healthEl, m);
  });
  events.addEventListener("window_end", () => { windowEnded = true; note.textContent = "live"; backfill(); });
  for (const kind of ["alarm", "alarm_state", "alarm_event"]) events.addEventListener(kind, () => refreshAlarms());
  events.onerror = () => { note.textContent = "connection to the live channel lost; reconnecting…"; };
  events.onopen = () => { if (windowEnded) note.textContent = "live (reconnected)"; };

  async function backfill() {
    // The channel replays only the last minute: older samples of a longer window come
    // from the stored motions (downsampled), when the server offers the query.
    const span = plot.bufferedSpanS();
    if (span >= state.windowS - 5 || !plot.t.length || !source) return;
    const t1 = plot.t[0];
    try {
      const body = await sourceMotions(source.id, { t0_s: plot.t[plot.t.length - 1] - state.windowS, t1_s: t1, points: 3000 });
      plot.prepend(body.series);
    } catch (err) {
      note.textContent = `only the samples since this page opened are shown (${err.message})`;
    }
  }

  const refreshAlarms = async () => {
    try {
      const s = await berthSummary(berthId, source && source.status === "live" ? source.id : null, scale);
      clear(headerState, statusBadge(s.state));
      clear(statesEl, h("div", { class: "dof-states" }, DOFS.map((d) => h("div", {}, h("div", {}, d), statusBadge(s.dofs[d] ? s.dofs[d].state : "no_data")))),
        stateBars(s));
    } catch (err) {
      clear(statesEl, errorBox(err, "Alarm state"));
    }
    await renderEvents(eventsEl, berthId, refreshAlarms);
  };
  const stopAlarms = every(3000, eventsEl, refreshAlarms);
  const stopUkc = ukc.start();
  const stopFrame = source ? every(2500, frameCanvas, async () => {
    try {
      const v = await overlay(source.id);
      await drawFrameView(frameCanvas, v);
      frameNote.textContent = describeView(v);
    } catch (err) {
      frameNote.textContent = `no picture: ${err.message}`;
    }
  }) : (frameNote.textContent = "no camera stream at this berth", () => {});

  return () => {
    events.close();
    stopAlarms();
    stopFrame();
    stopUkc();
    plot.stop();
  };
}

function setPressed(group, button) {
  for (const b of group.querySelectorAll("button")) b.setAttribute("aria-pressed", String(b === button));
}

async function loadCriteria(berthId, plot, note) {
  try {
    const body = await getCriteria(berthId);
    const { criteria, warningFraction } = normalizeCriteria(body);
    plot.setCriteria(criteria, warningFraction);
  } catch (err) {
    note.textContent = `criteria not drawn: ${err.message}`;
  }
}

/** {criteria: {dof: {limit, statistic}}, warningFraction} from the criteria endpoint. */
export function normalizeCriteria(body) {
  const raw = (body && (body.criteria || body.effective || body.dofs)) || body || {};
  const criteria = {};
  const entries = Array.isArray(raw) ? raw.map((c) => [c.dof, c]) : Object.entries(raw);
  for (const [dof, c] of entries) {
    if (c && typeof c === "object" && Number.isFinite(c.limit)) criteria[dof] = { limit: c.limit, statistic: c.statistic || "peak_to_peak" };
  }
  const settings = (body && (body.alarm_settings || body.settings)) || {};
  return { criteria, warningFraction: settings.warning_fraction || body.warning_fraction || 0.8 };
}

function showHealth(el, m) {
  const rows = [
    ["state", statusWord(m.state)],
    ["frames/s in · measured", `${fmt(m.fps_in, 1)} · ${fmt(m.fps_measured, 1)} (nominal ${fmt(m.fps_nominal, 1)})`],
    ["frames measured", m.frames_measured], ["dropped", m.frames_dropped], ["no signal", m.frames_no_signal],
    ["reconnects", m.reconnects], ["latency p50 · p99", `${fmt(m.latency_p50_ms, 0)} · ${fmt(m.latency_p99_ms, 0)} ms`],
    ["last frame", m.last_frame_utc_s ? new Date(m.last_frame_utc_s * 1000).toLocaleTimeString() : "–"],
  ];
  clear(el, h("dl", {}, rows.map(([k, v]) => [h("dt", {}, k), h("dd", {}, v ?? "–")])),
    m.last_error ? errorBox(m.last_error, "last error") : null);
}

function statusWord(state) {
  const cls = state === "streaming" ? "ok-text" : state === "failed" ? "s-alarm" : "s-warning";
  return h("strong", { class: cls }, state || "unknown");
}
