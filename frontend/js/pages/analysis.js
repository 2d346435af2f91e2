// Analysis: the analysis tools of /api/v1/analysis/* on files or stored recordings, one
// tab each. Nothing is stored. This module holds the tabs and the reference comparison
// (POST /analysis/compare, figures=true: the clock fit, the per-DOF agreement table and the
// server's Plotly figures); the repeatability and static verification tabs live in
// analysis_repeatability.js and analysis_verification.js.

import { analysisCompare } from "../resources.js";
import { clear, errorBox, fmt, h, spinner, table } from "../dom.js";
import { drawServerFigures } from "../analysis_views.js";

const TABS = [["compare", "Reference comparison"], ["repeatability", "Repeatability"], ["verification", "Static verification"]];

export async function render(view, { tab = "compare" }) {
  view.append(h("h1", {}, "Analysis"),
    h("nav", { class: "tabs", "aria-label": "analysis" }, TABS.map(([key, label]) =>
      h("a", { href: key === "compare" ? "#/analysis" : `#/analysis/${key}`, "aria-current": key === tab ? "page" : null }, label))));
  if (tab === "repeatability") return (await import("./analysis_repeatability.js")).render(view);
  if (tab === "verification") return (await import("./analysis_verification.js")).render(view);
  return compareTab(view);
}

function compareTab(view) {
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
  view.append(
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
    const body = await analysisCompare(data);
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
  await drawServerFigures(plotsEl, body.figures, "analysis-figure");
}
