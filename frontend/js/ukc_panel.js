// The live page's under-keel clearance panel: polls GET /api/v1/berths/{id}/ukc (the UKC
// of the newest source's last 10 min, with `latest`: the last measured sample) and shows
// the current UKC, the threshold and the state in words and colour.

import { api } from "./api.js";
import { clear, every, fmt, h } from "./dom.js";

const POLL_MS = 5000;
// A berth without UKC settings answers `configured: false`: asking again once a minute
// still notices settings stored meanwhile without a request every 5 s.
const UNCONFIGURED_POLL_MS = 60000;

/** The panel (a section) and start(), to call once it is in the page: returns the stop function. */
export function ukcPanel(berthId) {
  const body = h("div", { id: "live-ukc", "aria-live": "polite" }, h("p", { class: "muted" }, "asking for the UKC…"));
  const panel = h("section", { class: "panel", "aria-label": "under-keel clearance" }, h("h2", {}, "Under-keel clearance"), body);
  let unconfiguredUntil = 0;
  const start = () => every(POLL_MS, body, async () => {
    if (Date.now() < unconfiguredUntil) return;
    try {
      const answer = await api(`/api/v1/berths/${berthId}/ukc`);
      if (answer.configured === false) {
        unconfiguredUntil = Date.now() + UNCONFIGURED_POLL_MS;
        clear(body, h("p", { class: "muted", dataset: { ukcState: "unconfigured" } }, "UKC not configured"),
          h("p", { class: "small muted" }, `Store the berth's depth, the vessel's draft and dimensions and the tide (PUT /api/v1/berths/${berthId}/ukc/settings) to see it here.`));
      } else {
        showUkc(body, answer);
      }
    } catch (err) {
      clear(body, h("p", { class: "s-warning", dataset: { ukcState: "unavailable" } }, `UKC not available: ${err.message}`));
    }
  });
  return { panel, start };
}

function showUkc(el, b) {
  const latest = b.latest;
  const threshold = b.threshold_m;
  let state = "unknown";
  let words = "no measured sample in the window";
  let cls = "s-no_data";
  if (latest && threshold !== null && threshold !== undefined) {
    state = latest.below_threshold ? "below" : "ok";
    words = latest.below_threshold ? "BELOW THRESHOLD" : "OK";
    cls = latest.below_threshold ? "s-alarm" : "s-normal";
  } else if (latest) {
    words = "no threshold set";
  }
  clear(el,
    h("p", {}, h("span", { class: "big", id: "live-ukc-value" }, latest ? `${fmt(latest.ukc_m, 2)} m` : "–"),
      " ", h("strong", { class: `status ${cls}`, id: "live-ukc-state", dataset: { ukcState: state } }, words)),
    h("dl", {},
      h("dt", {}, "threshold"), h("dd", {}, threshold === null || threshold === undefined ? "none" : `${fmt(threshold, 2)} m`),
      h("dt", {}, "least in the window"), h("dd", {}, b.min_ukc_m === null ? "–" : `${fmt(b.min_ukc_m, 2)} m (${b.min_corner || "–"})`),
      latest ? [h("dt", {}, "corner"), h("dd", {}, latest.corner), h("dt", {}, "sinkage · tide"),
        h("dd", {}, `${fmt(latest.sinkage_m, 2)} m · ${fmt(latest.tide_m, 2)} m`)] : null,
      h("dt", {}, "last sample"), h("dd", {}, latest ? new Date(latest.t_s * 1000).toLocaleTimeString() : "–"),
      alarmRows(b.alarm)));
}

// The UKC alarm (judged live on the least UKC over a window, with holds and hysteresis):
// its state and since when; "not judged" without a threshold.
function alarmRows(alarm) {
  if (!alarm) return null;
  if (alarm.judged === false) return [h("dt", {}, "alarm"), h("dd", { id: "live-ukc-alarm", class: "muted" }, "not judged")];
  const since = alarm.since ? ` since ${new Date(alarm.since).toLocaleTimeString()}` : "";
  const ack = alarm.acknowledged ? " (acknowledged)" : "";
  return [h("dt", {}, "alarm"),
    h("dd", { id: "live-ukc-alarm", dataset: { alarmState: alarm.state } },
      h("span", { class: `status s-${alarm.state}` }, alarm.state.replace("_", " ")), `${since}${ack}`)];
}
