// Set-up (admins): berths; cameras with their calibrations (a camera.json/YAML file, or
// chessboard/ChArUco photos calibrated on the server with RMS and per-view errors); and
// the tabs of setup_more.js (vessels, criteria, webhooks, users) and seeding.

import {
  addCalibration, calibrateFromImages, createBerth, createCamera, deleteBerth, deleteCamera, listBerths, listCalibrations, listCameras,
  setCameraCredentials, updateCamera,
} from "../resources.js";
import { clear, demoBadge, errorBox, fmt, h, select, spinner, table } from "../dom.js";
import { atLeast } from "../session.js";

const TABS = [["berths", "Berths"], ["cameras", "Cameras"], ["vessels", "Vessels"], ["seeding", "Seeding"],
  ["criteria", "Criteria"], ["webhooks", "Webhooks"], ["users", "Users"]];

export async function render(view, { tab = "berths" }) {
  view.append(h("h1", {}, "Set-up"),
    h("nav", { class: "tabs", "aria-label": "set-up" }, TABS.map(([key, label]) =>
      h("a", { href: `#/setup/${key}`, "aria-current": key === tab ? "page" : null }, label))));
  if (!atLeast("admin")) {
    view.append(errorBox("Set-up is for administrators: sign in as an admin."));
    return;
  }
  const body = h("div", { id: `setup-${tab}` }, spinner());
  view.append(body);
  const pages = { berths: berthsTab, cameras: camerasTab, seeding: seedingTab };
  if (pages[tab]) return pages[tab](body);
  const more = await import("./setup_more.js");
  return more.render(tab, body);
}

function message() {
  return h("div", { "aria-live": "polite" });
}

/** Run `work`, showing its error in `el`; true when it succeeded. */
export async function attempt(el, work, done) {
  clear(el);
  try {
    await work();
    if (done) clear(el, h("p", { class: "ok-text" }, done));
    return true;
  } catch (err) {
    clear(el, errorBox(err));
    return false;
  }
}

async function berthsTab(el) {
  const berths = await listBerths();
  const msg = message();
  const name = h("input", { id: "berth-name", required: true, maxlength: 200 });
  const description = h("input", { id: "berth-description", maxlength: 2000 });
  const depth = h("input", { id: "berth-depth", type: "number", step: "any", min: 0 });
  const heading = h("input", { id: "berth-heading", type: "number", step: "any", min: 0, max: 360 });
  const form = h("form", { class: "stack panel", onsubmit: async (e) => {
    e.preventDefault();
    const body = { name: name.value.trim(), description: description.value.trim() || null };
    if (depth.value) body.water_depth_m = Number(depth.value);
    if (heading.value) body.quay_heading_deg = Number(heading.value);
    if (await attempt(msg, () => createBerth(body), `berth ${body.name} added`)) berthsTab(el);
  } }, h("h2", {}, "Add a berth"),
  h("label", { for: "berth-name" }, "Name", name), h("label", { for: "berth-description" }, "Description", description),
  h("div", { class: "row" }, h("label", { for: "berth-depth" }, "Water depth, m", depth), h("label", { for: "berth-heading" }, "Quay heading, deg", heading)),
  h("div", {}, h("button", { type: "submit", class: "primary" }, "Add berth")), msg);
  clear(el, table(berths, [
    { label: "Berth", value: (b) => h("span", {}, b.name, " ", demoBadge(b)) },
    { label: "Description", value: (b) => b.description || "" },
    { label: "", value: (b) => h("div", { class: "row" },
      h("a", { href: `#/setup/criteria?berth=${b.id}`, class: "button" }, "Criteria"),
      h("button", { type: "button", class: "danger", onclick: async () => {
        if (!confirm(`Delete berth ${b.name}? Its sources must be deleted first.`)) return;
        if (await attempt(msg, () => deleteBerth(b.id))) berthsTab(el);
      } }, "Delete")) },
  ]), form);
}

async function camerasTab(el) {
  const berths = await listBerths();
  if (!berths.length) return clear(el, h("p", {}, "Add a berth first."));
  const msg = message();
  const berthSel = select(berths.map((b) => [b.id, b.name]), berths[0].id, { id: "cam-berth", "aria-label": "berth" });
  const list = h("div", {});
  const show = async () => {
    clear(list, spinner());
    try {
      const cams = await listCameras(berthSel.value);
      clear(list, cams.length ? cams.map((c) => cameraPanel(c, show)) : h("p", { class: "muted" }, "No camera at this berth yet."));
    } catch (err) {
      clear(list, errorBox(err));
    }
  };
  berthSel.addEventListener("change", show);
  const name = h("input", { id: "cam-name", required: true, maxlength: 200 });
  const url = h("input", { id: "cam-url", placeholder: "rtsp://192.0.2.10:554/stream1 (no password here)" });
  const form = h("form", { class: "stack panel", onsubmit: async (e) => {
    e.preventDefault();
    const body = { berth_id: Number(berthSel.value), name: name.value.trim(), stream_url: url.value.trim() || null };
    if (await attempt(msg, () => createCamera(body), `camera ${body.name} added`)) show();
  } }, h("h2", {}, "Add a camera to this berth"), h("label", { for: "cam-name" }, "Name", name),
  h("label", { for: "cam-url" }, "Stream URL (optional)", url), h("div", {}, h("button", { type: "submit", class: "primary" }, "Add camera")), msg);
  clear(el, h("label", { class: "inline", for: "cam-berth" }, "Berth", berthSel), list, form);
  show();
}

function cameraPanel(camera, refresh) {
  const msg = message();
  const calibs = h("div", {}, spinner());
  listCalibrations(camera.id).then((rows) => clear(calibs, table(rows, [
    { label: "Calibration", value: (c) => `#${c.id}` },
    { label: "RMS, px", num: true, value: (c) => fmt(c.rms_px, 3) },
    { label: "From", value: (c) => (c.method === "images" ? `${(c.report && c.report.n_views) || "?"} board views` : (c.report && c.report.filename) || c.method) },
    { label: "Image", value: (c) => (c.image_size || []).join("×") },
    { label: "Active", value: (c) => (c.active ? h("strong", { class: "ok-text" }, "active") : "") },
    { label: "Added", value: (c) => (c.created_at ? new Date(c.created_at).toLocaleString() : "") },
  ]))).catch((err) => clear(calibs, errorBox(err)));
  const fileInput = h("input", { type: "file", accept: ".json,.yaml,.yml,.xml", "aria-label": "calibration file" });
  const photos = h("input", { type: "file", multiple: true, accept: "image/*", "aria-label": "calibration photos" });
  const board = h("input", { value: "chessboard:9x6:0.025", "aria-label": "board", size: 34,
    title: "chessboard:COLSxROWS:SQUARE_M (inner corners) or charuco:COLSxROWS:SQUARE_M:MARKER_M:DICT" });
  const result = h("div", { "aria-live": "polite" });
  const urlInput = h("input", { value: camera.stream_url || "", "aria-label": "stream URL", size: 40 });
  const user = h("input", { "aria-label": "stream user name", autocomplete: "off", size: 14 });
  const pass = h("input", { type: "password", "aria-label": "stream password", autocomplete: "new-password", size: 14 });
  return h("section", { class: "panel", style: "margin-bottom:1rem", dataset: { cameraId: camera.id } },
    h("div", { class: "row spread" }, h("h2", {}, camera.name), h("span", { class: "muted small" }, `camera ${camera.id}`)),
    h("div", { class: "row" }, h("label", {}, "Stream URL", urlInput),
      h("button", { type: "button", onclick: () => attempt(msg, () => updateCamera(camera.id, { stream_url: urlInput.value.trim() || null }), "saved") }, "Save URL"),
      h("a", { class: "button", href: `#/seed?camera=${camera.id}` }, "Seed on a live snapshot"),
      h("button", { type: "button", class: "danger", onclick: async () => {
        if (confirm(`Delete camera ${camera.name}?`) && await attempt(msg, () => deleteCamera(camera.id))) refresh();
      } }, "Delete")),
    h("div", { class: "row" }, h("span", { class: "muted small" }, camera.has_credentials ? "stream log-in stored (never shown)" : "no stream log-in"),
      user, pass, h("button", { type: "button", onclick: () => attempt(msg, () => setCameraCredentials(camera.id, user.value.trim(), pass.value), "log-in stored") }, "Store log-in")),
    h("h3", {}, "Calibrations"), calibs,
    h("div", { class: "grid cols-2" },
      h("fieldset", {}, h("legend", {}, "Upload a calibration file"), h("div", { class: "row" }, fileInput,
        h("button", { type: "button", onclick: () => calibrate(camera.id, "file", [fileInput.files[0]], null, result, refresh) }, "Upload"))),
      h("fieldset", {}, h("legend", {}, "Calibrate from photos of a board"), h("div", { class: "row" }, photos, board,
        h("button", { type: "button", onclick: () => calibrate(camera.id, "images", [...photos.files], board.value, result, refresh) }, "Calibrate")))),
    result, msg);
}

async function calibrate(cameraId, field, files, board, el, refresh) {
  if (!files.length || !files[0]) return clear(el, errorBox("choose the file(s) first"));
  const form = new FormData();
  for (const f of files) form.append(field, f);
  if (board) form.append("board", board);
  clear(el, spinner(field === "images" ? `Calibrating from ${files.length} photos…` : "Uploading…"));
  try {
    const out = field === "images" ? await calibrateFromImages(cameraId, form) : await addCalibration(cameraId, form);
    clear(el, calibrationReport(out));
    setTimeout(refresh, 1500);
  } catch (err) {
    clear(el, errorBox(err, "Not calibrated"));
  }
}

/** RMS and, for photos, the error of every view (the worst views are candidates to drop). */
export function calibrationReport(out) {
  const report = out.report || {};
  const rows = report.per_view || [];
  const skipped = report.skipped || [];
  return h("div", { class: "panel", id: "calibration-report" },
    h("p", {}, h("strong", { class: "ok-text" }, "Calibration stored"), ` · RMS ${fmt(out.rms_px, 3)} px`,
      out.image_size ? ` · ${out.image_size.join("×")}` : "", out.active ? " · now active" : ""),
    rows.length ? table(rows, [
      { label: "View", value: (r) => r.view },
      { label: "RMS, px", num: true, value: (r) => fmt(r.rms_px, 3) },
      { label: "", value: (r) => (r.drop_suggested ? h("span", { class: "s-warning" }, "above twice the median: consider dropping it") : "") },
    ], "per-view reprojection error") : null,
    skipped.length ? h("p", { class: "s-warning" }, `not used: ${skipped.map((r) => `${r.view} (${r.reason})`).join("; ")}`) : null);
}

function seedingTab(el) {
  clear(el, h("div", { class: "panel" },
    h("p", {}, "Seeding tells the tracker where each target's points are in one frame: the first frame of a recording, a live snapshot of a camera, or a video file's first frame."),
    h("a", { class: "button primary", href: "#/seed" }, "Open the seeding tool")));
}
