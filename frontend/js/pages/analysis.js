// Analysis: compare a motions file with a reference system's record (POST
// /api/v1/analysis/compare, figures=true): the clock fit (lag, drift), the per-DOF
// agreement table and the server's Plotly figures. Nothing is stored.

import { api } from "../api.js";
import { clear, errorBox, fmt, h, spinner, table } from "../dom.js";
import { PLOT_CONFIG, plotly } from "../plots.js";

export async function render(view) {
  const resultEl = h("div", { id: "analysis-result", "aria-live": "polite" });
  const form = h("form", { class: "stack", id: "analysis-form" },
    h("label", {}, "Motions file (CSV or JSON, as exported by VesselMotion)",
      h("input", { type: "file", name: "motions", id: "analysis-motions", accept: ".csv,.json,.txt", required: true })),
    h("label", {}, "Reference CSV (Qualisys, OptiTrack, GNSS/IMU…)",
      h("input", { type: "file", name: "reference", id: "analysis-reference", accept: ".csv,.txt", required: true })),
    h("div", { class: "row" },
      h("label", {}, "Reference length unit",
        h("select", { name: "length_unit", id: "analysis-length-unit" },
          h("option", { value: "" }, "as in the file (default m)"), h("option", { value: "m" }, "m"), h("option", { value: "mm" }, "mm"))),
      h("label", {}, "Scale N of the 1:N model (optional)",
        h("input", { type: "number", name: "scale", id: "analysis-scale", min: "1", step: "any", placeholder: "from the files" }))),
    h("div", {}, h("button", { type: "submit", class: "primary" }, "Compare")));
  form.addEventListener("submit", (e) => { e.preventDefault(); submit(form, resultEl); });
  view.append(h("h1", {}, "Analysis"),
    h("section", { class: "panel" }, h("h2", {}, "Compare with a reference system"),
      h("p", { class: "small muted" }, "The reference's clock is aligned on the motions' (lag and drift found by cross-correlation); values in m and deg."),
      form),
    resultEl);
}

async function submit(form, resultEl) {
  const data = new FormData();
  const motions = form.elements.motions.files[0];
  const reference = form.elements.reference.files[0];
  if (!motions || !reference) {
    clear(resultEl, errorBox("choose both a motions file and a reference file"));
    return;
  }
  data.append("motions", motions);
  data.append("reference", reference);
  if (form.elements.length_unit.value) data.append("length_unit", form.elements.length_unit.value);
  if (form.elements.scale.value) data.append("scale", form.elements.scale.value);
  data.append("figures", "true");
  const button = form.querySelector("button[type=submit]");
  button.disabled = true;
  clear(resultEl, spinner("Comparing…"));
  try {
    const body = await api("/api/v1/analysis/compare", { method: "POST", body: data });
    await showComparison(resultEl, body);
  } catch (err) {
    clear(resultEl, errorBox(err, "The comparison could not be made"));
  } finally {
    button.disabled = false;
  }
}

async function showComparison(el, body) {
  const clock = body.clock || {};
  const rows = Object.values(body.dofs || {});
  const plotsEl = h("div", { id: "analysis-figures", class: "grid" });
  clear(el,
    h("section", { class: "panel", id: "analysis-clock" }, h("h2", {}, "Clock"),
      h("dl", {},
        h("dt", {}, "lag"), h("dd", { id: "analysis-lag" }, `${fmt(clock.lag_s, 3)} s`),
        h("dt", {}, "drift"), h("dd", { id: "analysis-drift" }, `${fmt(clock.drift_ppm, 1)} ppm`),
        h("dt", {}, "correlation at the lag"), h("dd", {}, fmt(clock.correlation, 3)),
        h("dt", {}, "common samples"), h("dd", {}, fmt(body.n_common, 0))),
      h("p", { class: "small muted" }, "Lag: what is added to the reference's times to put them on the motions' clock."),
      (body.notes || []).length ? h("ul", { class: "small" }, body.notes.map((n) => h("li", {}, n))) : null),
    h("section", { class: "panel", id: "analysis-table" }, h("h2", {}, "Agreement per DOF"),
      table(rows, [
        { label: "DOF", value: (r) => `${r.dof} (${r.unit})` },
        { label: "samples", num: true, value: (r) => fmt(r.n, 0) },
        { label: "RMSE", num: true, value: (r) => fmt(r.rmse, 4) },
        { label: "bias", num: true, value: (r) => fmt(r.bias, 4) },
        { label: "error std", num: true, value: (r) => fmt(r.error_std, 4) },
        { label: "correlation", num: true, value: (r) => fmt(r.correlation, 4) },
        { label: "gain", num: true, value: (r) => fmt(r.gain, 3) },
        { label: "offset", num: true, value: (r) => fmt(r.offset, 4) },
      ], "measured against the reference, in the DOF's unit")),
    h("section", { class: "panel" }, h("h2", {}, "Figures"), plotsEl));
  const figures = body.figures || [];
  if (!figures.length) {
    plotsEl.append(h("p", { class: "muted" }, "no figures returned"));
    return;
  }
  const Plotly = await plotly();
  for (const [i, f] of figures.entries()) {
    const div = h("div", { class: "plot", id: `analysis-figure-${i}` });
    plotsEl.append(div);
    await Plotly.newPlot(div, f.data || [], f.layout || {}, PLOT_CONFIG);
  }
}
