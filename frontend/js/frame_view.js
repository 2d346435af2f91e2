// Drawing a frame view (GET /api/v1/sources/{id}/overlay): the picture with the model's
// edges projected at the measured pose, so the operator sees whether tracking is right.

const EDGE = "#3ddc84";
const POINT = "#ffd84d";

function loadImage(src) {
  return new Promise((resolve, reject) => {
    const img = new Image();
    img.onload = () => resolve(img);
    img.onerror = () => reject(new Error("the frame image could not be decoded"));
    img.src = src;
  });
}

/**
 * Draw `view` into `canvas` at the picture's own size (CSS scales it). Image coordinates
 * are raw pixels with the origin at the centre of the top-left pixel, hence the +0.5.
 */
export async function drawFrameView(canvas, view) {
  const img = await loadImage(view.image);
  const [w, h] = view.image_size;
  canvas.width = w;
  canvas.height = h;
  const ctx = canvas.getContext("2d");
  ctx.drawImage(img, 0, 0, w, h);
  if (!view.projected) return;
  const px = Math.max(1.5, w / 640);
  ctx.lineWidth = px;
  ctx.strokeStyle = EDGE;
  ctx.fillStyle = POINT;
  for (const target of view.targets) {
    const pts = view.projected[target.name];
    if (!pts) continue;
    ctx.beginPath();
    for (const [a, b] of target.edges) {
      if (!pts[a] || !pts[b]) continue;
      ctx.moveTo(pts[a][0] + 0.5, pts[a][1] + 0.5);
      ctx.lineTo(pts[b][0] + 0.5, pts[b][1] + 0.5);
    }
    ctx.stroke();
    for (const name of target.points) {
      if (!pts[name]) continue;
      ctx.fillRect(pts[name][0] + 0.5 - px, pts[name][1] + 0.5 - px, 2 * px, 2 * px);
    }
  }
}

/** One line saying what the picture shows. */
export function describeView(view) {
  const parts = [];
  if (view.frame !== null && view.frame !== undefined) parts.push(`frame ${view.frame}`);
  if (view.t !== null && view.t !== undefined) {
    parts.push(view.t > 1e9 ? new Date(view.t * 1000).toLocaleTimeString() : `t = ${view.t.toFixed(3)} s`);
  }
  if (view.sample && view.sample.status === "ok") {
    parts.push(`model drawn at the measured pose (rms ${view.sample.rms_px === null ? "–" : view.sample.rms_px.toFixed(2)} px, ${view.sample.n_points} points)`);
  } else if (view.note) parts.push(view.note);
  return parts.join(" · ");
}
