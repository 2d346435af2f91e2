// Recordings: upload a video (progress of the upload, then of the processing with frames/s
// and ETA from the job), and the list of recordings with their status.

import { upload } from "../api.js";
import { byId, cancelJob, getJob, listBerths, listCameras, listSources, listVessels } from "../resources.js";
import { clear, demoBadge, every, errorBox, fmtDuration, h, select, spinner, table } from "../dom.js";
import { atLeast } from "../session.js";
import { loadSeed } from "../seeds.js";
import { mountSeeder } from "./seeding.js";

export async function render(view) {
  const listEl = h("div", { id: "recordings-list" }, spinner());
  view.append(h("h1", {}, "Recordings"));
  if (atLeast("operator")) view.append(await uploadPanel(() => refresh()));
  view.append(h("section", { class: "panel" }, h("h2", {}, "Recordings"), listEl));
  const refresh = async () => {
    try {
      const [sources, berths] = await Promise.all([listSources({ kind: "recording" }), listBerths()]);
      const berthsById = byId(berths);
      const recordings = sources.filter((s) => s.kind === "recording");
      clear(listEl, table(recordings, [
        { label: "Recording", value: (s) => h("span", {}, h("a", { href: `#/recordings/${s.id}` }, s.name || `recording ${s.id}`), " ", demoBadge(s)) },
        { label: "Berth", value: (s) => (berthsById[s.berth_id] ? berthsById[s.berth_id].name : s.berth_id) },
        { label: "Status", value: (s) => h("span", { class: statusClass(s.status) }, s.status) },
        { label: "Frame rate", num: true, value: (s) => (s.fps ? `${s.fps.toFixed(2)} fps` : "–") },
        { label: "Uploaded", value: (s) => (s.created_at ? new Date(s.created_at).toLocaleString() : "–") },
      ]));
    } catch (err) {
      clear(listEl, errorBox(err, "Cannot list the recordings"));
    }
  };
  return every(5000, listEl, refresh);
}

function statusClass(status) {
  return { ready: "ok-text", done: "ok-text", failed: "s-alarm", processing: "s-warning", new: "s-warning" }[status] || "";
}

async function uploadPanel(onDone) {
  const [berths, vessels] = await Promise.all([listBerths().catch(() => []), listVessels().catch(() => [])]);
  const berthSel = select(berths.map((b) => [b.id, b.name]), berths[0] && berths[0].id, { id: "up-berth", required: true });
  const cameraSel = h("select", { id: "up-camera", required: true });
  const vesselSel = select(vessels.map((v) => [v.id, v.name]), vessels[0] && vessels[0].id, { id: "up-vessel", required: true });
  const file = h("input", { type: "file", id: "up-file", required: true, accept: "video/*,.mp4,.mkv,.ts,.avi,.mov" });
  const seedMode = select([["unaided", "find the cubes unaided"], ["saved", "the seed saved for this camera and vessel"],
    ["click", "click the points on the first frame now"], ["paste", "paste a seed.json"]], "unaided", { id: "up-seed-mode" });
  const seedText = h("textarea", { id: "up-seed", rows: 4, hidden: true, placeholder: '{"frame": 0, "targets": {...}}' });
  const side = h("input", { id: "up-side", placeholder: "e.g. starboard bow (for unaided detection of symmetric cubes)" });
  const name = h("input", { id: "up-name", maxlength: 200 });
  const seedArea = h("div", { id: "up-seeder" });
  const progress = h("div", { id: "up-progress", "aria-live": "polite" });
  const submit = h("button", { type: "submit", class: "primary", id: "up-submit" }, "Upload and measure");
  let seed = null;

  const fillCameras = async () => {
    const cams = berthSel.value ? await listCameras(berthSel.value).catch(() => []) : [];
    clear(cameraSel, cams.map((c) => h("option", { value: c.id }, c.name)));
  };
  berthSel.addEventListener("change", fillCameras);
  await fillCameras();
  seedMode.addEventListener("change", async () => {
    seedText.hidden = seedMode.value !== "paste";
    clear(seedArea);
    seed = null;
    if (seedMode.value === "saved") {
      const kept = loadSeed(cameraSel.value, vesselSel.value);
      clear(seedArea, kept ? h("p", { class: "ok-text" }, `using the seed saved ${new Date(kept.saved).toLocaleString()}`)
        : errorBox("no seed is saved for this camera and vessel: seed one under Set-up › Seeding, or click the points now"));
      seed = kept ? kept.seed : null;
    } else if (seedMode.value === "click") {
      if (!file.files[0]) { clear(seedArea, errorBox("choose the video file first")); return; }
      clear(seedArea, spinner("Reading the first frame…"));
      const form = new FormData();
      form.append("vessel_id", vesselSel.value);
      form.append("file", file.files[0]);
      try {
        const { firstFrame } = await import("../resources.js");
        const view = await firstFrame(form);
        mountSeeder(seedArea, view, { cameraId: cameraSel.value, vesselId: vesselSel.value, label: "First frame of the file",
          onUse: (s) => { seed = s; clear(seedArea, h("p", { class: "ok-text" }, `seed of ${Object.values(s.targets).reduce((n, t) => n + Object.keys(t).length, 0)} points attached`)); } });
      } catch (err) {
        clear(seedArea, errorBox(err, "No frame"));
      }
    }
  });

  const form = h("form", { class: "stack", id: "upload-form", onsubmit: async (e) => {
    e.preventDefault();
    const body = new FormData();
    body.append("berth_id", berthSel.value);
    body.append("camera_id", cameraSel.value);
    body.append("vessel_id", vesselSel.value);
    if (name.value.trim()) body.append("name", name.value.trim());
    if (side.value.trim()) body.append("viewing_side", side.value.trim());
    const chosen = seedMode.value === "paste" ? seedText.value.trim() : seed ? JSON.stringify(seed) : "";
    if (seedMode.value !== "unaided" && !chosen) { clear(progress, errorBox("no seed chosen: pick one, or find the cubes unaided")); return; }
    if (chosen) body.append("seed", chosen);
    body.append("file", file.files[0]);
    submit.disabled = true;
    try {
      await runUpload(body, progress);
      onDone();
    } finally {
      submit.disabled = false;
    }
  } },
  h("div", { class: "row" }, h("label", { for: "up-berth" }, "Berth", berthSel), h("label", { for: "up-camera" }, "Camera", cameraSel),
    h("label", { for: "up-vessel" }, "Vessel", vesselSel)),
  h("label", { for: "up-file" }, "Video file", file),
  h("label", { for: "up-seed-mode" }, "Where the targets are", seedMode), seedText, seedArea,
  h("label", { for: "up-side" }, "Viewing side (optional)", side),
  h("label", { for: "up-name" }, "Name (optional)", name),
  h("div", {}, submit), progress);
  return h("section", { class: "panel" }, h("h2", {}, "Upload a recording"),
    berths.length ? form : h("p", { class: "muted" }, "Set up a berth with a calibrated camera and a vessel first (Set-up)."));
}

/** Upload with a progress bar, then follow the job until it ends. */
async function runUpload(body, el) {
  const bar = h("progress", { max: 1, value: 0, id: "upload-bar", "aria-label": "upload" });
  const line = h("div", { class: "progress-line" }, h("span", { id: "upload-text" }, "Uploading 0 %"), h("span", {}));
  clear(el, h("h3", {}, "Upload"), bar, line);
  let accepted;
  try {
    const started = performance.now();
    accepted = (await upload("/api/v1/recordings", body, (f) => {
      bar.value = f;
      const seconds = (performance.now() - started) / 1000;
      line.firstChild.textContent = `Uploading ${Math.round(f * 100)} %`;
      line.lastChild.textContent = f > 0 && f < 1 ? `about ${fmtDuration(seconds * (1 - f) / f)} left` : f >= 1 ? "checking the video…" : "";
    })).body;
  } catch (err) {
    el.append(errorBox(err, "Upload refused"));
    return;
  }
  bar.value = 1;
  line.firstChild.textContent = "Uploaded 100 %";
  line.lastChild.textContent = "";
  for (const w of accepted.warnings || []) el.append(h("p", { class: "s-warning" }, w));
  await followJob(el, accepted.job_id, accepted.source_id);
}

export async function followJob(el, jobId, sourceId) {
  const bar = h("progress", { max: 1, value: 0, id: "job-bar", "aria-label": "processing" });
  const text = h("span", { id: "job-text" }, "Queued: waiting for a worker…");
  const rate = h("span", { id: "job-rate" });
  const cancel = h("button", { type: "button", onclick: () => cancelJob(jobId).catch((err) => el.append(errorBox(err))) }, "Cancel");
  el.append(h("h3", {}, `Processing (job ${jobId})`), bar, h("div", { class: "progress-line" }, text, rate), cancel);
  for (;;) {
    let job;
    try {
      job = await getJob(jobId);
    } catch (err) {
      text.textContent = `job state unknown: ${err.message}`;
      await sleep(2000);
      continue;
    }
    const total = job.frames_total || 0;
    bar.value = total ? job.frames_done / total : 0;
    const pct = total ? Math.floor((100 * job.frames_done) / total) : 0;
    text.textContent = job.status === "queued" ? "Queued: waiting for a worker…"
      : `${job.status === "done" ? "Done" : job.status === "running" ? "Processing" : job.status}: ${job.frames_done} of ${total} frames (${pct} %)${job.frames_lost ? `, ${job.frames_lost} lost` : ""}`;
    rate.textContent = job.fps ? `${job.fps.toFixed(0)} frames/s${job.eta_s !== null && job.status === "running" ? ` · ETA ${fmtDuration(job.eta_s)}` : ""}` : "";
    if (["done", "failed", "cancelled"].includes(job.status)) {
      cancel.remove();
      if (job.status === "done") el.append(h("p", {}, h("a", { class: "button primary", href: `#/recordings/${sourceId}`, id: "job-result" }, "See the result")));
      else el.append(errorBox(job.error || `the job ended ${job.status}`, `Job ${job.status}`));
      return job;
    }
    if (!el.isConnected) return job;
    await sleep(1000);
  }
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
