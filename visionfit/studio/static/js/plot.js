// The plot: an SVG with equal axis scale, ticks, zoom and pan, points and fitted conics.

const SVG = "http://www.w3.org/2000/svg";
const MARGIN = { left: 58, right: 10, top: 10, bottom: 30 };
const CLICK_SLOP = 4; // pixels a press may move and still be a click

/** Make an SVG element with attributes, appended to parent when given. */
export function svgElement(name, attrs = {}, parent = null) {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (parent) parent.appendChild(node);
  return node;
}

/** A round step near range/count: 1, 2 or 5 times a power of ten. */
export function niceStep(range, count) {
  const raw = range / Math.max(count, 1);
  const power = 10 ** Math.floor(Math.log10(raw));
  const unit = raw / power;
  return power * (unit < 1.5 ? 1 : unit < 3.5 ? 2 : unit < 7.5 ? 5 : 10);
}

/** A tick label without float noise (0.30000000000000004 -> 0.3). */
export function tickLabel(value, step) {
  const digits = Math.max(0, -Math.floor(Math.log10(step)) + 1);
  const text = Math.abs(value) < step / 1e6 ? "0" : value.toFixed(Math.min(digits, 12));
  return text.includes(".") ? text.replace(/0+$/, "").replace(/\.$/, "") : text;
}

/** Points of a conic row (ellipse or hyperbola) in data coordinates: a list of polylines. */
export function conicLines(row, radius) {
  const [cx, cy] = row.center, [a, b] = row.semi_axes, c = Math.cos(row.angle), s = Math.sin(row.angle);
  const place = (u, v) => [cx + c * u - s * v, cy + s * u + c * v];
  if (row.kind === "ellipse") {
    const line = [];
    for (let i = 0; i <= 360; i++) {
      const t = (2 * Math.PI * i) / 360;
      line.push(place(a * Math.cos(t), b * Math.sin(t)));
    }
    return [line];
  }
  if (row.kind === "hyperbola") {
    const reach = Math.max(Math.acosh(Math.max(1, radius / a)), Math.asinh(radius / b)) + 0.2;
    return [1, -1].map((sign) => {
      const line = [];
      for (let i = -200; i <= 200; i++) {
        const t = (reach * i) / 200;
        line.push(place(sign * a * Math.cosh(t), b * Math.sinh(t)));
      }
      return line;
    });
  }
  return [];
}

/** [width, height] of the bounding box of points. */
function boxSize(points) {
  const xs = points.map((p) => p[0]), ys = points.map((p) => p[1]);
  return [Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys)];
}

export class Plot {
  /**
   * @param {SVGSVGElement} svg the element with id "plot"
   * @param {PointStore} store the points
   * @param {object} hooks {canAdd(): bool}
   */
  constructor(svg, store, hooks) {
    this.svg = svg;
    this.store = store;
    this.hooks = hooks;
    this.view = { cx: 0, cy: 0, k: 20 };
    this.curves = [];
    this.labels = false;
    this.press = null;
    this.layers = {};
    for (const name of ["grid", "curves", "points", "axes"]) this.layers[name] = svgElement("g", { class: name }, svg);
    svg.addEventListener("pointerdown", (e) => this.pointerDown(e));
    svg.addEventListener("pointermove", (e) => this.pointerMove(e));
    svg.addEventListener("pointerup", (e) => this.pointerUp(e));
    svg.addEventListener("contextmenu", (e) => this.contextMenu(e));
    svg.addEventListener("wheel", (e) => this.wheel(e), { passive: false });
    new ResizeObserver(() => this.render()).observe(svg);
  }

  size() {
    const box = this.svg.getBoundingClientRect();
    return { width: Math.max(box.width, 100), height: Math.max(box.height, 100) };
  }

  /** The plot area inside the axes, in the SVG's pixels (measured once per render: measuring forces a layout). */
  area() {
    if (this.cachedArea) return this.cachedArea;
    const { width, height } = this.size();
    return { x: MARGIN.left, y: MARGIN.top, w: width - MARGIN.left - MARGIN.right, h: height - MARGIN.top - MARGIN.bottom };
  }

  toScreen(x, y) {
    const r = this.area();
    return [r.x + r.w / 2 + (x - this.view.cx) * this.view.k, r.y + r.h / 2 - (y - this.view.cy) * this.view.k];
  }

  /** Data coordinates of a point given in the SVG's pixels (from its top-left corner). */
  toData(sx, sy) {
    const r = this.area();
    return [this.view.cx + (sx - r.x - r.w / 2) / this.view.k, this.view.cy - (sy - r.y - r.h / 2) / this.view.k];
  }

  /** The visible data range [xmin, xmax, ymin, ymax]. */
  extent() {
    const r = this.area();
    const [x0, y1] = this.toData(r.x, r.y), [x1, y0] = this.toData(r.x + r.w, r.y + r.h);
    return [x0, x1, y0, y1];
  }

  /** Show every point and every ellipse at most 3 times larger than the points. */
  fitView() {
    const own = this.store.points;
    const ownSize = own.length ? Math.max(...boxSize(own), 1e-9) : Infinity;
    let pts = own.slice();
    for (const row of this.curves) {
      if (row.kind !== "ellipse" || !row.center) continue;
      const line = conicLines(row, 0)[0];
      if (Math.max(...boxSize(line)) <= 3 * ownSize) pts = pts.concat(line);
    }
    if (!pts.length) pts = [[-10, -10], [10, 10]];
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    const [xmin, xmax, ymin, ymax] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    const r = this.area();
    const w = xmax - xmin, h = ymax - ymin;
    const k = w > 0 || h > 0 ? 0.85 * Math.min(r.w / Math.max(w, 1e-12), r.h / Math.max(h, 1e-12)) : 20;
    this.view = { cx: (xmin + xmax) / 2, cy: (ymin + ymax) / 2, k };
    this.render();
  }

  zoom(factor, sx, sy) {
    const r = this.area();
    const [x, y] = this.toData(sx ?? r.x + r.w / 2, sy ?? r.y + r.h / 2);
    this.view.k *= factor;
    const [x2, y2] = this.toData(sx ?? r.x + r.w / 2, sy ?? r.y + r.h / 2);
    this.view.cx += x - x2;
    this.view.cy += y - y2;
    this.render();
  }

  local(event) {
    const box = this.svg.getBoundingClientRect();
    return [event.clientX - box.left, event.clientY - box.top];
  }

  pointerDown(event) {
    if (event.button !== 0) return;
    const index = event.target.dataset ? event.target.dataset.index : undefined;
    const [sx, sy] = this.local(event);
    this.press = { sx, sy, index: index === undefined ? -1 : Number(index), moved: false, view: { ...this.view } };
    this.svg.setPointerCapture(event.pointerId);
    if (this.press.index >= 0) {
      this.store.selected = this.press.index;
      this.render();
    }
  }

  pointerMove(event) {
    const press = this.press;
    if (!press) return;
    const [sx, sy] = this.local(event);
    if (!press.moved && Math.hypot(sx - press.sx, sy - press.sy) <= CLICK_SLOP) return;
    if (!press.moved && press.index >= 0) this.store.beginMove(press.index);
    press.moved = true;
    if (press.index >= 0) {
      const [x, y] = this.toData(sx, sy);
      this.store.move(press.index, x, y);
    } else {
      this.view.cx = press.view.cx - (sx - press.sx) / this.view.k;
      this.view.cy = press.view.cy + (sy - press.sy) / this.view.k;
      this.render();
    }
  }

  pointerUp(event) {
    const press = this.press;
    this.press = null;
    if (!press || press.moved || press.index >= 0) return;
    const [sx, sy] = this.local(event);
    const r = this.area();
    if (sx < r.x || sx > r.x + r.w || sy < r.y || sy > r.y + r.h || !this.hooks.canAdd()) return;
    const [x, y] = this.toData(sx, sy);
    this.store.add(x, y);
  }

  contextMenu(event) {
    const index = event.target.dataset ? event.target.dataset.index : undefined;
    if (index === undefined) return;
    event.preventDefault();
    this.store.remove(Number(index));
  }

  wheel(event) {
    event.preventDefault();
    const [sx, sy] = this.local(event);
    this.zoom(event.deltaY < 0 ? 1.2 : 1 / 1.2, sx, sy);
  }

  /** Draw everything: grid and ticks, the curves (fit rows with a colour), the points. */
  render() {
    const { width, height } = this.size();
    this.svg.setAttribute("viewBox", `0 0 ${width} ${height}`);
    this.cachedArea = null;
    this.cachedArea = this.area();
    try {
      for (const layer of Object.values(this.layers)) layer.replaceChildren();
      this.drawGrid();
      this.drawCurves();
      this.drawPoints();
    } finally {
      this.cachedArea = null;
    }
  }

  drawGrid() {
    const r = this.area();
    const [x0, x1, y0, y1] = this.extent();
    const clip = svgElement("clipPath", { id: "plot-area" }, this.layers.grid);
    svgElement("rect", { x: r.x, y: r.y, width: r.w, height: r.h }, clip);
    const step = niceStep(Math.max(x1 - x0, y1 - y0), Math.max(4, Math.round(Math.max(r.w, r.h) / 90)));
    const ticks = this.layers.axes;
    for (let v = Math.ceil(x0 / step) * step; v <= x1; v += step) {
      const [sx] = this.toScreen(v, 0);
      svgElement("line", { class: "grid-line", x1: sx, x2: sx, y1: r.y, y2: r.y + r.h }, this.layers.grid);
      const g = svgElement("g", { class: "tick x-tick" }, ticks);
      svgElement("line", { class: "axis-line", x1: sx, x2: sx, y1: r.y + r.h, y2: r.y + r.h + 5 }, g);
      svgElement("text", { x: sx, y: r.y + r.h + 18, "text-anchor": "middle" }, g).textContent = tickLabel(v, step);
    }
    for (let v = Math.ceil(y0 / step) * step; v <= y1; v += step) {
      const [, sy] = this.toScreen(0, v);
      svgElement("line", { class: "grid-line", x1: r.x, x2: r.x + r.w, y1: sy, y2: sy }, this.layers.grid);
      const g = svgElement("g", { class: "tick y-tick" }, ticks);
      svgElement("line", { class: "axis-line", x1: r.x - 5, x2: r.x, y1: sy, y2: sy }, g);
      svgElement("text", { x: r.x - 8, y: sy + 4, "text-anchor": "end" }, g).textContent = tickLabel(v, step);
    }
    for (const [axis, inside] of [["x", y0 <= 0 && y1 >= 0], ["y", x0 <= 0 && x1 >= 0]]) {
      if (!inside) continue;
      const [sx, sy] = this.toScreen(0, 0);
      const line = axis === "x" ? { x1: r.x, x2: r.x + r.w, y1: sy, y2: sy } : { x1: sx, x2: sx, y1: r.y, y2: r.y + r.h };
      svgElement("line", { class: "axis-line zero", ...line }, this.layers.grid);
    }
    svgElement("rect", { class: "frame", x: r.x, y: r.y, width: r.w, height: r.h }, ticks);
  }

  drawCurves() {
    const [x0, x1, y0, y1] = this.extent();
    for (const row of this.curves) {
      if (!row.center || !row.semi_axes) continue;
      const radius = Math.hypot(Math.max(Math.abs(x0 - row.center[0]), Math.abs(x1 - row.center[0])),
        Math.max(Math.abs(y0 - row.center[1]), Math.abs(y1 - row.center[1])));
      for (const line of conicLines(row, radius)) {
        const d = line.map((p, i) => `${i ? "L" : "M"}${this.toScreen(p[0], p[1]).map((v) => v.toFixed(2)).join(",")}`);
        svgElement("path", {
          class: `curve ${row.kind}${row.source === "crosscheck" ? " peer" : ""}`, d: d.join(""),
          stroke: row.color, "clip-path": "url(#plot-area)", "data-method": row.method,
        }, this.layers.curves);
      }
    }
  }

  drawPoints() {
    const layer = this.layers.points;
    this.store.points.forEach(([x, y], i) => {
      const [sx, sy] = this.toScreen(x, y);
      svgElement("circle", { class: `point${i === this.store.selected ? " selected" : ""}`, cx: sx, cy: sy, r: 4.5,
        "data-index": i }, layer);
      if (this.labels) svgElement("text", { class: "point-label", x: sx + 6, y: sy - 6 }, layer).textContent = String(i + 1);
    });
  }
}
