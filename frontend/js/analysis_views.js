// Figures and tables shared by the history, recording and analysis pages: the motions of a
// time range, their statistics, their spectra, the per-frame measurement quality and the
// analysis endpoints' own Plotly figures.

import { clear, errorBox, fmt, h, table } from "./dom.js";
import { DOFS, PLOT_CONFIG, UNITS, baseLayout, colour, factor, plotly, sixLayout, sixTraces } from "./plots.js";

const GL_ABOVE_POINTS = 6000;

/** {dof: {t, values}} of rows [{t, surge...}] (every DOF on the rows' common times). */
export function rowsToSeries(rows, dofs = DOFS) {
  const t = rows.map((r) => r.t);
  return Object.fromEntries(dofs.map((d) => [d, { t, values: rows.map((r) => (r[d] === undefined ? null : r[d])) }]));
}

/**
 * Draw per-DOF series {dof: {t, values}} (null in both at gaps) one row per DOF of `dofs`.
 * `xType` "date" (t in POSIX s) or "linear" (s into a recording); in prototype view lengths
 * are multiplied by N and, with `scaleTime`, times by sqrt(N) (Froude, about t = 0).
 */
export async function drawSeries(el, series, { xType = "date", prototype = false, scale = 1, dofs = DOFS, scaleTime = false } = {}) {
  const Plotly = await plotly();
  // SVG lines are crisper and cheaper for a few thousand points; WebGL beyond.
  const n = Math.max(0, ...dofs.map((d) => (series[d] ? series[d].t.length : 0)));
  const traces = sixTraces(n > GL_ABOVE_POINTS, dofs);
  const tf = prototype && scaleTime ? Math.sqrt(scale) : 1;
  dofs.forEach((dof, i) => {
    const s = series[dof] || { t: [], values: [] };
    const f = factor(dof, prototype, scale);
    traces[i].x = s.t.map((t) => (t === null ? null : xType === "date" ? new Date(t * 1000) : t * tf));
    traces[i].y = s.values.map((v) => (v === null ? null : v * f));
  });
  const xTitle = xType === "date" ? undefined : prototype && scaleTime ? "prototype time from the start, s" : "time into the recording, s";
  await Plotly.react(el, traces, sixLayout({ xType, prototype, dofs, xTitle }), PLOT_CONFIG);
  return el;
}

const STAT_LABELS = {
  peak_to_peak: "peak-to-peak", zero_to_peak: "zero-to-peak", significant_amplitude: "significant amplitude",
  m0: "m0 (variance)", spectral_moment_m0: "m0 (variance)", mean: "mean", min: "min", max: "max", std: "std",
  rms: "rms", n: "samples", n_samples: "samples", n_valid: "measured", coverage: "coverage",
};

/**
 * Statistics per DOF as a table, from a statistics body (its first window), or from
 * {dof: {statistic: value}}. In prototype view `scale` multiplies lengths (all the
 * statistics shown are linear in the values).
 */
export function renderStatistics(el, body, { prototype = false, scale = 1 } = {}) {
  const perDof = {};
  const label = prototype ? `prototype values (1:${scale} Froude)` : body && body.scale ? `${body.scale} values` : "model values";
  if (body && Array.isArray(body.windows)) body = body.windows.length ? body.windows[0].dofs : {};
  const raw = (body && (body.statistics || body.dofs || body.items)) || body || {};
  const entries = Array.isArray(raw) ? raw.map((r) => [r.dof, r]) : Object.entries(raw);
  for (const [dof, stats] of entries) if (DOFS.includes(dof) && stats && typeof stats === "object") perDof[dof] = stats;
  const names = [...new Set(Object.values(perDof).flatMap((s) => Object.keys(s)))]
    .filter((k) => !["dof", "unit", "units"].includes(k) && Object.values(perDof).some((s) => typeof s[k] === "number"));
  if (!names.length) {
    clear(el, h("p", { class: "muted" }, "No statistics for this range."));
    return;
  }
  const rows = DOFS.filter((d) => perDof[d]).map((d) => ({ dof: d, ...perDof[d] }));
  const shown = (r, n) => (n.startsWith("n") || r[n] === null ? r[n] : r[n] * factor(r.dof, prototype, scale));
  clear(el, table(rows, [
    { label: "DOF", value: (r) => `${r.dof} (${UNITS[r.dof]})` },
    ...names.map((n) => ({ label: STAT_LABELS[n] || n.replace(/_/g, " "), num: true, value: (r) => fmt(shown(r, n), n.startsWith("n") ? 0 : 4) })),
  ], label));
}

/** Frequencies and per-DOF spectral densities from a spectrum body (several shapes accepted). */
export function spectrumSeries(body) {
  if (!body) return { f: [], series: {} };
  const f = body.frequency_hz || body.frequencies_hz || body.f_hz || body.f || [];
  const series = {};
  const holder = body.spectra || body.dofs || body.density || body;
  for (const dof of DOFS) {
    const v = holder[dof];
    if (Array.isArray(v)) series[dof] = { f, s: v };
    else if (v && typeof v === "object") {
      const s = v.density || v.psd || v.s || v.values;
      if (Array.isArray(s)) series[dof] = { f: v.frequency_hz || v.f_hz || f, s };
    }
  }
  return { f, series };
}

export async function drawSpectra(el, body) {
  const old = el.nextElementSibling;
  if (old && old.classList.contains("spectra-table")) old.remove();
  const { series } = spectrumSeries(body);
  const dofs = DOFS.filter((d) => series[d] && series[d].s.length);
  if (!dofs.length) {
    clear(el, h("p", { class: "muted" }, "No spectrum for this range (too few measured samples?)."));
    return;
  }
  const Plotly = await plotly();
  const traces = dofs.map((dof) => ({
    type: "scatter", mode: "lines", name: dof, x: series[dof].f, y: series[dof].s,
    line: { color: colour(DOFS.indexOf(dof)), width: 1.6 },
    hovertemplate: `${dof} %{y:.3g} ${UNITS[dof]}²/Hz at %{x:.3g} Hz<extra></extra>`,
  }));
  const layout = baseLayout({
    showlegend: true, legend: { orientation: "h" },
    xaxis: { title: { text: "frequency, Hz" }, type: "log", gridcolor: "#2a3a4c" },
    yaxis: { title: { text: "spectral density, unit²/Hz" }, type: "log", gridcolor: "#2a3a4c" },
    margin: { l: 80, r: 20, t: 30, b: 50 },
  });
  await Plotly.react(el, traces, layout, PLOT_CONFIG);
  const holder = (body && body.dofs) || {};
  const rows = dofs.filter((d) => holder[d] && typeof holder[d] === "object" && !Array.isArray(holder[d]));
  if (rows.length) {
    el.after(h("div", { class: "spectra-table" }, table(rows.map((d) => ({ dof: d, ...holder[d] })), [
      { label: "DOF", value: (r) => `${r.dof} (${UNITS[r.dof]})` },
      { label: "2√m0", num: true, value: (r) => fmt(r.significant_amplitude, 4) },
      { label: "peak period, s", num: true, value: (r) => fmt(r.peak_period_s, 2) },
      { label: "segments", num: true, value: (r) => r.n_segments ?? "–" },
    ], body.scale ? `${body.scale} values` : null)));
  }
}

/** rms_px and points used per frame; frames without a measurement marked in red. */
export async function drawQuality(el, rows) {
  const Plotly = await plotly();
  const t = rows.map((r) => r.t);
  const lost = rows.filter((r) => r.status && r.status !== "ok");
  const kind = rows.length > GL_ABOVE_POINTS ? "scattergl" : "scatter";
  const traces = [
    { type: kind, mode: "lines", name: "rms_px", x: t, y: rows.map((r) => r.rms_px ?? null), yaxis: "y", line: { color: "#6cb6ff" } },
    { type: kind, mode: "lines", name: "points used", x: t, y: rows.map((r) => r.n_points ?? null), yaxis: "y2", line: { color: "#3ddc84" } },
    { type: kind, mode: "markers", name: "lost", x: lost.map((r) => r.t), y: lost.map(() => 0), yaxis: "y2",
      marker: { color: "#ff5c5c", size: 7, symbol: "x" }, text: lost.map((r) => r.status), hovertemplate: "%{text}<extra></extra>" },
  ];
  const layout = baseLayout({
    showlegend: true, legend: { orientation: "h" },
    grid: { rows: 2, columns: 1, pattern: "coupled" },
    xaxis: { title: { text: "time into the recording, s" }, gridcolor: "#2a3a4c" },
    yaxis: { title: { text: "reprojection rms, px" }, gridcolor: "#2a3a4c", rangemode: "tozero" },
    yaxis2: { title: { text: "points used" }, gridcolor: "#2a3a4c", rangemode: "tozero" },
  });
  await Plotly.react(el, traces, layout, PLOT_CONFIG);
}

/** Run an async drawing into `el`, showing a spinner meanwhile and the error in words. */
export async function filling(el, what, work) {
  const busy = h("p", { class: "loading" }, h("span", { class: "spinner", "aria-hidden": "true" }), `Loading ${what}…`);
  el.before(busy);
  try {
    await work();
  } catch (err) {
    if (err.name === "AbortError") return; // a newer request replaced this one
    clear(el, errorBox(err, `${what[0].toUpperCase()}${what.slice(1)}`));
  } finally {
    busy.remove();
  }
}

/**
 * Draw the Plotly figure dicts an analysis endpoint returned (`figures=true`) into `el`,
 * one div each with id `${idPrefix}-${i}`, in the dashboard's dark theme. A figure with a
 * grid of rows (one panel per DOF) is made tall enough for each row to be read.
 */
export async function drawServerFigures(el, figures, idPrefix) {
  if (!figures || !figures.length) {
    el.append(h("p", { class: "muted" }, "no figures returned"));
    return;
  }
  const Plotly = await plotly();
  for (const [i, f] of figures.entries()) {
    const layout = darkLayout(f.layout || {});
    const div = h("div", { class: "plot", id: `${idPrefix}-${i}` });
    el.append(div);
    await Plotly.newPlot(div, groupColours(f.data || []), layout, PLOT_CONFIG);
  }
}

/** One colour per legend group (a run drawn in several panels keeps its colour). */
function groupColours(data) {
  const groups = [...new Set(data.map((t) => t.legendgroup).filter((g) => g !== undefined))];
  return data.map((t) => (t.legendgroup === undefined || (t.line && t.line.color) ? t
    : { ...t, line: { ...(t.line || {}), color: colour(groups.indexOf(t.legendgroup)) } }));
}

function darkLayout(layout) {
  const rows = layout.grid && layout.grid.rows ? layout.grid.rows : 1;
  const out = { ...baseLayout({ showlegend: true, hovermode: "closest", margin: { l: 80, r: 20, t: 50, b: 50 } }), ...layout };
  if (rows > 1 && !layout.height) out.height = 90 + 210 * rows;
  for (const key of Object.keys(out)) {
    if (/^[xy]axis\d*$/.test(key)) out[key] = { gridcolor: "#2a3a4c", zerolinecolor: "#4a6078", automargin: true, ...out[key] };
  }
  if (!out.xaxis) out.xaxis = { gridcolor: "#2a3a4c" };
  if (!out.yaxis) out.yaxis = { gridcolor: "#2a3a4c" };
  return out;
}
