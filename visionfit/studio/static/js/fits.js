// The fit table, the legend, and the table's CSV and JSON exports.

/** A number for the table: 4 significant decimals, "—" when there is none. */
export function num(value, digits = 4) {
  if (value === null || value === undefined || Number.isNaN(value)) return "—";
  if (Number.isInteger(value)) return String(value);
  const abs = Math.abs(value);
  if (abs !== 0 && (abs >= 1e6 || abs < 1e-3)) return value.toExponential(digits - 1);
  return value.toFixed(digits);
}

function pair(values) {
  return values ? `(${num(values[0])}, ${num(values[1])})` : "—";
}

function details(row) {
  if (row.source === "crosscheck") {
    return row.iou === null || row.iou === undefined ? "—" : `IoU ${num(row.iou)}, centre Δ ${num(row.center_distance)}`;
  }
  if (!row.std_errors) return "—";
  return Object.entries(row.std_errors).map(([k, v]) => `${k} ±${num(v, 3)}`).join(", ");
}

const COLUMNS = [
  ["method", (r) => r.method],
  ["kind", (r) => r.kind],
  ["centre", (r) => pair(r.center)],
  ["semi-axes", (r) => pair(r.semi_axes)],
  ["eccentricity", (r) => num(r.eccentricity)],
  ["rotation", (r) => num(r.angle)],
  ["RMS dist.", (r) => num(r.rms_orthogonal)],
  ["iterations", (r) => (r.source === "crosscheck" || !r.iterations ? "—" : String(r.iterations))],
  ["status", (r) => r.status || "—"],
  ["details", details],
  ["message", (r) => r.message || ""],
];

/** One row per fit (method name first), failed fits in red with their message. */
export function renderTable(tbody, rows) {
  tbody.replaceChildren();
  for (const row of rows) {
    const tr = document.createElement("tr");
    tr.dataset.method = row.method;
    if (row.error || row.status === "error") tr.classList.add("failed");
    if (row.source === "crosscheck") tr.classList.add("peer");
    COLUMNS.forEach(([name, cell], i) => {
      const td = document.createElement("td");
      td.textContent = cell(row);
      if (i === 0 && row.color) td.style.borderLeft = `4px solid ${row.color}`;
      if (name === "message") td.className = "message";
      else if (i >= 2 && i <= 7) td.className = "num";
      tr.appendChild(td);
    });
    tbody.appendChild(tr);
  }
}

/** The legend: one entry per fit, with its colour and line style; failed or undrawn ones say so. */
export function renderLegend(list, rows) {
  list.replaceChildren();
  for (const row of rows) {
    const li = document.createElement("li");
    const swatch = document.createElement("span");
    swatch.className = `swatch${row.source === "crosscheck" ? " dashed" : ""}`;
    swatch.style.borderTopColor = row.color;
    const drawn = row.center && (row.kind === "ellipse" || row.kind === "hyperbola");
    const label = document.createElement("span");
    label.textContent = drawn ? `${row.method} (${row.kind})` : `${row.method}: ${row.kind === "none" ? row.status : row.kind}, not drawn`;
    li.append(swatch, label);
    list.appendChild(li);
  }
}

const PARAMETERS = ["cx", "cy", "a", "b", "angle"];
const CSV_FIELDS = ["method", "source", "kind", "center_x", "center_y", "a", "b", "eccentricity", "angle",
  "rms_orthogonal", "iterations", "status", ...PARAMETERS.map((p) => `std_error_${p}`), "iou", "center_distance",
  "message"];

function csvCell(value) {
  if (value === null || value === undefined) return "";
  const text = String(value);
  return /[",\n]/.test(text) ? `"${text.replace(/"/g, '""')}"` : text;
}

/** The table as CSV: one line per fit, full precision. */
export function tableCsv(rows) {
  const lines = [CSV_FIELDS.join(",")];
  for (const r of rows) {
    const c = r.center || [null, null], s = r.semi_axes || [null, null];
    const std = PARAMETERS.map((p) => (r.std_errors ? r.std_errors[p] : null));
    lines.push([r.method, r.source, r.kind, c[0], c[1], s[0], s[1], r.eccentricity, r.angle, r.rms_orthogonal,
      r.iterations, r.status, ...std, r.iou, r.center_distance, r.message].map(csvCell).join(","));
  }
  return lines.join("\n") + "\n";
}

/** The table as JSON: the points' count and every row as the API returned it. */
export function tableJson(rows, nPoints) {
  const clean = rows.map(({ color, ...rest }) => rest);
  return JSON.stringify({ n_points: nPoints, fits: clean }, null, 2) + "\n";
}
