// One recording's result: six-motion plots, spectra, statistics, the per-frame quality
// (rms_px, points used, lost frames) and a frame viewer with the tracked model drawn.

import { csvUrl, getJob, getSource, getVessel, overlay, sourceRows, sourceSpectrum, sourceStatistics } from "../resources.js";
import { clear, demoBadge, errorBox, h, spinner } from "../dom.js";
import { drawQuality, drawSeries, drawSpectra, filling, renderStatistics, rowsToSeries } from "../analysis_views.js";
import { drawFrameView, describeView } from "../frame_view.js";
import { followJob } from "./recordings.js";
import { atLeast } from "../session.js";

export async function render(view, { sourceId }) {
  view.append(spinner());
  const source = await getSource(sourceId);
  const vessel = await getVessel(source.vessel_id).catch(() => null);
  const scale = vessel && vessel.scale ? vessel.scale : 1;
  const jobId = source.job_id ?? (source.job && source.job.id) ?? (source.latest_job && source.latest_job.id);
  const job = jobId ? await getJob(jobId).catch(() => null) : null;
  clear(view);
  const state = { prototype: false };
  const plotEl = h("div", { class: "plot six", id: "recording-plot" });
  const qualityEl = h("div", { class: "plot", id: "recording-quality" });
  const statsEl = h("div", { id: "recording-stats" });
  const spectraEl = h("div", { class: "plot", id: "recording-spectra" });
  const summary = h("p", { class: "muted", id: "recording-summary" });
  const progressEl = h("div");

  view.append(
    h("div", { class: "row spread" }, h("h1", {}, source.name || `Recording ${source.id}`, " ", demoBadge(source)),
      h("div", { class: "row" },
        h("label", { class: "inline" }, h("input", { type: "checkbox", disabled: scale === 1, onchange: (e) => { state.prototype = e.target.checked; drawAll(); } }), `prototype values (1:${scale})`),
        h("a", { class: "button", href: csvUrl(source.id), download: "" }, "CSV"),
        atLeast("admin") ? h("a", { class: "button", href: `#/seed?source=${source.id}&frame=0` }, "Seed on its first frame") : null)),
    summary, progressEl,
    h("section", { class: "panel" }, h("h2", {}, "Six motions"), plotEl),
    h("div", { class: "grid cols-2" },
      h("section", { class: "panel" }, h("h2", {}, "Statistics"), statsEl),
      h("section", { class: "panel" }, h("h2", {}, "Spectra"), spectraEl)),
    h("section", { class: "panel" }, h("h2", {}, "Measurement quality per frame"), qualityEl),
    frameViewer(source));

  if (job && !["done", "failed", "cancelled"].includes(job.status)) {
    await followJob(progressEl, job.id, source.id);
  }
  let rows = [];
  async function drawAll() {
    await filling(plotEl, "the motions", async () => {
      if (!rows.length) rows = await motionRows(source.id);
      const measured = rows.filter((r) => r.status === "ok").length;
      summary.textContent = `${rows.length} frames, ${measured} measured, ${rows.length - measured} without a measurement` +
        (job && job.fps ? ` · processed at ${job.fps.toFixed(0)} frames/s` : "");
      await drawSeries(plotEl, rowsToSeries(rows), { xType: "linear", prototype: state.prototype, scale, scaleTime: true });
      await drawQuality(qualityEl, rows);
    });
    const scaleName = state.prototype ? "prototype" : "model";
    filling(statsEl, "the statistics", async () => renderStatistics(statsEl, await sourceStatistics(source.id, { scale: scaleName })));
    // (the server scales a recording's statistics and spectra itself: lengths x N, times x sqrt(N))
    filling(spectraEl, "the spectra", async () => drawSpectra(spectraEl, await sourceSpectrum(source.id, { scale: scaleName })));
  }
  await drawAll();
}

/** Every frame's row [{t, frame, surge..., rms_px, n_points, status}] from the motions JSON. */
async function motionRows(sourceId) {
  const body = await sourceRows(sourceId, {});
  const t = body.t || body.t_s || [];
  return t.map((tv, k) => ({
    t: tv, frame: body.frame ? body.frame[k] : k, surge: body.surge[k], sway: body.sway[k], heave: body.heave[k],
    roll: body.roll[k], pitch: body.pitch[k], yaw: body.yaw[k], rms_px: body.rms_px ? body.rms_px[k] : null,
    n_points: body.n_points ? body.n_points[k] : null, status: body.status ? body.status[k] : "ok",
  }));
}

function frameViewer(source) {
  const canvas = h("canvas", { id: "recording-frame", "aria-label": "a frame of the recording with the tracked model" });
  const note = h("p", { class: "small muted" });
  const frame = h("input", { type: "number", min: 0, value: 0, step: 1, id: "frame-number", style: "width:7rem" });
  const show = async () => {
    note.textContent = "loading the frame…";
    try {
      const v = await overlay(source.id, Number(frame.value) || 0);
      await drawFrameView(canvas, v);
      note.textContent = describeView(v);
    } catch (err) {
      clear(note, errorBox(err, "No frame"));
    }
  };
  const step = (d) => { frame.value = Math.max(0, (Number(frame.value) || 0) + d); show(); };
  setTimeout(show, 0);
  return h("section", { class: "panel" }, h("h2", {}, "Frames with the tracked model"),
    h("div", { class: "row" }, h("label", { class: "inline", for: "frame-number" }, "Frame", frame),
      h("button", { type: "button", onclick: () => step(-25) }, "−25"), h("button", { type: "button", onclick: () => step(-1) }, "−1"),
      h("button", { type: "button", onclick: show }, "Show"),
      h("button", { type: "button", onclick: () => step(1) }, "+1"), h("button", { type: "button", onclick: () => step(25) }, "+25")),
    h("div", { class: "frame-box", style: "max-width:60rem;margin-top:0.5rem" }, canvas), note);
}


