// The dashboard's shell: a hash router, the header (who is signed in) and the health line.
// Each page module exports render(view, params, query) and may return a cleanup function,
// called when the page is left (to close live connections and timers).

import { api, onUnauthorized } from "./api.js";
import { clear, h, errorBox, every } from "./dom.js";
import { atLeast, logout, refreshSession, session, signedIn } from "./session.js";

const ROUTES = [
  [/^\/?$/, "overview", () => import("./pages/overview.js")],
  [/^\/login$/, "login", () => import("./pages/login.js")],
  [/^\/berths\/(\d+)(?:\/live)?$/, "overview", () => import("./pages/live.js"), ["berthId"]],
  [/^\/history$/, "history", () => import("./pages/history.js")],
  [/^\/berths\/(\d+)\/history$/, "history", () => import("./pages/history.js"), ["berthId"]],
  [/^\/recordings$/, "recordings", () => import("./pages/recordings.js")],
  [/^\/recordings\/(\d+)$/, "recordings", () => import("./pages/recording.js"), ["sourceId"]],
  [/^\/setup$/, "setup", () => import("./pages/setup.js")],
  [/^\/setup\/([a-z]+)$/, "setup", () => import("./pages/setup.js"), ["tab"]],
  [/^\/seed$/, "setup", () => import("./pages/seeding.js")],
  [/^\/analysis$/, "analysis", () => import("./pages/analysis.js")],
  [/^\/analysis\/(repeatability|verification)$/, "analysis", () => import("./pages/analysis.js"), ["tab"]],
];

const view = document.getElementById("view");
let cleanup = null;
let generation = 0;

function parseHash() {
  const raw = location.hash.replace(/^#/, "") || "/";
  const [path, search] = raw.split("?");
  return { path, query: new URLSearchParams(search || "") };
}

async function route() {
  const mine = ++generation;
  if (typeof cleanup === "function") {
    try { cleanup(); } catch (err) { console.warn("cleanup failed", err); }
  }
  cleanup = null;
  const { path, query } = parseHash();
  const found = ROUTES.find(([re]) => re.test(path));
  if (!found) {
    clear(view, h("h1", {}, "Not found"), h("p", {}, `There is no page ${path}. `, h("a", { href: "#/" }, "Back to the overview")));
    return;
  }
  const [re, nav, load, names = []] = found;
  const match = path.match(re);
  const params = Object.fromEntries(names.map((n, i) => [n, match[i + 1]]));
  markNav(nav);
  if (!session() && nav !== "login") {
    location.hash = `#/login?next=${encodeURIComponent(location.hash)}`;
    return;
  }
  try {
    const page = await load();
    if (mine !== generation) return; // the user went on meanwhile
    clear(view);
    cleanup = await page.render(view, params, query);
    view.focus({ preventScroll: true });
  } catch (err) {
    if (mine !== generation) return;
    console.warn(err);
    clear(view, errorBox(err, "This page could not be shown"));
  }
}

function markNav(nav) {
  for (const a of document.querySelectorAll("[data-nav]")) {
    if (a.dataset.nav === nav) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  }
}

export function renderWho() {
  const who = document.getElementById("who");
  const me = session();
  for (const a of document.querySelectorAll("[data-role]")) a.hidden = !atLeast(a.dataset.role);
  if (!me) return clear(who);
  if (!signedIn()) {
    return clear(who, h("span", {}, `viewing as guest (${me.role})`), h("a", { class: "button", href: "#/login" }, "Sign in"));
  }
  clear(who, h("span", {}, `${me.email} · ${me.role}`),
    h("button", { type: "button", onclick: async () => { await logout(); renderWho(); location.hash = "#/login"; } }, "Sign out"));
}

function watchHealth() {
  const el = document.getElementById("health");
  every(10000, el, async () => {
    try {
      const body = await api("/api/health");
      const bad = ["database", "queue"].filter((k) => body[k] !== "ok");
      el.textContent = bad.length ? `Service: ${bad.map((k) => `${k} ${body[k]}`).join("; ")}` : `Service ok · version ${body.version}`;
      el.className = bad.length ? "s-alarm" : "muted";
    } catch (err) {
      el.textContent = `Service: ${err.message}`;
      el.className = "s-alarm";
    }
  });
}

async function start() {
  onUnauthorized(async () => {
    await refreshSession().catch(() => null);
    renderWho();
    if (!session() && !location.hash.startsWith("#/login")) {
      location.hash = `#/login?next=${encodeURIComponent(location.hash)}`;
    }
  });
  try {
    await refreshSession();
  } catch (err) {
    clear(view, errorBox(err, "Cannot reach the server"));
  }
  renderWho();
  watchHealth();
  window.addEventListener("hashchange", route);
  route();
}

start();
