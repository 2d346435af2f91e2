// Seeds kept in this browser per camera and vessel, for the next upload or stream start.

const key = (cameraId, vesselId) => `vm.seed.camera${cameraId}.vessel${vesselId}`;

export function saveSeed(cameraId, vesselId, seed) {
  localStorage.setItem(key(cameraId, vesselId), JSON.stringify({ seed, saved: new Date().toISOString() }));
}

/** {seed, saved} or null. */
export function loadSeed(cameraId, vesselId) {
  try {
    return JSON.parse(localStorage.getItem(key(cameraId, vesselId)) || "null");
  } catch {
    return null;
  }
}
