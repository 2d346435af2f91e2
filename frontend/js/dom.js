// Small DOM helpers: element building, messages, spinners and number formats.

/**
 * h("button", {class: "primary", onclick: fn}, "Save") -> element. Attributes starting
 * with "on" become listeners; `false`/null attributes are left out; children may be
 * strings, nodes, arrays or null.
 */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === false || value === null || value === undefined) continue;
    if (key.startsWith("on") && typeof value === "function") el.addEventListener(key.slice(2), value);
    else if (key === "class") el.className = value;
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (key === "value") el.value = value;
    else if (key === "checked" || key === "selected" || key === "disabled") el[key] = Boolean(value);
    else el.setAttribute(key, value === true ? "" : value);
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
}

export function clear(el, ...children) {
  el.replaceChildren();
  append(el, children);
  return el;
}

export function spinner(text = "Loading…") {
  return h("p", { class: "loading", role: "status" }, h("span", { class: "spinner", "aria-hidden": "true" }), text);
}

export function errorBox(err, prefix = "") {
  const text = err && err.message ? err.message : String(err);
  return h("div", { class: "error", role: "alert" }, prefix ? `${prefix}: ${text}` : text);
}

/** Show an error in `el` (replacing what it held). */
export function showError(el, err, prefix) {
  clear(el, errorBox(err, prefix));
}

export function statusBadge(state) {
  const s = state || "no_data";
  const words = { normal: "normal", warning: "warning", alarm: "alarm", no_data: "no data" };
  return h("span", { class: `status s-${s}` }, words[s] || s.replace(/_/g, " "));
}

export function demoBadge(thing) {
  const text = `${thing && thing.name || ""} ${thing && thing.description || ""}`;
  return /\[demo\]|^demo\b/i.test(text) ? h("span", { class: "badge demo", title: "synthetic demo data" }, "demo") : null;
}

export function fmt(value, digits = 3) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  if (typeof value !== "number") return String(value);
  if (value !== 0 && Math.abs(value) < 10 ** -digits) return value.toExponential(1);
  return value.toFixed(digits);
}

/** `value` to `digits` significant figures ("0.002350", "1.200e-7"); "–" when missing. */
export function fmtSig(value, digits = 4) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  if (typeof value !== "number") return String(value);
  return value.toPrecision(digits);
}

export function fmtTime(posixSeconds) {
  if (posixSeconds === null || posixSeconds === undefined) return "–";
  return new Date(posixSeconds * 1000).toLocaleString();
}

export function fmtDuration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  const s = Math.round(seconds);
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${s % 60} s`;
  return `${Math.floor(s / 3600)} h ${Math.floor((s % 3600) / 60)} min`;
}

/** Simple table: columns [{label, value: row => text|node, num}] */
export function table(rows, columns, caption) {
  return h("div", { class: "table-wrap" }, h("table", {},
    caption ? h("caption", { class: "muted small" }, caption) : null,
    h("thead", {}, h("tr", {}, columns.map((c) => h("th", { class: c.num ? "num" : null, scope: "col" }, c.label)))),
    h("tbody", {}, rows.length ? rows.map((r) => h("tr", {}, columns.map((c) => h("td", { class: c.num ? "num" : null }, c.value(r)))))
      : h("tr", {}, h("td", { colspan: columns.length, class: "muted" }, "nothing yet")))));
}

export function select(options, current, attrs = {}) {
  return h("select", attrs, options.map(([value, label]) =>
    h("option", { value, selected: String(value) === String(current) }, label)));
}

/** Run `fn` every `ms` while `el` is in the document; returns a stop function. */
export function every(ms, el, fn) {
  let timer = null;
  let stopped = false;
  const tick = async () => {
    if (stopped || !el.isConnected) return;
    try { await fn(); } catch (err) { /* fn shows its own errors */ }
    if (!stopped && el.isConnected) timer = setTimeout(tick, ms);
  };
  tick();
  return () => { stopped = true; clearTimeout(timer); };
}

export function download(filename, text, type = "application/json") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = h("a", { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
