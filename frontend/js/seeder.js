// The seeding tool: a frame is shown and the operator clicks each named point of the
// vessel's targets in turn (zoom, pan, undo, skip a hidden point); the result is a seed.json
// document (../shared/formats.md): {"frame": N, "targets": {target: {point: [x, y]}}}.
//
// Coordinates: raw image pixels with the origin at the centre of the top-left pixel. The
// canvas shows image position u = x + 0.5 at canvas position (u - ox) * s (CSS px), so a
// click at canvas (cx, cy) is x = cx / s + ox - 0.5. The view (s, ox, oy) is kept in the
// canvas's data-scale, data-ox and data-oy attributes.
//
// Keys: arrows move the cross (Shift: 10 px), Enter places the point there, S skips it,
// Backspace or Ctrl+Z undoes, + and - zoom, 0 fits the picture.

import { h, clear } from "./dom.js";

export class Seeder {
  /** `view` a frame view (image, image_size, frame, targets). `onChange(seed)` after each step. */
  constructor(view, { onChange } = {}) {
    this.view = view;
    this.onChange = onChange || (() => {});
    this.order = view.targets.flatMap((t) => t.points.map((p) => ({ target: t.name, point: p })));
    this.placed = {};
    this.skipped = new Set();
    this.history = [];
    this.index = 0;
    [this.w, this.hgt] = view.image_size;
    this.cursor = [this.w / 2, this.hgt / 2];
    this.s = 1; this.ox = 0; this.oy = 0;
    this.canvas = h("canvas", { class: "seed-canvas", tabindex: "0", id: "seed-canvas",
      "aria-label": "frame to seed: click the point asked for, or use the arrow keys and Enter" });
    this.prompt = h("p", { class: "prompt", "aria-live": "assertive", id: "seed-prompt" });
    this.list = h("ol", { class: "point-list", id: "seed-points" });
    this.sketch = h("div", { "aria-hidden": "true" });
    this.el = this.build();
  }

  build() {
    const zoomIn = () => this.zoomAt(this.toCanvas(...this.cursor), 1.6);
    const zoomOut = () => this.zoomAt(this.toCanvas(...this.cursor), 1 / 1.6);
    return h("div", { class: "seed-layout" },
      h("div", {}, this.canvas,
        h("div", { class: "row", style: "margin-top:0.5rem" },
          h("button", { type: "button", onclick: zoomIn, "aria-label": "zoom in" }, "Zoom +"),
          h("button", { type: "button", onclick: zoomOut, "aria-label": "zoom out" }, "Zoom −"),
          h("button", { type: "button", onclick: () => this.fit() }, "Fit"),
          h("button", { type: "button", id: "seed-undo", onclick: () => this.undo() }, "Undo"),
          h("button", { type: "button", id: "seed-skip", onclick: () => this.skip() }, "Hidden: skip this point"),
          h("span", { class: "small muted" }, "Wheel or + − to zoom, drag to pan; ", h("kbd", {}, "←↑→↓"), " ", h("kbd", {}, "Enter"), " ",
            h("kbd", {}, "S"), " skip, ", h("kbd", {}, "Backspace"), " undo"))),
      h("div", {}, this.prompt, this.sketch, this.list));
  }

  /** Put the tool into `container` and load the picture. */
  async mount(container) {
    clear(container, this.el);
    this.img = await new Promise((resolve, reject) => {
      const img = new Image();
      img.onload = () => resolve(img);
      img.onerror = () => reject(new Error("the frame image could not be decoded"));
      img.src = this.view.image;
    });
    this.bind();
    let width = 0;
    new ResizeObserver(() => {
      const w = this.canvas.getBoundingClientRect().width;
      if (Math.abs(w - width) > 1) { width = w; this.fit(); }
    }).observe(this.canvas);
    this.fit();
    this.update();
  }

  bind() {
    const c = this.canvas;
    let down = null;
    c.addEventListener("pointerdown", (e) => { down = { x: e.offsetX, y: e.offsetY, ox: this.ox, oy: this.oy, moved: false }; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointermove", (e) => {
      if (!down) return;
      const dx = e.offsetX - down.x;
      const dy = e.offsetY - down.y;
      if (Math.hypot(dx, dy) > 4) down.moved = true;
      if (down.moved) { this.ox = down.ox - dx / this.s; this.oy = down.oy - dy / this.s; this.draw(); }
    });
    c.addEventListener("pointerup", (e) => {
      if (down && !down.moved && e.button === 0) this.place(this.toImage(e.offsetX, e.offsetY));
      down = null;
    });
    c.addEventListener("wheel", (e) => { e.preventDefault(); this.zoomAt([e.offsetX, e.offsetY], e.deltaY < 0 ? 1.25 : 0.8); }, { passive: false });
    c.addEventListener("keydown", (e) => this.key(e));
  }

  key(e) {
    const step = e.shiftKey ? 10 : 1;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (moves[e.key]) {
      this.cursor = [this.cursor[0] + moves[e.key][0], this.cursor[1] + moves[e.key][1]];
      this.draw();
    } else if (e.key === "Enter" || e.key === " ") this.place(this.cursor);
    else if (e.key === "Backspace" || (e.key === "z" && (e.ctrlKey || e.metaKey))) this.undo();
    else if (e.key === "s" || e.key === "S") this.skip();
    else if (e.key === "+" || e.key === "=") this.zoomAt(this.toCanvas(...this.cursor), 1.6);
    else if (e.key === "-") this.zoomAt(this.toCanvas(...this.cursor), 1 / 1.6);
    else if (e.key === "0") this.fit();
    else return;
    e.preventDefault();
  }

  toImage(cx, cy) { return [cx / this.s + this.ox - 0.5, cy / this.s + this.oy - 0.5]; }
  toCanvas(x, y) { return [(x + 0.5 - this.ox) * this.s, (y + 0.5 - this.oy) * this.s]; }

  fit() {
    const r = this.canvas.getBoundingClientRect();
    if (!r.width || !r.height) return;
    this.s = Math.min(r.width / this.w, r.height / this.hgt);
    this.ox = -(r.width / this.s - this.w) / 2;
    this.oy = -(r.height / this.s - this.hgt) / 2;
    this.draw();
  }

  zoomAt([cx, cy], k) {
    const [u, v] = [cx / this.s + this.ox, cy / this.s + this.oy];
    this.s = Math.min(64, Math.max(0.05, this.s * k));
    this.ox = u - cx / this.s;
    this.oy = v - cy / this.s;
    this.draw();
  }

  current() { return this.order[this.index] || null; }

  place([x, y]) {
    const cur = this.current();
    if (!cur) return;
    const xy = [Math.round(x * 10) / 10, Math.round(y * 10) / 10];
    this.history.push(this.index);
    (this.placed[cur.target] ||= {})[cur.point] = xy;
    this.cursor = xy;
    this.advance();
  }

  skip() {
    if (!this.current()) return;
    this.history.push(this.index);
    this.skipped.add(this.key_(this.current()));
    this.advance();
  }

  key_(p) { return `${p.target}/${p.point}`; }

  advance() {
    this.index += 1;
    this.update();
  }

  undo() {
    if (!this.history.length) return;
    this.index = this.history.pop();
    const cur = this.current();
    this.skipped.delete(this.key_(cur));
    if (this.placed[cur.target]) {
      delete this.placed[cur.target][cur.point];
      if (!Object.keys(this.placed[cur.target]).length) delete this.placed[cur.target];
    }
    this.update();
  }

  /** The seed.json document so far. */
  seed() {
    return { frame: this.view.frame ?? 0, targets: JSON.parse(JSON.stringify(this.placed)) };
  }

  count() { return Object.values(this.placed).reduce((n, pts) => n + Object.keys(pts).length, 0); }

  update() {
    const cur = this.current();
    this.prompt.textContent = cur ? `Click ${cur.target} · ${cur.point} (${this.index + 1} of ${this.order.length})`
      : `All points done: ${this.count()} placed, ${this.skipped.size} hidden.`;
    clear(this.list, this.order.map((p, i) => {
      const xy = this.placed[p.target] && this.placed[p.target][p.point];
      const cls = i === this.index ? "current" : xy ? "done" : this.skipped.has(this.key_(p)) ? "skipped" : "";
      return h("li", { class: cls }, `${p.target} ${p.point}`, xy ? `  (${xy[0].toFixed(1)}, ${xy[1].toFixed(1)})` : "");
    }));
    const currentLi = this.list.querySelector(".current");
    if (currentLi) currentLi.scrollIntoView({ block: "nearest" });
    clear(this.sketch, cur ? targetSketch(this.view.targets.find((t) => t.name === cur.target), cur.point) : null);
    this.draw();
    this.onChange(this.seed());
  }

  draw() {
    const c = this.canvas;
    const r = c.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    c.width = Math.round(r.width * dpr);
    c.height = Math.round(r.height * dpr);
    Object.assign(c.dataset, { scale: this.s, ox: this.ox, oy: this.oy });
    if (!this.img) return;
    const ctx = c.getContext("2d");
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, c.width, c.height);
    ctx.imageSmoothingEnabled = this.s < 2;
    ctx.setTransform(dpr * this.s, 0, 0, dpr * this.s, -dpr * this.s * this.ox, -dpr * this.s * this.oy);
    ctx.drawImage(this.img, 0, 0);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.font = "13px system-ui, sans-serif";
    for (const [target, pts] of Object.entries(this.placed)) {
      for (const [name, [x, y]] of Object.entries(pts)) {
        const [cx, cy] = this.toCanvas(x, y);
        cross(ctx, cx, cy, 7, "#ffd84d");
        ctx.fillStyle = "#ffd84d";
        ctx.fillText(`${target} ${name}`, cx + 8, cy - 8);
      }
    }
    const [kx, ky] = this.toCanvas(...this.cursor);
    cross(ctx, kx, ky, 12, "#6cb6ff");
  }
}

function cross(ctx, x, y, r, colour) {
  ctx.strokeStyle = "#000";
  ctx.lineWidth = 3;
  ctx.beginPath(); ctx.moveTo(x - r, y); ctx.lineTo(x + r, y); ctx.moveTo(x, y - r); ctx.lineTo(x, y + r); ctx.stroke();
  ctx.strokeStyle = colour;
  ctx.lineWidth = 1.5;
  ctx.beginPath(); ctx.moveTo(x - r, y); ctx.lineTo(x + r, y); ctx.moveTo(x, y - r); ctx.lineTo(x, y + r); ctx.stroke();
}

/**
 * A small drawing of the target with the asked-for point marked, seen from above, aft and
 * to starboard (vessel axes: x forward, y port, z up), so "+x-y+z" has a place to look at.
 */
export function targetSketch(target, point) {
  if (!target || !target.points_m) return null;
  const names = Object.keys(target.points_m);
  const proj = ([x, y, z]) => [x - 0.55 * y, -z - 0.35 * y];
  const uv = Object.fromEntries(names.map((n) => [n, proj(target.points_m[n])]));
  const us = names.map((n) => uv[n][0]);
  const vs = names.map((n) => uv[n][1]);
  const [u0, u1, v0, v1] = [Math.min(...us), Math.max(...us), Math.min(...vs), Math.max(...vs)];
  const k = Math.min(150 / (u1 - u0 || 1), 100 / (v1 - v0 || 1));
  const at = (n) => [15 + (uv[n][0] - u0) * k, 15 + (uv[n][1] - v0) * k];
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("viewBox", `0 0 ${30 + (u1 - u0) * k} ${30 + (v1 - v0) * k}`);
  svg.setAttribute("width", "180");
  for (const [a, b] of target.edges || []) {
    const line = document.createElementNS(ns, "line");
    const [x1, y1] = at(a);
    const [x2, y2] = at(b);
    Object.entries({ x1, y1, x2, y2, stroke: "#b6c3d1", "stroke-width": 1.5 }).forEach(([key, v]) => line.setAttribute(key, v));
    svg.append(line);
  }
  for (const n of names) {
    const dot = document.createElementNS(ns, "circle");
    const [cx, cy] = at(n);
    Object.entries({ cx, cy, r: n === point ? 6 : 2.5, fill: n === point ? "#ffd84d" : "#6cb6ff" }).forEach(([key, v]) => dot.setAttribute(key, v));
    svg.append(dot);
  }
  return h("figure", { style: "margin:0 0 0.6rem" }, svg, h("figcaption", { class: "small muted" }, `${target.name}: the marked corner (bow to the right, port away from you)`));
}
