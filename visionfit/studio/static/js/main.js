// The studio page: points, fits and the interactive mode; images and experiments in their modules.

import * as api from "./api.js";
import { renderLegend, renderTable, tableCsv, tableJson } from "./fits.js";
import { setupImages } from "./images.js";
import { setupExperiments } from "./experiments.js";
import { Plot } from "./plot.js";
import { PointStore } from "./points.js";

const $ = (id) => document.getElementById(id);
const MIN_POINTS = 5;

const store = new PointStore();
const state = { session: null, current: "fitzgibbon", rows: [], pending: null, inFlight: false, refits: 0,
  lastRefit: null };
const plot = new Plot($("plot"), store, { canAdd: () => mode() === "add" });
window.studio = { store, plot, state };

/** Show a message in the status line (red for errors). */
export function setStatus(message, isError = false) {
  $("status").textContent = message;
  $("status").classList.toggle("error", isError);
}

function mode() {
  return document.querySelector("input[name=mode]:checked").value;
}

function number(id) {
  const value = $(id).valueAsNumber;
  if (Number.isNaN(value)) throw new api.ApiError(`${$(id).closest("label").textContent.trim()}: enter a number`);
  return value;
}

function optionalNumber(id) {
  const value = $(id).valueAsNumber;
  return Number.isNaN(value) ? null : value;
}

/** Run an async action, reporting its failure in the status line. */
async function attempt(action) {
  try {
    await action();
  } catch (error) {
    setStatus(error.message || String(error), true);
  }
}

// --- methods ------------------------------------------------------------------------------
function fittedMethods() {
  const extra = [...document.querySelectorAll("#method-boxes input:checked")].map((box) => box.value);
  return [state.current, ...extra.filter((m) => m !== state.current)];
}

function setCurrent(method) {
  state.current = method;
  $("current-method").textContent = method;
  for (const box of document.querySelectorAll("#method-boxes label")) {
    box.classList.toggle("current", box.dataset.method === method);
  }
  refit("method");
}

function cycleMethod(step) {
  const methods = state.session.methods;
  const i = methods.indexOf(state.current);
  setCurrent(methods[(i + step + methods.length) % methods.length]);
}

function buildMethodBoxes(methods) {
  const box = $("method-boxes");
  for (const method of methods) {
    const label = document.createElement("label");
    label.dataset.method = method;
    label.style.color = state.session.colors[method] || "";
    const input = document.createElement("input");
    Object.assign(input, { type: "checkbox", name: "method", value: method });
    input.addEventListener("change", () => refit("methods"));
    label.append(input, ` ${method}`);
    box.appendChild(label);
  }
}

// --- fitting ------------------------------------------------------------------------------
function showRows(rows) {
  state.rows = rows.map((row) => ({ ...row, color: state.session.colors[row.method] || "#444" }));
  renderTable($("fit-table").tBodies[0], state.rows);
  renderLegend($("legend"), state.rows);
  // the cross-check's curves first, so that visionfit's own fits are drawn over them
  const drawn = state.rows.filter((r) => !r.error);
  plot.curves = [...drawn.filter((r) => r.source === "crosscheck"), ...drawn.filter((r) => r.source !== "crosscheck")];
  plot.render();
}

/** Ask for a refit; one request at a time, the newest points win. */
function refit(trigger, force = false) {
  if (!force && !$("auto-fit").checked) return;
  if (store.points.length < MIN_POINTS) {
    showRows([]);
    const missing = MIN_POINTS - store.points.length;
    setStatus(`${store.points.length} point(s): add ${missing} more to fit`);
    return;
  }
  state.pending = { start: performance.now(), trigger };
  if (!state.inFlight) sendFit();
}

async function sendFit() {
  const job = state.pending;
  state.pending = null;
  state.inFlight = true;
  const request = { points: store.points.map((p) => [p[0], p[1]]), methods: fittedMethods(),
    crosscheck: $("crosscheck").checked };
  try {
    const sent = performance.now();
    const response = await api.post("/api/fit", request);
    const received = performance.now();
    showRows(response.fits);
    const failed = response.fits.filter((r) => r.error || r.status === "error");
    if (failed.length) setStatus(`${failed[0].method}: ${failed[0].message}`, true);
    else setStatus(`${response.n_points} points, ${response.fits.length} fit(s)`);
    state.refits += 1;
    const done = performance.now();
    state.lastRefit = { ms: done - job.start, request: received - sent, draw: done - received, trigger: job.trigger,
      methods: request.methods, n: request.points.length, seq: state.refits };
  } catch (error) {
    setStatus(`fit failed: ${error.message}`, true);
  } finally {
    state.inFlight = false;
    if (state.pending) sendFit();
  }
}

store.onChange((reason) => {
  $("points-count").textContent = String(store.points.length);
  plot.render();
  refit(reason);
});

// --- points: make, move, open, save ---------------------------------------------------------
async function generate() {
  const seed = optionalNumber("gen-seed");
  const body = { center: [number("gen-cx"), number("gen-cy")], semi_axes: [number("gen-a"), number("gen-b")],
    angle: number("gen-angle"), n: number("gen-n"), t_range: [number("gen-t0"), number("gen-t1")],
    noise_factor: number("gen-noise"), seed };
  const response = await api.post("/api/points/generate", body);
  store.set(response.points, "generate");
  plot.fitView();
}

async function transform(kind) {
  const body = { points: store.points, kind };
  if (kind === "translate") body.offset = [number("tr-dx"), number("tr-dy")];
  if (kind === "rotate") Object.assign(body, { angle: number("tr-angle"), about: [number("tr-ax"), number("tr-ay")] });
  if (kind === "change_axes") Object.assign(body, { angle: number("tr-angle"), origin: [number("tr-ox"), number("tr-oy")] });
  if (kind === "noise") body.sigma = number("tr-sigma");
  const response = await api.post("/api/points/transform", body);
  store.set(response.points, kind);
  plot.fitView();
}

async function openPoints(file) {
  const response = await api.upload("/api/points/parse", file);
  store.set(response.points, "open");
  plot.fitView();
  setStatus(`opened ${response.points.length} points from ${response.source}`);
}

function ensurePoints() {
  if (!store.points.length) throw new api.ApiError("there are no points to save");
}

async function savePoints(format) {
  ensurePoints();
  const blob = await api.postForBlob("/api/points/export", { points: store.points, format });
  api.saveBlob(blob, format === "csv" ? "points.csv" : "points.txt");
}

async function savePlot(format) {
  const methods = store.points.length >= MIN_POINTS ? fittedMethods() : [];
  const blob = await api.postForBlob("/api/plot", { points: store.points, methods, format,
    crosscheck: $("crosscheck").checked, labels: $("labels").checked, view: plot.extent() });
  api.saveBlob(blob, `plot.${format}`);
}

function saveTable(format) {
  if (!state.rows.length) throw new api.ApiError("there is no fit to save: add at least five points");
  if (format === "csv") api.saveBlob(tableCsv(state.rows), "fits.csv", "text/csv");
  else api.saveBlob(tableJson(state.rows, store.points.length), "fits.json", "application/json");
}

// --- the page's controls -----------------------------------------------------------------------
function on(id, action) {
  $(id).addEventListener("click", () => attempt(action));
}

function wireControls() {
  on("undo", () => store.undo());
  on("redo", () => store.redo());
  on("clear", () => store.clear());
  on("delete-point", () => store.remove(store.selected));
  on("fit-view", () => plot.fitView());
  on("zoom-in", () => plot.zoom(1.25));
  on("zoom-out", () => plot.zoom(0.8));
  on("generate", generate);
  for (const kind of ["translate", "rotate", "change-axes", "noise"]) on(kind, () => transform(kind.replace("-", "_")));
  on("prev-method", () => cycleMethod(-1));
  on("next-method", () => cycleMethod(1));
  on("fit-now", () => refit("button", true));
  on("save-points", () => savePoints("study"));
  on("save-points-csv", () => savePoints("csv"));
  on("save-png", () => savePlot("png"));
  on("save-svg", () => savePlot("svg"));
  on("save-table-csv", () => saveTable("csv"));
  on("save-table-json", () => saveTable("json"));
  $("labels").addEventListener("change", () => { plot.labels = $("labels").checked; plot.render(); });
  $("crosscheck").addEventListener("change", () => refit("crosscheck"));
  $("auto-fit").addEventListener("change", () => refit("auto"));
  for (const radio of document.querySelectorAll("input[name=mode]")) {
    radio.addEventListener("change", () => $("plot").classList.toggle("view-only", mode() === "view"));
  }
  $("points-file").addEventListener("change", (e) => e.target.files[0] && attempt(() => openPoints(e.target.files[0])));
  document.addEventListener("keydown", keyDown);
}

/** Fields where keys are typed: the page's keys do not act there (check boxes and buttons are not such fields). */
const TYPING = "input[type=number], input[type=text], input[type=file], input:not([type]), select, textarea";

function keyDown(event) {
  if (event.target.closest(TYPING)) return;
  const key = event.key;
  if ((event.ctrlKey || event.metaKey) && (key === "z" || key === "Z")) {
    event.preventDefault();
    if (event.shiftKey) store.redo(); else store.undo();
  } else if ((event.ctrlKey || event.metaKey) && key === "y") {
    event.preventDefault();
    store.redo();
  } else if (event.ctrlKey || event.metaKey || event.altKey) {
    return;
  } else if (key === "m" || key === "M") {
    cycleMethod(key === "m" ? 1 : -1);
  } else if (key === "Delete" || key === "Backspace") {
    store.remove(store.selected);
  }
}

function listFiles(files, images) {
  if (!files.length) return;
  const select = $("files");
  files.forEach((entry, i) => {
    const option = document.createElement("option");
    option.value = String(i);
    option.textContent = entry.kind === "error" ? `${entry.name} (cannot open)` : `${entry.name} (${entry.kind})`;
    select.appendChild(option);
  });
  $("files-row").hidden = false;
  const choose = (entry) => {
    if (entry.kind === "points") { store.set(entry.points, "open"); plot.fitView(); }
    else if (entry.kind === "image") images.show(entry.image);
    else setStatus(entry.error, true);
  };
  select.addEventListener("change", () => choose(files[Number(select.value)]));
  const firstPoints = files.find((f) => f.kind === "points");
  if (firstPoints) choose(firstPoints);
  const firstImage = files.find((f) => f.kind === "image");
  if (firstImage) images.show(firstImage.image);
  for (const bad of files.filter((f) => f.kind === "error")) setStatus(bad.error, true);
}

async function start() {
  state.session = await api.get("/api/session");
  state.current = state.session.methods.includes("fitzgibbon") ? "fitzgibbon" : state.session.methods[0];
  buildMethodBoxes(state.session.methods);
  wireControls();
  setCurrent(state.current);
  const images = setupImages(state.session, setStatus, attempt);
  setupExperiments(state.session, setStatus, attempt);
  plot.fitView();
  setStatus(`visionfit ${state.session.version}: click in the plot to add points`);
  listFiles(state.session.files, images);
  document.body.dataset.ready = "true";
}

attempt(start);
