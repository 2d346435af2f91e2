// History of a berth: a time range (last hour, day, week or custom), the DOFs and the
// scale; downsampled plots that fetch finer data when zoomed (plotly_relayout), the
// statistics of the range, the spectra, and a CSV export of the range.

import { csvUrl, getBerth, getVessel, listBerths, listSources, sourceMotions, sourceSpectrum, sourceStatistics } from "../resources.js";
import { clear, demoBadge, errorBox, h, select, spinner } from "../dom.js";
import { drawSeries, drawSpectra, filling, renderStatistics } from "../analysis_views.js";
import { DOFS } from "../plots.js";

const PRESETS = [["hour", "Last hour", 3600], ["day", "Last day", 86400], ["week", "Last week", 7 * 86400], ["custom", "Custom", null]];
const MAX_POINTS = 2000;

export async function render(view, { berthId }) {
  if (!berthId) return chooseBerth(view);
  view.append(spinner());
  const [berth, sources] = await Promise.all([getBerth(berthId), listSources({ berth_id: berthId })]);
  const streams = sources.filter((s) => s.kind === "stream");
  const vessel = streams.length ? await getVessel(streams[0].vessel_id).catch(() => null) : null;
  const scale = vessel && vessel.scale ? vessel.scale : 1;
  clear(view);

  const state = { preset: "hour", t0: null, t1: null, dofs: [...DOFS], prototype: false, source: streams[0] ? streams[0].id : null };
  const from = h("input", { type: "datetime-local", step: 1, "aria-label": "from" });
  const to = h("input", { type: "datetime-local", step: 1, "aria-label": "to" });
  const custom = h("span", { class: "row", hidden: true }, h("label", {}, "From", from), h("label", {}, "To", to),
    h("button", { type: "button", onclick: () => { state.t0 = localToPosix(from.value); state.t1 = localToPosix(to.value); loadAll(); } }, "Show"));
  const presetSeg = h("div", { class: "seg", role: "group", "aria-label": "time range" }, PRESETS.map(([key, label]) =>
    h("button", { type: "button", "aria-pressed": String(key === state.preset), onclick: (e) => {
      for (const b of presetSeg.querySelectorAll("button")) b.setAttribute("aria-pressed", String(b === e.currentTarget));
      state.preset = key;
      custom.hidden = key !== "custom";
      if (key !== "custom") { setPreset(state); loadAll(); }
    } }, label)));
  const dofBoxes = h("fieldset", { class: "row" }, h("legend", {}, "DOFs"), DOFS.map((dof) => h("label", { class: "inline" },
    h("input", { type: "checkbox", checked: true, onchange: (e) => {
      state.dofs = DOFS.filter((d) => (d === dof ? e.target.checked : state.dofs.includes(d)));
      loadMotions(state.t0, state.t1);
    } }), dof)));
  const scaleSelect = select([["model", "model values"], ["prototype", `prototype values (1:${scale}; the clock stays the model's)`]], "model", {
    "aria-label": "scale", disabled: scale === 1, onchange: (e) => { state.prototype = e.target.value === "prototype"; loadAll(); } });
  const sourceSelect = select(streams.map((s) => [s.id, s.name || `stream ${s.id}`]), state.source, {
    "aria-label": "camera", onchange: (e) => { state.source = Number(e.target.value); loadAll(); } });
  const plotEl = h("div", { class: "plot six", id: "history-plot" });
  const plotNote = h("p", { class: "small muted", id: "history-note", "aria-live": "polite" });
  const statsEl = h("div", { id: "history-stats" });
  const spectraEl = h("div", { class: "plot", id: "history-spectra" });
  const csvLink = h("a", { class: "button", href: "#", download: "" }, "Export CSV of the range");

  view.append(
    h("h1", {}, `History · ${berth.name} `, demoBadge(berth)),
    h("div", { class: "row" }, presetSeg, custom),
    h("div", { class: "row" }, dofBoxes, h("label", {}, "Scale", scaleSelect), streams.length > 1 ? h("label", {}, "Camera", sourceSelect) : null, csvLink),
    h("p", { class: "note", hidden: streams.length > 0 }, "This berth has no live camera: its recordings are under Recordings."),
    h("section", { class: "panel" }, h("h2", {}, "Motions"), plotEl, plotNote),
    h("div", { class: "grid cols-2" },
      h("section", { class: "panel" }, h("h2", {}, "Statistics of the range"), statsEl),
      h("section", { class: "panel" }, h("h2", {}, "Spectra"), spectraEl)));

  let inflight = null;
  let zoomTimer = null;
  async function loadMotions(t0, t1) {
    if (inflight) inflight.abort();
    if (!state.source) return;
    inflight = new AbortController();
    const signal = inflight.signal;
    plotNote.textContent = "";
    await filling(plotEl, "the motions", async () => {
      const body = await sourceMotions(state.source, { t0_s: t0, t1_s: t1, points: MAX_POINTS, dofs: state.dofs }, signal);
      if (signal.aborted) return;
      await drawSeries(plotEl, body.series, { xType: "date", prototype: state.prototype, scale, dofs: state.dofs });
      plotNote.textContent = body.n_samples
        ? `${body.n_samples} samples in the range, shown as at most ${MAX_POINTS} per motion (${body.resolution}); zoom in for finer data.`
        : "Nothing was measured in this range.";
      if (!plotEl.dataset.zoomBound) {
        plotEl.dataset.zoomBound = "1";
        plotEl.on("plotly_relayout", (ev) => {
          // A drag-zoom says "xaxis.range[0]" and "[1]"; Plotly.relayout may say "xaxis.range".
          const [a, b] = ev["xaxis.range"] || [ev["xaxis.range[0]"], ev["xaxis.range[1]"]];
          clearTimeout(zoomTimer);
          const [t0, t1] = [toPosix(a), toPosix(b)];
          if (Number.isFinite(t0) && Number.isFinite(t1) && t1 > t0) zoomTimer = setTimeout(() => loadMotions(t0, t1), 300);
          else if (ev["xaxis.autorange"]) zoomTimer = setTimeout(() => loadMotions(state.t0, state.t1), 300);
        });
      }
    });
  }

  function loadAll() {
    csvLink.href = state.source ? csvUrl(state.source, { t0_s: state.t0, t1_s: state.t1 }) : "#";
    loadMotions(state.t0, state.t1);
    if (!state.source) return;
    const range = { t0_s: state.t0, t1_s: state.t1 };
    filling(statsEl, "the statistics", async () => renderStatistics(statsEl, await sourceStatistics(state.source, range), { prototype: state.prototype, scale }));
    filling(spectraEl, "the spectra (model values)", async () => drawSpectra(spectraEl, await sourceSpectrum(state.source, range)));
  }
  setPreset(state);
  loadAll();
  return () => { if (inflight) inflight.abort(); clearTimeout(zoomTimer); };
}

function setPreset(state) {
  const seconds = PRESETS.find(([k]) => k === state.preset)[2];
  state.t1 = Date.now() / 1000;
  state.t0 = state.t1 - seconds;
}

function toPosix(value) {
  // A drag-zoom gives "2026-01-31 12:00:00.123" (local time); Plotly.relayout may pass Dates or ms.
  if (value instanceof Date) return value.getTime() / 1000;
  if (typeof value === "number") return value / 1000;
  return new Date(String(value).replace(" ", "T")).getTime() / 1000;
}

function localToPosix(value) {
  return value ? new Date(value).getTime() / 1000 : null;
}

async function chooseBerth(view) {
  view.append(h("h1", {}, "History"), spinner());
  const berths = await listBerths();
  view.lastChild.remove();
  view.append(berths.length ? h("ul", {}, berths.map((b) => h("li", {}, h("a", { href: `#/berths/${b.id}/history` }, b.name), " ", demoBadge(b))))
    : h("p", { class: "muted" }, "No berth is set up yet."));
}
