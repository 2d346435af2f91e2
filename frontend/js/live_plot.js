// The live six-row figure: a buffer of one source's samples (model values, up to an hour)
// drawn with Plotly.extendTraces a few times a second, the x axis following the wall clock.

import { DOFS, PLOT_CONFIG, criterionHalfWidth, criterionShapes, factor, mean, plotly, sixLayout, sixTraces } from "./plots.js";

const FLUSH_MS = 250;
const MAX_BUFFER_S = 3700;
// SVG lines up to this many points per motion (5 min at 25 frames/s), WebGL beyond: SVG
// keeps the page responsive where WebGL is drawn in software (headless, some tablets),
// WebGL keeps an hour of samples fluid.
const SVG_UP_TO_POINTS = 8000;

export class LivePlot {
  /** `el` the figure's element; `opts` {windowS, prototype, scale}. */
  constructor(el, opts) {
    this.el = el;
    this.windowS = opts.windowS;
    this.prototype = opts.prototype;
    this.scale = opts.scale || 1;
    this.fps = 25;
    this.t = [];
    this.y = DOFS.map(() => []);
    this.pending = [];
    this.older = DOFS.map(() => ({ t: [], y: [] })); // from the stored motions, before the live ones
    this.follow = true;
    this.criteria = null;
    this.ready = false;
    this.ownRelayout = false;
    this.timer = null;
    this.onFollowChange = null;
  }

  async start() {
    const Plotly = await plotly();
    this.Plotly = Plotly;
    await Plotly.newPlot(this.el, this.traces(), sixLayout({ prototype: this.prototype }), PLOT_CONFIG);
    this.el.on("plotly_relayout", (ev) => {
      if (this.ownRelayout) return;
      if (ev["xaxis.range[0]"] !== undefined || ev["xaxis.range"] !== undefined) this.setFollow(false);
      if (ev["xaxis.autorange"]) this.setFollow(true);
    });
    this.ready = true;
    this.redraw();
    this.timer = setInterval(() => this.flush(), FLUSH_MS);
  }

  traces() {
    return sixTraces(this.windowS * this.fps > SVG_UP_TO_POINTS);
  }

  stop() {
    clearInterval(this.timer);
    if (this.Plotly && this.el.isConnected) this.Plotly.purge(this.el);
  }

  setFollow(value) {
    if (this.follow === value) return;
    this.follow = value;
    if (this.onFollowChange) this.onFollowChange(value);
    if (value) this.moveWindow();
  }

  /** A sample message (t in POSIX s, motions in m and deg, null when not measured). */
  add(sample) {
    this.pending.push(sample);
  }

  /** Frames that never arrived: a break in every line. */
  addGap(tBeforeS) {
    this.pending.push({ t: tBeforeS + 1e-3, gap: true });
  }

  /** Stored motions {dof: {t, values}} (model values, null at gaps) from before the live samples. */
  prepend(series) {
    const first = this.t.length ? this.t[0] : Infinity;
    DOFS.forEach((dof, i) => {
      const s = series[dof] || { t: [], values: [] };
      const keep = s.t.map((t, k) => k).filter((k) => s.t[k] === null || s.t[k] < first);
      this.older[i] = { t: keep.map((k) => s.t[k]), y: keep.map((k) => s.values[k]) };
    });
    this.redraw();
  }

  bufferedSpanS() {
    const firsts = this.older.map((o) => o.t.find((t) => t !== null)).filter((t) => t !== undefined);
    const first = Math.min(this.t.length ? this.t[0] : Infinity, ...firsts);
    return this.t.length ? this.t[this.t.length - 1] - first : 0;
  }

  setWindow(windowS) {
    this.windowS = windowS;
    this.redraw();
  }

  setPrototype(prototype, scale) {
    this.prototype = prototype;
    this.scale = scale || this.scale;
    this.redraw();
  }

  /** criteria {dof: {limit (prototype), statistic}} and the warning fraction. */
  setCriteria(criteria, warningFraction) {
    this.criteria = criteria;
    this.warningFraction = warningFraction;
    this.drawCriteria();
  }

  flush() {
    if (!this.ready || !this.pending.length) {
      if (this.ready && this.follow) this.moveWindow();
      return;
    }
    const batch = this.pending.splice(0);
    const xs = batch.map((s) => new Date(s.t * 1000));
    const ys = DOFS.map((dof) => {
      const f = factor(dof, this.prototype, this.scale);
      return batch.map((s) => (s.gap || s[dof] === null || s[dof] === undefined ? null : s[dof] * f));
    });
    for (const s of batch) {
      this.t.push(s.t);
      DOFS.forEach((dof, i) => this.y[i].push(s.gap ? null : s[dof] ?? null));
    }
    this.trimBuffer();
    const maxPoints = Math.ceil(this.windowS * this.fps * 1.2) + 50;
    this.Plotly.extendTraces(this.el, { x: DOFS.map(() => xs), y: ys }, DOFS.map((_, i) => i), maxPoints);
    if (this.follow) this.moveWindow();
  }

  trimBuffer() {
    const keepFrom = this.t.length ? this.t[this.t.length - 1] - MAX_BUFFER_S : 0;
    let k = 0;
    while (k < this.t.length && this.t[k] < keepFrom) k += 1;
    if (k > 1000) {
      this.t.splice(0, k);
      this.y.forEach((arr) => arr.splice(0, k));
    }
  }

  moveWindow() {
    const end = this.t.length ? this.t[this.t.length - 1] : Date.now() / 1000;
    this.ownRelayout = true;
    this.Plotly.relayout(this.el, { "xaxis.range": [new Date((end - this.windowS) * 1000), new Date(end * 1000)] })
      .finally(() => { this.ownRelayout = false; });
    this.sinceCriteria = (this.sinceCriteria || 0) + 1;
    if (this.sinceCriteria >= 8) { this.sinceCriteria = 0; this.drawCriteria(); }
  }

  /** Everything drawn again from the buffer (window, scale or history changed). */
  redraw() {
    if (!this.ready) return;
    const from = (this.t.length ? this.t[this.t.length - 1] : 0) - this.windowS;
    let k = 0;
    while (k < this.t.length && this.t[k] < from) k += 1;
    const traces = this.traces();
    const xs = this.t.slice(k).map((t) => new Date(t * 1000));
    DOFS.forEach((dof, i) => {
      const f = factor(dof, this.prototype, this.scale);
      const o = this.older[i];
      const ko = o.t.findIndex((t) => t !== null && t >= from);
      const ot = ko < 0 ? [] : o.t.slice(ko);
      const oy = ko < 0 ? [] : o.y.slice(ko);
      traces[i].x = ot.map((t) => (t === null ? null : new Date(t * 1000))).concat(ot.length ? [null] : [], xs);
      traces[i].y = oy.map((v) => (v === null ? null : v * f)).concat(ot.length ? [null] : [], this.y[i].slice(k).map((v) => (v === null ? null : v * f)));
    });
    this.ownRelayout = true;
    this.Plotly.react(this.el, traces, sixLayout({ prototype: this.prototype }), PLOT_CONFIG)
      .finally(() => { this.ownRelayout = false; this.drawCriteria(); if (this.follow) this.moveWindow(); });
  }

  /** Criterion lines around the mean of the samples in view (see plots.criterionHalfWidth). */
  drawCriteria() {
    if (!this.ready || !this.criteria) return;
    const from = (this.t.length ? this.t[this.t.length - 1] : 0) - this.windowS;
    let k = 0;
    while (k < this.t.length && this.t[k] < from) k += 1;
    const shapes = [];
    DOFS.forEach((dof, i) => {
      const c = this.criteria[dof];
      if (!c || !Number.isFinite(c.limit)) return;
      const shown = factor(dof, this.prototype, this.scale);
      const modelLimit = dof === "roll" || dof === "pitch" || dof === "yaw" ? c.limit : c.limit / (this.scale || 1);
      const center = mean(this.y[i].slice(k)) * shown;
      shapes.push(...criterionShapes(i, center, criterionHalfWidth(c.statistic, modelLimit * shown), this.warningFraction));
    });
    this.ownRelayout = true;
    this.Plotly.relayout(this.el, { shapes }).finally(() => { this.ownRelayout = false; });
  }
}
