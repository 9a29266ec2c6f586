// The image panel: open an image, detect its ellipses, inspect one, export the results.

import * as api from "./api.js";
import { num } from "./fits.js";
import { svgElement } from "./plot.js";
import { dataTable } from "./tables.js";

const $ = (id) => document.getElementById(id);

function parameters() {
  const value = (id) => (Number.isNaN($(id).valueAsNumber) ? null : $(id).valueAsNumber);
  const source = $("det-source").value || null;
  const rule = $("det-threshold").value;
  if (source === "regions" && rule === "level" && value("det-level") === null) {
    throw new api.ApiError("threshold gray level: enter a level 0..255");
  }
  const threshold = source !== "regions" ? null : rule === "level" ? value("det-level") : rule || null;
  return { min_score: value("det-min-score"), sigma: value("det-sigma"), min_axis: value("det-min-axis"),
    fitter: $("det-fitter").value || null, source, threshold, edges: $("det-edges").value || null };
}

// What a detect found, said on the page above the image; when nothing, why that can happen.
function foundNote(name, request, count) {
  if (count > 0) return `${count} ellipse${count === 1 ? "" : "s"} found in ${name}; click one for its numbers`;
  if (request.source === "regions") {
    const rule = request.threshold === null ? "otsu" : request.threshold;
    return `No ellipses found in ${name} (source regions, threshold ${rule}): no outline of a thresholded ` +
      "region is an ellipse. A thin rim or a drawn outline is a region only at a level between it and both " +
      "of its sides: try threshold adaptive or a gray level, or the edges source.";
  }
  if (request.edges === "gray") {
    return `No ellipses found in ${name} (source edges, gray edges): no arcs of the gray level's edges fit ` +
      "an ellipse well enough. Ellipses that differ from their background in colour alone have no gray " +
      "edges: try colour edges, a lower min score, or another sigma.";
  }
  return `No ellipses found in ${name} (source edges): no edge arcs fit an ellipse well enough. ` +
    "Try a lower min score, another sigma, or the regions source for filled blobs.";
}

function colorOf(index, palette) {
  return $("det-palette").checked ? palette[index % palette.length] : $("det-color").value;
}

function infoTable(rows) {
  const table = document.createElement("table");
  table.className = "data-table";
  for (const [name, value] of rows) {
    const tr = table.insertRow();
    tr.insertCell().textContent = name;
    tr.insertCell().textContent = value;
  }
  return table;
}

function crosscheckTable(check) {
  const rows = check.rows.map((row) => {
    const e = row.ellipse;
    return [row.name, row.kind, e ? `(${num(e.center[0])}, ${num(e.center[1])})` : "—",
      e ? `(${num(e.semi_axes[0])}, ${num(e.semi_axes[1])})` : "—", num(row.iou), num(row.rms_distance),
      row.error || row.note || ""];
  });
  return dataTable("crosscheck", ["name", "kind", "centre", "semi-axes", "IoU", "RMS", "note"], rows);
}

export function setupImages(session, setStatus, attempt) {
  const view = $("image-view");
  const state = { image: null, result: null, selected: -1 };
  const fitter = $("det-fitter");
  for (const name of ["", "auto", ...session.methods]) {
    const option = document.createElement("option");
    option.value = name;
    option.textContent = name || `default (${session.detect_defaults.fitter})`;
    fitter.appendChild(option);
  }
  $("det-min-score").placeholder = String(session.detect_defaults.min_score);
  $("det-sigma").placeholder = String(session.detect_defaults.sigma);
  $("det-min-axis").placeholder = String(session.detect_defaults.min_axis);

  function show(info) {
    state.image = info;
    state.result = null;
    state.selected = -1;
    view.replaceChildren();
    view.setAttribute("viewBox", `-0.5 -0.5 ${info.width} ${info.height}`);
    svgElement("image", { href: api.withToken(`/api/images/${info.id}/preview.png`), x: -0.5, y: -0.5,
      width: info.width, height: info.height, preserveAspectRatio: "none" }, view);
    svgElement("g", { id: "detections" }, view);
    svgElement("g", { id: "support" }, view);
    $("detection-info").replaceChildren();
    $("detect-note").textContent = "";
    $("detect-note").classList.remove("empty");
    const scaled = info.preview_width < info.width ? ` (shown scaled to ${info.preview_width}x${info.preview_height})` : "";
    $("image-summary").textContent = `${info.name}: ${info.width}x${info.height} pixels${scaled}`;
    setStatus(`opened ${info.name}; press Detect`);
  }

  function requireImage() {
    if (!state.image) throw new api.ApiError("open an image first");
    return state.image;
  }

  function draw() {
    const group = view.querySelector("#detections");
    group.replaceChildren();
    const bySize = state.result.detections.map((d, i) => [d.semi_axes[0] * d.semi_axes[1], i]).sort((p, q) => q[0] - p[0]);
    for (const [, i] of bySize) { // the smallest on top, so that a click inside it finds it
      const d = state.result.detections[i];
      const [cx, cy] = d.center, [a, b] = d.semi_axes;
      const node = svgElement("ellipse", { class: `detection${i === state.selected ? " selected" : ""}`, cx, cy,
        rx: a, ry: b, transform: `rotate(${(d.angle * 180) / Math.PI} ${cx} ${cy})`,
        stroke: colorOf(i, session.detection_palette),
        "data-index": i }, group);
      node.addEventListener("click", () => attempt(() => select(i)));
    }
  }

  async function detect() {
    const image = requireImage();
    const request = parameters();
    setStatus(`detecting ellipses in ${image.name}…`);
    $("detect-note").textContent = "";
    state.result = await api.post(`/api/images/${image.id}/detect`, request);
    state.selected = -1;
    draw();
    view.querySelector("#support").replaceChildren();
    $("detection-info").replaceChildren();
    const count = state.result.detections.length;
    const note = foundNote(image.name, request, count);
    $("detect-note").textContent = note;
    $("detect-note").classList.toggle("empty", count === 0);
    setStatus(count ? `${image.name}: ${count} ellipse(s) found; click one for its numbers` : note);
  }

  async function select(index) {
    const image = requireImage();
    const d = state.result.detections[index];
    state.selected = index;
    draw();
    const support = view.querySelector("#support");
    support.replaceChildren();
    const r = Math.max(image.width, image.height) / 600;
    for (const [x, y] of d.points || []) svgElement("circle", { class: "support", cx: x, cy: y, r }, support);
    const info = $("detection-info");
    const std = d.std_errors ? Object.entries(d.std_errors).map(([k, v]) => `${k} ±${num(v, 3)}`).join(", ") : "—";
    info.replaceChildren(infoTable([["detection", String(d.id)], ["centre", `(${num(d.center[0])}, ${num(d.center[1])})`],
      ["semi-axes", `(${num(d.semi_axes[0])}, ${num(d.semi_axes[1])})`], ["angle", num(d.angle)],
      ["eccentricity", num(d.eccentricity)], ["score", num(d.score)], ["coverage", num(d.coverage)],
      ["polarity", String(d.polarity)], ["method", d.method], ["RMS distance", num(d.rms_distance)],
      ["supporting points", String(d.n_points)], ["fit status", d.fit_status], ["std. errors", std]]));
    const check = await api.get(`/api/images/${image.id}/detections/${index}/crosscheck`);
    const title = document.createElement("h4");
    title.textContent = `cross-check (reference ${check.reference}, ${check.n_points} points)`;
    const block = document.createElement("div");
    block.append(title, crosscheckTable(check));
    info.append(block);
  }

  async function saveAnnotated() {
    const image = requireImage();
    const body = { ...parameters(), color: $("det-palette").checked ? null : $("det-color").value, show_points: false };
    api.saveBlob(await api.postForBlob(`/api/images/${image.id}/annotated.png`, body),
      `${image.name.replace(/\.[^.]*$/, "")}_detections.png`);
  }

  function saveDetections() {
    if (!state.result) throw new api.ApiError("run Detect first");
    const detections = state.result.detections.map(({ points, ...rest }) => rest);
    const json = JSON.stringify({ ...state.result, detections }, null, 2) + "\n";
    api.saveBlob(json, `${state.image.name.replace(/\.[^.]*$/, "")}_detections.json`, "application/json");
  }

  $("image-file").addEventListener("change", (e) => {
    const file = e.target.files[0];
    if (file) attempt(async () => show(await api.upload("/api/images", file)));
  });
  $("detect").addEventListener("click", () => attempt(detect));
  $("save-annotated").addEventListener("click", () => attempt(saveAnnotated));
  $("save-detections").addEventListener("click", () => attempt(saveDetections));
  $("det-palette").addEventListener("change", () => state.result && draw());
  $("det-color").addEventListener("change", () => state.result && draw());
  return { show };
}
