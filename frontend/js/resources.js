// Every REST resource the pages read or change, in one place (URL space: notes/contract.md).
// Pages call these functions, never a URL of their own, so an endpoint's shape is read in
// exactly one spot.

import { api, items } from "./api.js";

const V1 = "/api/v1";

// ---- berths, cameras, vessels, sources
export const listBerths = async () => items(await api(`${V1}/berths`));
export const getBerth = (id) => api(`${V1}/berths/${id}`);
export const createBerth = (body) => api(`${V1}/berths`, { method: "POST", body });
export const updateBerth = (id, body) => api(`${V1}/berths/${id}`, { method: "PATCH", body });
export const deleteBerth = (id) => api(`${V1}/berths/${id}`, { method: "DELETE" });

export const listCameras = async (berthId) => items(await api(`${V1}/cameras`, { query: { berth_id: berthId } }));
export const createCamera = (body) => api(`${V1}/cameras`, { method: "POST", body });
export const updateCamera = (id, body) => api(`${V1}/cameras/${id}`, { method: "PATCH", body });
export const deleteCamera = (id) => api(`${V1}/cameras/${id}`, { method: "DELETE" });
export const setCameraCredentials = (id, username, password) => api(`${V1}/cameras/${id}/credentials`, { method: "PUT", body: { username, password } });
export const listCalibrations = async (cameraId) => items(await api(`${V1}/cameras/${cameraId}/calibrations`));
/** form: FormData with a "file" part (camera.json, OpenCV YAML/XML). */
export const addCalibration = (cameraId, form) => api(`${V1}/cameras/${cameraId}/calibrations`, { method: "POST", body: form });
/** form: FormData with "images" parts (board views) and "board" (e.g. chessboard:9x6:0.025). */
export const calibrateFromImages = (cameraId, form) => api(`${V1}/cameras/${cameraId}/calibrations/images`, { method: "POST", body: form });

export const listVessels = async () => items(await api(`${V1}/vessels`));
export const getVessel = (id) => api(`${V1}/vessels/${id}`);
/** Upload a vessel.json document (object) and any mesh files it names (File list). */
export const createVessel = (doc, meshes = []) => {
  const form = new FormData();
  form.append("file", new Blob([JSON.stringify(doc)], { type: "application/json" }), "vessel.json");
  for (const m of meshes) form.append("mesh", m, m.name);
  return api(`${V1}/vessels`, { method: "POST", body: form });
};
export const deleteVessel = (id) => api(`${V1}/vessels/${id}`, { method: "DELETE" });

export const listSources = async (query = {}) => items(await api(`${V1}/sources`, { query }));
export const getSource = (id) => api(`${V1}/sources/${id}`);
export const deleteSource = (id) => api(`${V1}/sources/${id}`, { method: "DELETE" });

// ---- recordings, jobs, streams (existing endpoints)
export const getJob = (id) => api(`${V1}/jobs/${id}`);
export const cancelJob = (id) => api(`${V1}/jobs/${id}/cancel`, { method: "POST" });
export const retryJob = (id) => api(`${V1}/jobs/${id}/retry`, { method: "POST" });
export const listStreams = async (berthId) => items(await api(`${V1}/streams`, { query: { berth_id: berthId } }));
export const startStream = (body) => api(`${V1}/streams`, { method: "POST", body });
export const stopStream = (id) => api(`${V1}/streams/${id}/stop`, { method: "POST" });
export const streamHealth = (id) => api(`${V1}/streams/${id}/health`);
export const liveUrl = (berthId) => `${V1}/berths/${berthId}/live`;

// ---- motions, statistics, spectra (ranges in seconds on the source's clock: t0_s, t1_s)
/** {series: {dof: {t, values}}, gaps, resolution, n_samples} of one source, downsampled to `points`. */
export const sourceMotions = (id, query, signal) => api(`${V1}/sources/${id}/motions`, { query, signal });
/** Every row of a source (t, frame, six motions, rms_px, n_points, status as columns). */
export const sourceRows = (id, query) => api(`${V1}/sources/${id}/motions.json`, { query });
/** {sources: [one sourceMotions body per source with samples in the range]}. */
export const berthMotions = (id, query, signal) => api(`${V1}/berths/${id}/motions`, { query, signal });
/** {windows: [{t0_s, t1_s, n_samples, dofs: {dof: {peak_to_peak, ...}}}]}. */
export const sourceStatistics = (id, query) => api(`${V1}/sources/${id}/statistics`, { query });
/** {sources: [one sourceStatistics body per source with samples]}. */
export const berthStatistics = (id, query) => api(`${V1}/berths/${id}/statistics`, { query });
/** {dofs: {dof: {f_hz, psd, m0, significant_amplitude, peak_period_s, bands}}}. */
export const sourceSpectrum = (id, query) => api(`${V1}/sources/${id}/spectrum`, { query });
export const csvUrl = (id, query = {}) => {
  const url = new URL(`${V1}/sources/${id}/motions.csv`, location.origin);
  for (const [k, v] of Object.entries(query)) if (v !== undefined && v !== null && v !== "") url.searchParams.set(k, v);
  return url.pathname + url.search;
};

// ---- frames (the dashboard's own router, api/routers/frames.py)
export const overlay = (sourceId, frame) => api(`${V1}/sources/${sourceId}/overlay`, { query: { frame } });
export const cameraSnapshot = (cameraId, vesselId) => api(`${V1}/cameras/${cameraId}/snapshot`, { query: { vessel_id: vesselId } });
export const firstFrame = (form) => api(`${V1}/frames/first`, { method: "POST", body: form });

// ---- alarms
export const getCriteria = (berthId) => api(`${V1}/berths/${berthId}/criteria`);
export const putCriteria = (berthId, body) => api(`${V1}/berths/${berthId}/criteria`, { method: "PUT", body });
export const alarmState = (berthId) => api(`${V1}/berths/${berthId}/alarms/state`);
export const alarmEvents = async (query) => items(await api(`${V1}/alarms/events`, { query }));
export const ackEvent = (id, note) => api(`${V1}/alarms/events/${id}/ack`, { method: "POST", body: { note } });
export const listPresets = async () => items(await api(`${V1}/alarms/presets`));

export const listWebhooks = async () => items(await api(`${V1}/webhooks`));
export const createWebhook = (body) => api(`${V1}/webhooks`, { method: "POST", body });
export const deleteWebhook = (id) => api(`${V1}/webhooks/${id}`, { method: "DELETE" });
export const testWebhook = (id) => api(`${V1}/webhooks/${id}/test`, { method: "POST" });
export const webhookDeliveries = async (id) => items(await api(`${V1}/webhooks/${id}/deliveries`));
export const listAllowlist = async () => items(await api(`${V1}/webhook-allowlist`));
export const addAllowlist = (entry, note) => api(`${V1}/webhook-allowlist`, { method: "POST", body: { entry, note: note || null } });
export const deleteAllowlist = (id) => api(`${V1}/webhook-allowlist/${id}`, { method: "DELETE" });

// ---- analysis (api/routers/analysis.py: multipart in, JSON out, nothing stored)
/** form: "motions" file, "reference" file, options; {clock, dofs: {dof: metrics}, figures?}. */
export const analysisCompare = (form) => api(`${V1}/analysis/compare`, { method: "POST", body: form });
/** form: "runs" files and/or "source_ids" ("3,4,5"), "dofs"; {resolution, spread, noise_per_run, pairs, runs, figures?}. */
export const analysisRepeatability = (form) => api(`${V1}/analysis/repeatability`, { method: "POST", body: form });
/** form: "pairs" CSV, "motions" files it names, "scale", "criterion_m"; {rows, summary, criterion_prototype_m, figures?}. */
export const analysisVerification = (form) => api(`${V1}/analysis/verification`, { method: "POST", body: form });

// ---- users
export const listUsers = async () => items(await api(`${V1}/users`));
export const createUser = (body) => api(`${V1}/users`, { method: "POST", body });
export const updateUser = (id, body) => api(`${V1}/users/${id}`, { method: "PATCH", body });

/** {id: thing} of a list. */
export function byId(list) {
  return Object.fromEntries(list.map((x) => [x.id, x]));
}
