// Overview: every berth with its vessel, a status colour (normal / warning / alarm / no
// data) and, per DOF, the current windowed statistic against its criterion as a bar.

import { byId, listBerths, listSources, listVessels } from "../resources.js";
import { berthSummary, stateBars } from "../alarms.js";
import { clear, demoBadge, every, h, errorBox, spinner, statusBadge } from "../dom.js";
import { atLeast } from "../session.js";

export async function render(view) {
  const grid = h("div", { class: "berths", "aria-live": "polite" }, spinner("Loading the berths…"));
  view.append(h("div", { class: "row spread" }, h("h1", {}, "Berths"),
    h("span", { class: "muted small", id: "overview-updated" })), grid);
  let cards = {};
  let first = true;

  const refresh = async () => {
    let berths;
    let sources;
    let vessels;
    try {
      [berths, sources, vessels] = await Promise.all([listBerths(), listSources().catch(() => []), listVessels().catch(() => [])]);
    } catch (err) {
      clear(grid, errorBox(err, "Cannot list the berths"));
      return;
    }
    if (!berths.length) {
      clear(grid, h("div", { class: "panel" }, h("p", {}, "No berth is set up yet."),
        atLeast("admin") ? h("a", { class: "button primary", href: "#/setup/berths" }, "Set up a berth")
          : h("p", { class: "muted" }, "An administrator adds berths under Set-up; `make run` installs a demo berth.")));
      cards = {};
      return;
    }
    if (first || Object.keys(cards).join() !== berths.map((b) => b.id).join()) {
      cards = Object.fromEntries(berths.map((b) => [b.id, h("article", { class: "panel berth-card", dataset: { berthId: b.id } })]));
      clear(grid, berths.map((b) => cards[b.id]));
      first = false;
    }
    const vesselsById = byId(vessels);
    await Promise.all(berths.map((b) => fill(cards[b.id], b, sources.filter((s) => s.berth_id === b.id), vesselsById)));
    const stamp = document.getElementById("overview-updated");
    if (stamp) stamp.textContent = `updated ${new Date().toLocaleTimeString()}`;
  };
  const stop = every(5000, grid, refresh);
  return stop;
}

async function fill(card, berth, sources, vesselsById) {
  const live = sources.filter((s) => s.kind === "stream" && s.status === "live");
  const liveVessel = live.length ? vesselsById[live[0].vessel_id] : null;
  let state;
  let problem = null;
  try {
    state = await berthSummary(berth.id, live.length ? live[0].id : null, liveVessel ? liveVessel.scale : 1);
  } catch (err) {
    state = { state: "no_data", dofs: {} };
    problem = err;
  }
  const vesselIds = [...new Set((live.length ? live : sources).map((s) => s.vessel_id))];
  const vesselNames = vesselIds.map((id) => (vesselsById[id] ? vesselsById[id].name : `vessel ${id}`));
  card.className = `panel berth-card st-${state.state}`;
  clear(card,
    h("div", { class: "row spread" },
      h("h2", {}, h("a", { href: `#/berths/${berth.id}/live` }, berth.name), " ", demoBadge(berth)),
      h("span", { class: "big" }, statusBadge(state.state))),
    h("p", { class: "muted" }, vesselNames.length ? `Vessel: ${vesselNames.join(", ")}` : "No vessel measured here yet",
      live.length ? ` · ${live.length} live camera${live.length > 1 ? "s" : ""}` : " · no live camera"),
    problem ? errorBox(problem, "Alarm state") : stateBars(state),
    h("div", { class: "row", style: "margin-top:0.7rem" },
      h("a", { class: "button", href: `#/berths/${berth.id}/live` }, "Live"),
      h("a", { class: "button", href: `#/berths/${berth.id}/history` }, "History")));
}
