// Analysis › Repeatability (POST /api/v1/analysis/repeatability, figures=true): several
// runs of the same test condition — stored recordings picked from a list and/or motions
// files — give each DOF's resolution, the mean over every pair of runs of the RMSE
// between them once aligned in time (the source study's Table 7), with the runs overlaid
// per DOF on the first run's clock. Values in m and deg, at the runs' own scale.

import { analysisRepeatability, byId, listBerths, listSources } from "../resources.js";
import { clear, errorBox, fmt, fmtSig, h, spinner, table } from "../dom.js";
import { DOFS, UNITS } from "../plots.js";
import { drawServerFigures } from "../analysis_views.js";

export async function render(view) {
  const resultEl = h("div", { id: "rep-result", "aria-live": "polite" });
  const pickEl = h("div", { id: "rep-sources" }, spinner("Loading the recordings…"));
  const files = h("input", { type: "file", id: "rep-files", multiple: true, accept: ".csv,.json,.txt" });
  const dofBoxes = DOFS.map((d) => h("label", { class: "inline" },
    h("input", { type: "checkbox", value: d, checked: true, id: `rep-dof-${d}` }), ` ${d}`));
  const drift = h("input", { type: "checkbox", id: "rep-drift" });
  const form = h("form", { class: "stack wide", id: "rep-form" },
    h("fieldset", {}, h("legend", {}, "Stored recordings (tick two or more runs of the same condition)"), pickEl),
    h("label", {}, "and/or motions files of the runs (CSV or JSON, as exported by VesselMotion)", files),
    h("fieldset", {}, h("legend", {}, "DOFs to assess (all ticked: every DOF measured in every run)"), h("div", { class: "row" }, dofBoxes)),
    h("label", { class: "inline" }, drift, " also estimate a clock drift between the runs (default: a lag only)"),
    h("div", {}, h("button", { type: "submit", class: "primary" }, "Assess repeatability")));
  form.addEventListener("submit", (e) => { e.preventDefault(); submit(form, resultEl); });
  view.append(
    h("section", { class: "panel" }, h("h2", {}, "Repeatability of a test condition"),
      h("p", { class: "small muted" },
        "Each pair of runs is aligned in time (lag by cross-correlation) and compared sample by sample; a DOF's resolution is the mean of the pairs' RMSE. ",
        "The RMSE includes any offset between runs. If the runs differ only by independent noise of standard deviation σ, the resolution is √2·σ (shown as noise per run)."),
      form),
    resultEl);
  let sources = [];
  try {
    const [list, berths] = await Promise.all([listSources({ limit: 500 }), listBerths().catch(() => [])]);
    sources = list;
    showPicker(pickEl, sources, byId(berths));
  } catch (err) {
    clear(pickEl, errorBox(err, "The recordings could not be listed (motions files can still be used)"));
  }
  form.sources = sources;
}

function showPicker(el, sources, berths) {
  if (!sources.length) {
    clear(el, h("p", { class: "muted" }, "No recordings stored yet: upload motions files instead."));
    return;
  }
  clear(el, table(sources, [
    { label: "use", value: (s) => h("input", { type: "checkbox", id: `rep-source-${s.id}`, value: s.id, "aria-label": `use ${sourceName(s)}` }) },
    { label: "recording", value: (s) => sourceName(s) },
    { label: "kind", value: (s) => s.kind },
    { label: "berth", value: (s) => (berths[s.berth_id] ? berths[s.berth_id].name : `berth ${s.berth_id}`) },
    { label: "status", value: (s) => s.status },
  ], "newest first; the runs are taken in the order: motions files, then recordings oldest first"));
}

function sourceName(s) {
  return s.name || `${s.kind} ${s.id}`;
}

async function submit(form, resultEl) {
  // Runs in the order they were stored (oldest first): run 1, whose clock the overlay uses, is the earliest.
  const ids = [...form.querySelectorAll("input[id^=rep-source-]:checked")].map((b) => Number(b.value)).sort((a, b) => a - b);
  const uploads = [...form.querySelector("#rep-files").files];
  if (ids.length + uploads.length < 2) {
    clear(resultEl, errorBox(`pick at least two runs (recordings ticked and/or motions files); got ${ids.length + uploads.length}`));
    return;
  }
  const dofs = [...form.querySelectorAll("input[id^=rep-dof-]:checked")].map((b) => b.value);
  if (!dofs.length) {
    clear(resultEl, errorBox("tick at least one DOF to assess"));
    return;
  }
  const data = new FormData();
  for (const f of uploads) data.append("runs", f, f.name);
  if (ids.length) data.append("source_ids", ids.join(","));
  if (dofs.length < DOFS.length) data.append("dofs", dofs.join(","));
  data.append("estimate_drift", String(form.querySelector("#rep-drift").checked));
  data.append("figures", "true");
  const button = form.querySelector("button[type=submit]");
  button.disabled = true;
  clear(resultEl, spinner("Aligning and comparing the runs…"));
  try {
    const body = await analysisRepeatability(data);
    await showResult(resultEl, body, byId(form.sources || []));
  } catch (err) {
    clear(resultEl, errorBox(err, "The repeatability could not be assessed"));
  } finally {
    button.disabled = false;
  }
}

/** "source 12" -> "run 3 (source 12)" where the name is known. */
function runLabel(label, sources) {
  const m = /^source (\d+)$/.exec(label || "");
  const s = m && sources[m[1]];
  return s && s.name ? `${s.name} (source ${s.id})` : label;
}

async function showResult(el, body, sources) {
  const dofs = DOFS.filter((d) => d in (body.resolution || {}));
  const runs = (body.runs || []).map((r) => runLabel(r, sources));
  const plotsEl = h("div", { id: "rep-figures", class: "grid" });
  const pairs = body.pairs || [];
  clear(el,
    h("section", { class: "panel", id: "rep-table" }, h("h2", {}, "Resolution per DOF"),
      table(dofs.map((d) => ({ dof: d })), [
        { label: "DOF", value: (r) => `${r.dof} (${UNITS[r.dof]})` },
        { label: "resolution (mean RMSE between repeats)", num: true, value: (r) => fmtSig(body.resolution[r.dof]) },
        { label: "spread (std over pairs)", num: true, value: (r) => fmtSig(body.spread[r.dof]) },
        { label: "noise per run (resolution / √2)", num: true, value: (r) => fmtSig(body.noise_per_run[r.dof]) },
      ], `${runs.length} runs, ${pairs.length} pairs; in the DOF's unit at the runs' scale`)),
    h("section", { class: "panel", id: "rep-pairs" }, h("h2", {}, "Pairs"),
      table(pairs, [
        { label: "run", value: (p) => runs[p.i] ?? `run ${p.i + 1}` },
        { label: "against run", value: (p) => runs[p.j] ?? `run ${p.j + 1}` },
        { label: "lag, s", num: true, value: (p) => fmt(p.clock && p.clock.lag_s, 3) },
        { label: "samples", num: true, value: (p) => fmt(p.n, 0) },
        ...dofs.map((d) => ({ label: `RMSE ${d}`, num: true, value: (p) => fmtSig(p.rmse[d]) })),
      ], "the second run aligned onto the first's clock")),
    h("section", { class: "panel" }, h("h2", {}, "Runs overlaid"), plotsEl));
  await drawServerFigures(plotsEl, body.figures, "rep-figure");
}
