// Seeding (set-up): show the first frame of a recording, a frame of a measured source, a
// camera's live snapshot or a video file's first frame; the operator clicks each named
// point in turn; the seed (seed.json) is saved for the camera and vessel, downloaded, or
// used at once to start the camera's live stream.

import { cameraSnapshot, firstFrame, getSource, listBerths, listCameras, listSources, listVessels, overlay, startStream } from "../resources.js";
import { clear, download, errorBox, h, select, spinner } from "../dom.js";
import { Seeder } from "../seeder.js";
import { saveSeed } from "../seeds.js";

export async function render(view, _params, query) {
  view.append(h("h1", {}, "Seeding"),
    h("p", { class: "muted" }, "Where each target's points are in one frame: the tracker starts from them. A point hidden from the camera is skipped."));
  const work = h("div", { id: "seed-work" });
  if (query.get("source")) {
    await seedSource(work, Number(query.get("source")), Number(query.get("frame") || 0));
  } else if (query.get("camera")) {
    await seedCamera(work, Number(query.get("camera")), Number(query.get("vessel")));
  } else {
    await chooser(work);
  }
  view.append(work);
}

async function chooser(work) {
  clear(work, spinner());
  const [sources, berths, vessels] = await Promise.all([listSources(), listBerths(), listVessels()]);
  const cameras = (await Promise.all(berths.map((b) => listCameras(b.id).catch(() => [])))).flat();
  const recordings = sources.filter((s) => s.kind === "recording");
  const sourcePick = select(recordings.map((s) => [s.id, `${s.name || `recording ${s.id}`} (source ${s.id})`]), "", { "aria-label": "recording" });
  const cameraPick = select(cameras.map((c) => [c.id, c.name]), "", { "aria-label": "camera" });
  const vesselPick = select(vessels.map((v) => [v.id, v.name]), "", { "aria-label": "vessel" });
  const filePick = h("input", { type: "file", accept: "video/*,.mp4,.mkv,.ts,.avi,.mov", "aria-label": "video file" });
  clear(work, h("div", { class: "grid cols-2" },
    h("section", { class: "panel" }, h("h2", {}, "A recording's first frame"),
      recordings.length ? h("div", { class: "row" }, sourcePick, h("button", { type: "button", class: "primary",
        onclick: () => { location.hash = `#/seed?source=${sourcePick.value}&frame=0`; } }, "Show")) : h("p", { class: "muted" }, "No recording uploaded yet.")),
    h("section", { class: "panel" }, h("h2", {}, "A camera's live picture, or a video file"),
      h("div", { class: "row" }, h("label", {}, "Camera", cameraPick), h("label", {}, "Vessel", vesselPick)),
      h("div", { class: "row", style: "margin-top:0.5rem" },
        h("button", { type: "button", class: "primary", onclick: () => { location.hash = `#/seed?camera=${cameraPick.value}&vessel=${vesselPick.value}`; } }, "Live snapshot")),
      h("div", { class: "row", style: "margin-top:0.5rem" }, filePick,
        h("button", { type: "button", onclick: () => seedFile(work, filePick.files[0], Number(cameraPick.value), Number(vesselPick.value)) }, "First frame of the file")))));
}

async function seedSource(work, sourceId, frame) {
  clear(work, spinner("Loading the frame…"));
  const [source, view] = await Promise.all([getSource(sourceId), overlay(sourceId, frame)]);
  mountSeeder(work, view, { cameraId: source.camera_id, vesselId: source.vessel_id, berthId: source.berth_id,
    label: `${source.name || `source ${sourceId}`}, frame ${view.frame ?? "now"}` });
}

async function seedCamera(work, cameraId, vesselId) {
  clear(work, spinner("Taking a snapshot from the camera…"));
  const view = await cameraSnapshot(cameraId, vesselId);
  const berths = await listBerths();
  const cams = (await Promise.all(berths.map((b) => listCameras(b.id).catch(() => [])))).flat();
  const camera = cams.find((c) => c.id === cameraId);
  mountSeeder(work, view, { cameraId, vesselId, berthId: camera && camera.berth_id, live: true, label: `camera ${camera ? camera.name : cameraId}, live` });
}

async function seedFile(work, file, cameraId, vesselId) {
  if (!file) return;
  clear(work, spinner(`Reading the first frame of ${file.name}…`));
  const form = new FormData();
  form.append("vessel_id", String(vesselId));
  form.append("file", file);
  try {
    const view = await firstFrame(form);
    mountSeeder(work, view, { cameraId, vesselId, label: `${file.name}, first frame` });
  } catch (err) {
    clear(work, errorBox(err, "No frame"));
  }
}

/** The seeder with its save actions. Exported for the recordings page's upload flow. */
export function mountSeeder(work, view, { cameraId, vesselId, berthId, live = false, label = "", onUse } = {}) {
  if (!view.targets || !view.targets.length) {
    clear(work, errorBox("the vessel has no target points to seed (choose a vessel)"));
    return null;
  }
  const json = h("pre", { class: "mono small", id: "seed-json", "aria-label": "seed.json" });
  const message = h("div", { "aria-live": "polite" });
  const seeder = new Seeder(view, { onChange: (seed) => { json.textContent = JSON.stringify(seed, null, 1); } });
  const needPoints = () => {
    if (seeder.count() >= 4) return true;
    clear(message, errorBox("place at least 4 points (6 or more over two targets are better)"));
    return false;
  };
  const actions = h("div", { class: "row" },
    onUse ? h("button", { type: "button", class: "primary", id: "seed-use", onclick: () => { if (needPoints()) onUse(seeder.seed()); } }, "Use this seed") : null,
    cameraId && vesselId ? h("button", { type: "button", class: onUse ? null : "primary", id: "seed-save", onclick: () => {
      if (!needPoints()) return;
      saveSeed(cameraId, vesselId, seeder.seed());
      clear(message, h("p", { class: "ok-text" }, "Saved: the next upload or stream of this camera and vessel offers it."));
    } }, "Save for this camera and vessel") : null,
    h("button", { type: "button", onclick: () => { if (needPoints()) download("seed.json", JSON.stringify(seeder.seed(), null, 2)); } }, "Download seed.json"),
    live && berthId ? h("button", { type: "button", onclick: async () => {
      if (!needPoints()) return;
      try {
        const s = await startStream({ berth_id: berthId, camera_id: cameraId, vessel_id: vesselId, seed: seeder.seed() });
        clear(message, h("p", { class: "ok-text" }, `Stream ${s.id} started. `, h("a", { href: `#/berths/${berthId}/live` }, "See it live")));
      } catch (err) {
        clear(message, errorBox(err, "Stream not started"));
      }
    } }, "Start the live stream with this seed") : null);
  clear(work, h("p", { class: "muted" }, label), h("div", { id: "seed-tool" }), actions, message, h("details", {}, h("summary", {}, "seed.json"), json));
  seeder.mount(work.querySelector("#seed-tool")).catch((err) => clear(message, errorBox(err)));
  return seeder;
}
