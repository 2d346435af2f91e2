// Plotly figures shared by the live, history and recording pages: six rows (surge, sway,
// heave in m; roll, pitch, yaw in deg) on one shared time axis, in the dark theme.
// Plotly.js is served by the API from the installed plotly package (/vendor/plotly.min.js).

export const DOFS = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
export const UNITS = { surge: "m", sway: "m", heave: "m", roll: "deg", pitch: "deg", yaw: "deg" };
export const LENGTHS = new Set(["surge", "sway", "heave"]);
const COLOURS = ["#6cb6ff", "#3ddc84", "#ffc53d", "#ff8ad8", "#c9a2ff", "#5ee7e7"];

export function colour(i) { return COLOURS[i % COLOURS.length]; }

/** Plotly, once its deferred script has run (rejects after 10 s with the reason). */
export function plotly() {
  if (window.Plotly) return Promise.resolve(window.Plotly);
  return new Promise((resolve, reject) => {
    const started = Date.now();
    const poll = setInterval(() => {
      if (window.Plotly) { clearInterval(poll); resolve(window.Plotly); }
      else if (Date.now() - started > 10000) {
        clearInterval(poll);
        reject(new Error("the charting library (/vendor/plotly.min.js) did not load: is the plotly package installed on the server?"));
      }
    }, 50);
  });
}

/** Factor from model to shown values of a DOF: Froude's N for lengths in prototype view. */
export function factor(dof, prototype, scale) {
  return prototype && LENGTHS.has(dof) ? (scale || 1) : 1;
}

export function baseLayout(extra = {}) {
  return {
    paper_bgcolor: "#16212d",
    plot_bgcolor: "#0b1118",
    font: { color: "#f3f6f9", size: 14, family: "system-ui, sans-serif" },
    margin: { l: 70, r: 20, t: 20, b: 40 },
    showlegend: false,
    hovermode: "x unified",
    ...extra,
  };
}

function axisStyle(extra = {}) {
  return { gridcolor: "#2a3a4c", zerolinecolor: "#4a6078", linecolor: "#4a6078", ...extra };
}

/**
 * Layout of the figure with one row per DOF of `dofs` (default all six); rows share the x
 * axis ("coupled" grid). `xType` "date" for wall-clock times, "linear" for seconds into
 * a recording.
 */
export function sixLayout({ xType = "date", prototype = false, xTitle, dofs = DOFS } = {}) {
  const layout = baseLayout({
    grid: { rows: dofs.length, columns: 1, pattern: "coupled", roworder: "top to bottom", ygap: 0.25 },
    xaxis: axisStyle({ type: xType, title: xTitle ? { text: xTitle } : undefined }),
  });
  dofs.forEach((dof, i) => {
    const key = i === 0 ? "yaxis" : `yaxis${i + 1}`;
    layout[key] = axisStyle({ title: { text: `${dof}<br>${UNITS[dof]}`, font: { size: 13 } }, automargin: true });
  });
  layout.annotations = prototype ? [{ text: "prototype (Froude)", xref: "paper", yref: "paper", x: 1, y: 1.02,
    showarrow: false, font: { size: 12, color: "#b6c3d1" }, xanchor: "right" }] : [];
  return layout;
}

/** Empty line traces, one per DOF (scattergl: tens of thousands of points stay fluid). */
export function sixTraces(gl = true, dofs = DOFS) {
  return dofs.map((dof, i) => ({
    type: gl ? "scattergl" : "scatter", mode: "lines", name: dof, x: [], y: [],
    xaxis: "x", yaxis: i === 0 ? "y" : `y${i + 1}`, line: { color: colour(DOFS.indexOf(dof)), width: 1.6 },
    connectgaps: false, hovertemplate: `${dof} %{y:.4g} ${UNITS[dof]}<extra></extra>`,
  }));
}

export const PLOT_CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["lasso2d", "select2d"] };

/**
 * Horizontal criterion lines of one row: `center ± half` spanning the plot width.
 * Returns Plotly shapes (dashed red for the alarm limit, dotted amber for the warning).
 */
export function criterionShapes(row, center, half, warnFraction) {
  const yref = row === 0 ? "y" : `y${row + 1}`;
  const line = (y, colourValue, dash) => ({ type: "line", xref: "x domain", x0: 0, x1: 1, yref, y0: y, y1: y,
    line: { color: colourValue, width: 1.5, dash } });
  const shapes = [line(center + half, "#ff5c5c", "dash"), line(center - half, "#ff5c5c", "dash")];
  if (warnFraction) {
    shapes.push(line(center + half * warnFraction, "#ffc53d", "dot"), line(center - half * warnFraction, "#ffc53d", "dot"));
  }
  return shapes;
}

/**
 * How far from the window's mean a criterion reaches: a peak-to-peak limit spans ±C/2,
 * a zero-to-peak or significant amplitude ±C (the statistics module's definitions).
 */
export function criterionHalfWidth(statistic, limit) {
  return statistic === "peak_to_peak" ? limit / 2 : limit;
}

export function mean(values) {
  let sum = 0;
  let n = 0;
  for (const v of values) if (v !== null && Number.isFinite(v)) { sum += v; n += 1; }
  return n ? sum / n : 0;
}
