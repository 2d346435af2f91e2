// Analysis › Static verification (POST /api/v1/analysis/verification, figures=true): a list
// of static tests, each a recording (stored, or a motions file) held still in a displaced
// pose over a time window, with the known displacement of one DOF. The page writes the
// pairs CSV of docs/formats-analysis.md from the rows (tests of the same recording and
// window with different DOFs become one pose, so that the other moved DOFs do not count
// as crosstalk), and shows the % error table (the source study's Tables 1-6) and the
// accuracy-against-displacement figures with the prototype criterion line (Figures 6, 7, 10).

import { analysisVerification, listSources } from "../resources.js";
import { clear, errorBox, fmt, fmtSig, h, select, spinner, table } from "../dom.js";
import { DOFS, LENGTHS, UNITS } from "../plots.js";
import { drawServerFigures } from "../analysis_views.js";

const FILE = "file";

export async function render(view) {
  const resultEl = h("div", { id: "ver-result", "aria-live": "polite" });
  const rowsEl = h("tbody", { id: "ver-rows" });
  const settings = h("div", { class: "row" },
    h("label", {}, "Unit of the known lengths", select([["m", "m"], ["cm", "cm"], ["mm", "mm"]], "m", { id: "ver-length-unit" })),
    h("label", {}, "Unit of the known angles", select([["deg", "deg"], ["rad", "rad"]], "deg", { id: "ver-angle-unit" })),
    h("label", {}, "Scale N of the 1:N model (blank: full scale)",
      h("input", { type: "number", id: "ver-scale", min: "0", step: "any", placeholder: "full scale" })),
    h("label", {}, "Criterion at prototype scale, m",
      h("input", { type: "number", id: "ver-criterion", min: "0", step: "any", value: "0.1" })));
  const addBtn = h("button", { type: "button", id: "ver-add" }, "Add a test");
  const form = h("form", { class: "stack wide", id: "ver-form" }, settings,
    h("div", { class: "table-wrap" }, h("table", {},
      h("caption", { class: "muted small" }, "one known displacement per line; the recording's motions must be relative to the undisplaced pose"),
      h("thead", {}, h("tr", {}, ["#", "recording", "from, s", "to, s", "DOF", "known displacement", ""].map((t) => h("th", { scope: "col" }, t)))),
      rowsEl)),
    h("div", { class: "row" }, addBtn, h("button", { type: "submit", class: "primary" }, "Make the report")));
  view.append(
    h("section", { class: "panel" }, h("h2", {}, "Static verification against known displacements"),
      h("p", { class: "small muted" },
        "For each test the measured value is the median over the window (blank: the whole recording); error = measured − known, % error = 100·|error| / |known|. ",
        "Crosstalk is the largest motion of the DOFs that were not moved. Translation errors are judged at prototype scale against the criterion."),
      form),
    resultEl);
  let sources = [];
  try {
    sources = await listSources({ limit: 500 });
  } catch (err) {
    resultEl.append(errorBox(err, "The recordings could not be listed (motions files can still be used)"));
  }
  const addRow = () => rowsEl.append(testRow(sources, rowsEl));
  addBtn.addEventListener("click", addRow);
  addRow();
  form.addEventListener("submit", (e) => { e.preventDefault(); submit(form, rowsEl, sources, resultEl); });
}

function testRow(sources, rowsEl) {
  const n = rowsEl.children.length + 1;
  const options = [...sources.map((s) => [s.id, `${s.name || `${s.kind} ${s.id}`} (source ${s.id})`]), [FILE, "a motions file…"]];
  const file = h("input", { type: "file", class: "ver-file", accept: ".csv,.json,.txt", hidden: sources.length > 0, "aria-label": "motions file" });
  const source = select(options, options[0][0], { class: "ver-source", "aria-label": "recording",
    onchange: (e) => { file.hidden = e.target.value !== FILE; } });
  const tr = h("tr", { class: "ver-row" },
    h("td", { class: "ver-n" }, String(n)),
    h("td", {}, source, file),
    h("td", {}, h("input", { type: "number", class: "ver-start", step: "any", placeholder: "start", "aria-label": "window start, s" })),
    h("td", {}, h("input", { type: "number", class: "ver-end", step: "any", placeholder: "end", "aria-label": "window end, s" })),
    h("td", {}, select(DOFS.map((d) => [d, d]), "surge", { class: "ver-dof", "aria-label": "DOF" })),
    h("td", {}, h("input", { type: "number", class: "ver-known", step: "any", required: true, "aria-label": "known displacement" })),
    h("td", {}, h("button", { type: "button", class: "ver-remove", onclick: () => { tr.remove(); renumber(rowsEl); } }, "Remove")));
  return tr;
}

function renumber(rowsEl) {
  [...rowsEl.children].forEach((tr, i) => { tr.querySelector(".ver-n").textContent = String(i + 1); });
}

/** The rows as tests {n, motions, file, start, end, dof, known}; throws an Error naming the bad row. */
function readTests(rowsEl, sources) {
  const names = Object.fromEntries(sources.map((s) => [String(s.id), s.name || `${s.kind} ${s.id}`]));
  const tests = [...rowsEl.children].map((tr, i) => {
    const n = i + 1;
    const pick = tr.querySelector(".ver-source").value;
    const file = pick === FILE ? tr.querySelector(".ver-file").files[0] : null;
    if (pick === FILE && !file) throw new Error(`test ${n}: choose the motions file`);
    const known = Number(tr.querySelector(".ver-known").value);
    if (!tr.querySelector(".ver-known").value || !Number.isFinite(known) || known === 0) {
      throw new Error(`test ${n}: the known displacement must be a non-zero number (a % error needs it)`);
    }
    const start = tr.querySelector(".ver-start").value;
    const end = tr.querySelector(".ver-end").value;
    if (start !== "" && end !== "" && Number(end) <= Number(start)) throw new Error(`test ${n}: the window ends (${end} s) before it starts (${start} s)`);
    const motions = file ? file.name : `source:${pick}`;
    return { n, motions, file, start, end, dof: tr.querySelector(".ver-dof").value, known,
      name: file ? file.name : `${names[pick]} (source ${pick})` };
  });
  if (!tests.length) throw new Error("add at least one test");
  const byName = {};
  for (const t of tests.filter((x) => x.file)) {
    if (byName[t.motions] && byName[t.motions] !== t.file) throw new Error(`two different files are named ${t.motions}: rename one (files are matched by name)`);
    byName[t.motions] = t.file;
  }
  return { tests, files: Object.values(byName) };
}

function csvField(text) {
  return /[",\n]/.test(text) ? `"${text.replace(/"/g, '""')}"` : text;
}

/**
 * The pairs CSV of the tests and, per file line, the tests it holds. Tests of one
 * recording and window with different DOFs are one pose (one line).
 */
export function pairsCsv(tests, lengthUnit, angleUnit) {
  const header = [`# length_unit: ${lengthUnit}`, `# angle_unit: ${angleUnit}`, `motions,start_s,end_s,${DOFS.join(",")}`];
  const poses = [];
  for (const t of tests) {
    const pose = poses.find((p) => p.motions === t.motions && p.start === t.start && p.end === t.end && !(t.dof in p.known));
    if (pose) { pose.known[t.dof] = t.known; pose.tests.push(t); } else poses.push({ motions: t.motions, start: t.start, end: t.end, known: { [t.dof]: t.known }, tests: [t] });
  }
  const lines = poses.map((p) => [csvField(p.motions), p.start, p.end, ...DOFS.map((d) => (d in p.known ? String(p.known[d]) : ""))].join(","));
  const byLine = {};
  poses.forEach((p, i) => { byLine[header.length + 1 + i] = p.tests; });
  return { text: `${[...header, ...lines].join("\n")}\n`, byLine };
}

async function submit(form, rowsEl, sources, resultEl) {
  let parsed;
  try {
    parsed = readTests(rowsEl, sources);
  } catch (err) {
    clear(resultEl, errorBox(err));
    return;
  }
  const { text, byLine } = pairsCsv(parsed.tests, form.querySelector("#ver-length-unit").value, form.querySelector("#ver-angle-unit").value);
  const data = new FormData();
  data.append("pairs", new Blob([text], { type: "text/csv" }), "pairs.csv");
  for (const f of parsed.files) data.append("motions", f, f.name);
  const scale = form.querySelector("#ver-scale").value;
  if (scale) data.append("scale", scale);
  const criterion = form.querySelector("#ver-criterion").value;
  if (criterion) data.append("criterion_m", criterion);
  data.append("figures", "true");
  const button = form.querySelector("button[type=submit]");
  button.disabled = true;
  clear(resultEl, spinner("Measuring the static tests…"));
  try {
    const body = await analysisVerification(data);
    await showReport(resultEl, body, byLine);
  } catch (err) {
    clear(resultEl, errorBox(err, "The verification report could not be made"));
  } finally {
    button.disabled = false;
  }
}

/** The page's test (number and recording) of a result row, from the "(line N)" of its label. */
function testOf(row, byLine) {
  const m = /\(line (\d+)\)$/.exec(row.label || "");
  const tests = m ? byLine[m[1]] || [] : [];
  return tests.find((t) => t.dof === row.dof) || null;
}

async function showReport(el, body, byLine) {
  const rows = body.rows || [];
  const scaled = body.scale !== null && body.scale !== undefined;
  const criterion = body.criterion_prototype_m;
  const summary = body.summary || {};
  const plotsEl = h("div", { id: "ver-figures", class: "grid" });
  const unit = (r) => UNITS[r.dof];
  const meets = (r) => (r.meets_criterion === null || r.meets_criterion === undefined ? "–"
    : h("span", { class: r.meets_criterion ? "ok-text" : "s-alarm" }, r.meets_criterion ? "yes" : "no"));
  clear(el,
    h("section", { class: "panel", id: "ver-table" }, h("h2", {}, "Measured against known displacements"),
      table(rows, [
        { label: "test", value: (r) => { const t = testOf(r, byLine); return t ? `${t.n}: ${t.name}` : r.label; } },
        { label: "DOF", value: (r) => `${r.dof} (${unit(r)})` },
        { label: "known", num: true, value: (r) => fmtSig(r.known) },
        { label: "measured", num: true, value: (r) => fmtSig(r.measured) },
        { label: "error", num: true, value: (r) => fmtSig(r.error) },
        { label: "error, %", num: true, value: (r) => fmt(r.error_percent, 2) },
        { label: "spread (std)", num: true, value: (r) => fmtSig(r.spread, 3) },
        { label: "crosstalk m · deg", num: true, value: (r) => `${fmtSig(r.crosstalk_m, 3)} · ${fmtSig(r.crosstalk_deg, 3)}` },
        { label: scaled ? `prototype known (1:${body.scale})` : "prototype known", num: true, value: (r) => fmtSig(r.known_prototype) },
        { label: "prototype error", num: true, value: (r) => fmtSig(r.error_prototype) },
        { label: `within ${fmt(criterion, 3)} m`, value: meets },
      ], `model values in m and deg${scaled ? `; prototype lengths ×${body.scale}` : " (full scale: no scale given)"}; sorted by DOF and size`)),
    h("section", { class: "panel", id: "ver-summary" }, h("h2", {}, "Per DOF"),
      table(DOFS.filter((d) => summary[d]).map((d) => ({ dof: d, ...summary[d] })), [
        { label: "DOF", value: (r) => `${r.dof} (${UNITS[r.dof]})` },
        { label: "tests", num: true, value: (r) => fmt(r.tests, 0) },
        { label: "not measured", num: true, value: (r) => fmt(r.failed, 0) },
        { label: "largest |error|", num: true, value: (r) => fmtSig(r.max_abs_error) },
        { label: "largest error, %", num: true, value: (r) => fmt(r.max_error_percent, 2) },
        { label: "mean error, %", num: true, value: (r) => fmt(r.mean_error_percent, 2) },
        { label: "within the criterion", num: true, value: (r) => (LENGTHS.has(r.dof) && r.criterion_met !== null ? `${r.criterion_met} of ${r.tests - r.failed}` : "–") },
      ])),
    h("section", { class: "panel" }, h("h2", {}, "Accuracy against displacement"),
      h("p", { class: "small muted" }, `Log-log. Translations at prototype scale; the dashed red line is the criterion, ${fmt(criterion, 3)} m.`),
      plotsEl));
  await drawServerFigures(plotsEl, body.figures, "ver-figure");
}
